"""Re-planning after a one-cell edit against planning from scratch, on a generated world.

    python benchmarks/replan.py --kind maze --size 300 --keys 4 --edits 20 --seed 1

For each edit (a random wall made floor, or floor made wall, never the start or a letter):
the time of `Replanner.edit` (updating the maintained search, then reading the plan and its
proof off it) and of `crl.plan` on the edited world from scratch; both must give the same
length. Prints the median times, their ratio, the update alone against the search alone,
and how many facts each edit re-ranked (against the states a search from scratch derives).
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import crl  # noqa: E402
import gridgen  # noqa: E402
from crl.planning.incremental import Replanner  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--kind", choices=["maze", "open"], default="maze")
    parser.add_argument("--size", type=int, default=300)
    parser.add_argument("--keys", type=int, default=4)
    parser.add_argument("--edits", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    make = gridgen.maze_map if args.kind == "maze" else gridgen.open_map
    program = crl.parse(gridgen.to_crl(make(args.size, keys=args.keys, seed=args.seed)), "bench.crl")
    t0 = time.perf_counter()
    replanner = Replanner(program)
    print(f"{args.kind} {args.size}x{args.size}, {args.keys} keys: first plan {replanner.plan.length} moves, "
          f"{replanner.plan.states} states, {time.perf_counter() - t0:.2f} s")
    rng = random.Random(args.seed)
    inc, full, repaired, inc_search, full_search = [], [], [], [], []
    while len(inc) < args.edits:
        world = replanner.world
        x, y = rng.randrange(1, world.width - 1), rng.randrange(1, world.height - 1)
        char = world.drawing[y][x]
        if char not in "#.":
            continue
        edit = {(x, y): "." if char == "#" else "#"}
        t0 = time.perf_counter()
        a = replanner.edit(edit)
        inc.append(time.perf_counter() - t0)
        inc_search.append(replanner.search_seconds)
        repaired.append(replanner.repaired)
        t0 = time.perf_counter()
        b = crl.plan(replanner.program)
        full.append(time.perf_counter() - t0)
        scratch = Replanner(replanner.program)  # the same search from scratch, timed the same way
        full_search.append(scratch.search_seconds)
        if (a.solvable, a.length if a.solvable else None) != (b.solvable, b.length if b.solvable else None):
            print(f"MISMATCH after {edit}: incremental {a.length}, from scratch {b.length}")
            return 1
    print(f"{args.edits} one-cell edits: re-plan median {statistics.median(inc):.3f} s "
          f"(mean {statistics.mean(inc):.3f}), from scratch median {statistics.median(full):.3f} s "
          f"(mean {statistics.mean(full):.3f}); ratio of medians {statistics.median(inc) / statistics.median(full):.2f}, "
          f"of means {statistics.mean(inc) / statistics.mean(full):.2f}")
    print(f"the search alone: update median {statistics.median(inc_search):.4f} s, search from scratch median "
          f"{statistics.median(full_search):.3f} s; ratio {statistics.median(inc_search) / statistics.median(full_search):.3f}")
    print(f"facts re-ranked per edit: median {statistics.median(repaired):.0f}, max {max(repaired)} "
          f"(a search from scratch derives {replanner.plan.states} states)")
    slower = sum(a > b for a, b in zip(inc, full))
    print(f"edits re-planned slower than from scratch: {slower} of {len(inc)}; slowest re-plan {max(inc):.3f} s "
          f"against {full[inc.index(max(inc))]:.3f} s from scratch")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
