"""Time two whole commands in pairs, A B A B ..., and print the medians and the pair-by-pair ratios A/B.

Pairs run back to back, so a slow spell of the machine hits both sides of a pair; the ratios are then
steadier than either side's seconds on a shared or drifting machine. Each run is a fresh process
started by measure.py (wall time, CPU time and peak RSS of that process alone). Standard library only.

    python benchmarks/paired.py -n 5 --vs 'python benchmarks/grid_baselines.py plan-bfs W.crl' -- crl plan W.crl

A command's output is thrown away; a run that fails or times out is reported and stops the comparison.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

MEASURE = Path(__file__).with_name("measure.py")
FIELDS = (("wall s", "seconds"), ("cpu s", "cpu"), ("peak MiB", "maxrss_kib"))


def run_once(cmd: list[str], timeout: float, scratch: Path) -> dict:
    wrapper = [sys.executable, "-I", "-S", str(MEASURE), str(scratch / "out"), str(scratch / "err"),
               str(timeout), "--", *cmd]
    sample = json.loads(subprocess.run(wrapper, check=True, capture_output=True, text=True).stdout)
    if sample["timed_out"] or sample["returncode"] != 0:
        err = (scratch / "err").read_text(errors="replace")[-2000:]
        what = "timed out" if sample["timed_out"] else f"exited {sample['returncode']}"
        raise SystemExit(f"{shlex.join(cmd)} {what}:\n{err}")
    sample["maxrss_kib"] /= 1024
    return sample


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=5, help="pairs to run (default 5)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds before a run is killed")
    parser.add_argument("--vs", required=True, metavar="CMD", help="the baseline B, one shell-quoted string")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- then the command A")
    args = parser.parse_args(argv)
    a = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not a or args.n < 1:
        parser.error("give -n >= 1 and a command A after --")
    b = shlex.split(args.vs)
    samples: dict[str, list[dict]] = {"A": [], "B": []}
    with tempfile.TemporaryDirectory(prefix="crl-paired-") as scratch:
        for _ in range(args.n):
            samples["A"].append(run_once(a, args.timeout, Path(scratch)))
            samples["B"].append(run_once(b, args.timeout, Path(scratch)))
    print(f"A: {shlex.join(a)}\nB: {shlex.join(b)}\n{'':16}{'min':>10}{'median':>10}{'max':>10}   ({args.n} pairs)")
    for side in "AB":
        for label, key in FIELDS:
            values = [s[key] for s in samples[side]]
            print(f"{side} {label:<14}{min(values):10.3f}{statistics.median(values):10.3f}{max(values):10.3f}")
    for label, key in FIELDS[:2]:
        ratios = [x[key] / y[key] for x, y in zip(samples["A"], samples["B"]) if y[key] > 0]
        if ratios:
            print(f"A/B {label:<12}{min(ratios):10.3f}{statistics.median(ratios):10.3f}{max(ratios):10.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
