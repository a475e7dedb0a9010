"""`crl plan` against a plain Python BFS, CPU seconds of whole processes, paired.

    nice python benchmarks/plan_speed.py --sizes 100 200 300 --keys 4 --repeat 5

For each maze (tests/gridgen.py, seeded) three commands run one after the other in every round,
so that a change in the machine's load hits all of them alike (with `--before DIR`, also the
crl commands of the package in DIR): `crl plan W` (the text plan),
`crl plan W --format json -o plan.json` (the plan with its proof on stdout and the proof written)
and `python benchmarks/grid_baselines.py plan-bfs W` (a BFS over (position, keys) that prints
the length only). Each is its own process under measure.py, bytecode cached as a user's Python
caches it. The median CPU seconds of the rounds are shown, with each crl command's ratio to the
BFS. The plan lengths must agree and the written proof must pass `crl check`; otherwise the row
says MISMATCH or INVALID and the exit code is 1.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from grid import world  # noqa: E402
from run import CRL, child_env, measure  # noqa: E402


# How an older checkout is started: as the console script of its time did, through `main`
# (the package in DIR may have no `crl.cli.entry`).
BEFORE = [sys.executable, "-c", "import sys; from crl.cli import main; sys.exit(main())"]


def commands(path: Path, folder: Path, before: str | None) -> dict[str, list[str]]:
    def crl(launcher: list[str], output: str) -> dict[str, list[str]]:
        return {"crl plan": [*launcher, "plan", str(path)],
                "crl plan --format json -o": [*launcher, "plan", str(path), "--format", "json", "-o",
                                              str(folder / output)]}

    todo = crl(CRL, "plan.json")
    if before:
        # The same commands with another checkout's crl package first on the path (env execs in place).
        todo |= {f"{name} (before)": ["env", f"PYTHONPATH={before}", *cmd]
                 for name, cmd in crl(BEFORE, "before.json").items()}
    return todo | {"plain Python BFS": [sys.executable, str(HERE / "grid_baselines.py"), "plan-bfs", str(path)]}


def length(name: str, stdout: str) -> int | None:
    if name.startswith("crl plan") and "json" not in name:
        total = next(line for line in stdout.splitlines() if line.startswith("total: "))
        return int(total.split()[1])
    if name.startswith("crl plan"):
        return json.loads(stdout)["length"]
    return int(stdout.split()[1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 200, 300])
    parser.add_argument("--keys", type=int, default=4)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--before", metavar="DIR", help="also time the crl package in DIR (e.g. an older commit's "
                        "`git archive COMMIT crl grammars | tar -x -C DIR`), in the same rounds")
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="crl-planspeed-"))
    env = child_env(folder)
    print(f"| maze, {args.keys} keys | command | CPU s (median of {args.repeat}) | peak MiB | plan length | / BFS |")
    print("|---|---|--:|--:|--:|--:|")
    status = 0
    for size in args.sizes:
        path = world("maze", size, args.keys, args.seed, folder)
        todo = commands(path, folder, args.before)
        for name in ("crl plan", "crl plan (before)"):  # writes the bytecode cache, not timed
            if name in todo:
                measure(todo[name], env, folder, 3600)
        cpu: dict[str, list[float]] = {name: [] for name in todo}
        mib: dict[str, float] = {name: 0.0 for name in todo}
        lengths: dict[str, int | None] = {}
        for _ in range(args.repeat):
            for name, cmd in todo.items():
                sample = measure(cmd, env, folder, 3600)
                if sample.returncode != 0:
                    print(f"| {size}x{size} | {name} | failed: {sample.stderr[-200:]} |")
                    return 1
                cpu[name].append(sample.cpu)
                mib[name] = max(mib[name], sample.mib)
                lengths[name] = length(name, (folder / "stdout").read_text())
        checked = subprocess.run([*CRL, "check", str(folder / "plan.json")], env=env, capture_output=True, text=True)
        bfs = statistics.median(cpu["plain Python BFS"])
        for name in todo:
            median = statistics.median(cpu[name])
            print(f"| {size}x{size} | {name} | {median:.2f} | {mib[name]:.0f} | {lengths[name]} | {median / bfs:.1f} |")
        if len(set(lengths.values())) != 1:
            print(f"MISMATCH: {lengths}")
            status = 1
        if checked.returncode != 0:
            print(f"INVALID: crl check says {checked.stdout.strip()} {checked.stderr.strip()}")
            status = 1
    return status


if __name__ == "__main__":
    raise SystemExit(main())
