"""Time the safe learner on the generated hidden worlds of tests/test_learn.py, re-planning from
scratch and by repairing the previous search (crl.engine.maintain.Maintained), and profile the
re-plans: for each, whether the agent stands where it stood at the previous re-plan (a failed
try leaves it in place) or elsewhere, its time, and how many facts the repair settled or removed
(`Maintained.work`) against the facts a search from scratch derives.

    python benchmarks/learn_maintained.py
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import crl  # noqa: E402
from crl.planning import learn as learning  # noqa: E402
from hiddengen import hidden_world  # noqa: E402

PLAN = learning.Knowledge.plan


def profiled(records: list):
    """Knowledge.plan, recording each optimistic goal search: (kind, seconds, work, facts derived)."""

    def plan(self, pos, mask, *, optimistic=True, goal="plan_goal", daring=False):
        searched = optimistic and goal == "plan_goal" and not daring
        if not searched:
            return PLAN(self, pos, mask, optimistic=optimistic, goal=goal, daring=daring)
        kind = "first" if not hasattr(self, "_last") else "same place" if self._last == (*pos, mask) else "moved"
        self._last = (*pos, mask)
        started = time.perf_counter()
        proof = PLAN(self, pos, mask, optimistic=optimistic, goal=goal, daring=daring)
        seconds = time.perf_counter() - started
        work = self._maintained.work if self.maintained and kind != "first" else None
        derived = self._maintained.model.count("at") if self.maintained else None
        records.append((kind, seconds, work, derived))
        return proof

    return plan


def main() -> None:
    worlds = [learning.hidden_of(crl.parse(hidden_world(seed))) for seed in range(160)]
    profile = {}
    for maintained in (False, True):
        records: list = []
        learning.Knowledge.plan = profiled(records)
        started = time.perf_counter()
        episodes = sum(learning.learn(world, maintained=maintained).episodes for world in worlds)
        total = time.perf_counter() - started
        learning.Knowledge.plan = PLAN
        name = "maintained" if maintained else "scratch"
        searches = sum(seconds for _kind, seconds, _w, _d in records)
        print(f"{name:>10}: {total:.2f} s for {len(worlds)} worlds ({episodes} episodes), "
              f"{searches:.2f} s of it in {len(records)} optimistic goal searches")
        profile[name] = records
    print("\nre-plans by where the agent stands (optimistic goal searches only):")
    print(f"{'kind':>10}  {'count':>5}  {'scratch ms':>10}  {'maintained ms':>13}  {'repaired facts':>14}  "
          f"{'at facts':>8}")
    for kind in ("first", "same place", "moved"):
        rows = defaultdict(list)
        for name, records in profile.items():
            rows[name] = [r for r in records if r[0] == kind]
        scratch, kept = rows["scratch"], rows["maintained"]
        work = [w for _k, _s, w, _d in kept if w is not None]
        derived = [d for _k, _s, _w, d in kept if d is not None]
        print(f"{kind:>10}  {len(kept):>5}  {1000 * _mean([s for _k, s, _w, _d in scratch]):>10.2f}  "
              f"{1000 * _mean([s for _k, s, _w, _d in kept]):>13.2f}  "
              f"{_mean(work) if work else float('nan'):>14.1f}  {_mean(derived):>8.1f}")


def _mean(values) -> float:
    return sum(values) / len(values) if values else float("nan")


if __name__ == "__main__":
    main()
