"""How long coqc takes to accept crl proofs exported to Coq (`crl.export.coq`), and how much memory.

    python benchmarks/coq.py                              # the paper's plan, the 300 x 300 maze, chains
    python benchmarks/coq.py --chains 10000 100000 --repeat 1
    python benchmarks/coq.py --no-plans --chains 100000 --repeat 1 --unlimited-stack

Cases: the plan proof of worlds/paper.crl; the plan proof of the 300 x 300 maze with 4 keys (tests/gridgen.py,
seed 1, as benchmarks/grid.py makes it); and the proof of r(N) on the chain `r(X) :- s(X). r(Y) :- r(X), e(X, Y).`
over N edges (N + 1 steps, N + 1 axioms). Each proof is written as proof.json, exported to a .v file, and
`coqc -noglob` runs on it as its own process under measure.py (wall time, CPU time, peak RSS; the median of
--repeat runs). The verdict column is coqc's `Print Assumptions goal`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run import child_env, measure  # noqa: E402


def cases(chains: list[int], folder: Path, plans: bool = True):
    """(name, proof steps, proof as a dict) for each case, built in this process."""
    import crl
    from crl.proof import extract

    yield from _plans(folder) if plans else ()
    for n in chains:
        program = crl.parse("r(X) :- s(X). r(Y) :- r(X), e(X, Y).")
        program.add_facts("s", [(0,)])
        program.add_facts("e", [(i, i + 1) for i in range(n)])
        proof = extract(crl.evaluate(program), "r", (n,))
        yield f"chain {n:,}", proof.steps, proof.to_json()


def _plans(folder: Path):
    import crl

    plan = crl.plan(crl.load(HERE.parent / "worlds" / "paper.crl"))
    yield "paper plan (17 moves)", plan.proof.steps, plan.proof.to_json()
    maze = folder / "maze-300-k4-s1.crl"
    maze.write_text(subprocess.run([sys.executable, str(HERE.parent / "tests" / "gridgen.py"), "--kind", "maze",
                                    "--size", "300", "--keys", "4", "--seed", "1"],
                                   capture_output=True, text=True, check=True).stdout)
    plan = crl.plan(crl.load(maze))
    yield f"maze 300 x 300, 4 keys ({plan.length:,} moves)", plan.proof.steps, plan.proof.to_json()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--chains", type=int, nargs="*", default=[10_000, 100_000])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-plans", action="store_true", help="only the chains")
    parser.add_argument("--unlimited-stack", action="store_true", help="run coqc under `ulimit -s unlimited` "
                        "(Print Assumptions recurses along the proof: about 100,000 nodes deep needs it)")
    args = parser.parse_args(argv)
    if shutil.which("coqc") is None:
        print("coqc not found; install it with: apt-get update && apt-get install -y coq", file=sys.stderr)
        return 2
    from crl.export import export_coq

    folder = Path(tempfile.mkdtemp(prefix="crl-coq-"))
    env = child_env(folder)
    version = subprocess.run(["coqc", "--version"], capture_output=True, text=True).stdout.split("\n")[0]
    stack = "; under ulimit -s unlimited" if args.unlimited_stack else ""
    print(f"{version}; coqc -noglob, median of {args.repeat}{stack}\n")
    print("| proof | steps | .v MiB | coqc: seconds | CPU s | peak MiB | Print Assumptions |")
    print("|---|--:|--:|--:|--:|--:|---|")
    for i, (name, steps, data) in enumerate(cases(args.chains, folder, not args.no_plans)):
        path = folder / f"Proof{i}.v"
        path.write_text(export_coq(json.dumps(data)), encoding="utf-8")
        command = ["coqc", "-noglob", str(path)]
        if args.unlimited_stack:
            command = ["sh", "-c", 'ulimit -s unlimited && exec "$@"', "sh", *command]
        samples = [measure(command, env, folder, 3600) for _ in range(args.repeat)]
        out = (folder / "stdout").read_text()
        verdict = ("closed (no axioms)" if "Closed under the global context" in out else
                   "axioms: " + out.split("\n", 1)[-1].strip()[:40] if samples[-1].returncode == 0 else
                   f"REJECTED: {samples[-1].stderr.strip()[-200:]}")
        seconds = sorted(s.seconds for s in samples)[len(samples) // 2]
        cpu = sorted(s.cpu for s in samples)[len(samples) // 2]
        mib = max(s.mib for s in samples)
        print(f"| {name} | {steps:,} | {path.stat().st_size / 2**20:.1f} | {seconds:.2f} | {cpu:.2f} | {mib:,.0f} | "
              f"{verdict} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
