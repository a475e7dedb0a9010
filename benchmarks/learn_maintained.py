"""Time the safe learner on the generated hidden worlds of tests/test_learn.py, re-planning from
scratch and by repairing the previous search (crl.engine.maintain.Maintained).

    python benchmarks/learn_maintained.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import crl  # noqa: E402
from crl.planning.learn import hidden_of, learn  # noqa: E402
from hiddengen import hidden_world  # noqa: E402


def main() -> None:
    worlds = [hidden_of(crl.parse(hidden_world(seed))) for seed in range(160)]
    for maintained in (False, True):
        started = time.perf_counter()
        plans = sum(learn(world, maintained=maintained).episodes for world in worlds)
        print(f"{'maintained' if maintained else 'scratch':>10}: {time.perf_counter() - started:.2f} s "
              f"for {len(worlds)} worlds ({plans} episodes)")


if __name__ == "__main__":
    main()
