"""The DuckDB engine (crl/engine/duck.py) beside the Python engine and clingo, one process per run.

Each row is one workload of issue 18's table: tc_chain_1000, tc_rand (tc_random 1000), sg (depth 10), a
1000x1000 grid's reach read from a TSV file (`--facts`), the random-graph TC at about 10^7 facts (3,500 nodes),
same generation at depth 12 (22.4M facts) and the random-graph TC at about 9 x 10^7 facts (10,000 nodes).
Every row runs `crl run --count` with --engine python, duckdb and auto, with and without proofs, and clingo
(benchmarks/clingo_count.py) when the clingo package is installed, each under `/usr/bin/time -v`: wall seconds,
CPU seconds (user + system) and peak RSS, the median of --repeat runs (wall), and the derived fact counts, which
must agree (a disagreement prints MISMATCH and makes the exit code 1). A run past --timeout is killed and shown
as `timeout`.

    nice python benchmarks/duckdb.py --rows tc_chain_1000 tc_rand sg --repeat 3
    nice python benchmarks/duckdb.py --rows tc_random_3500 --repeat 1          # the big rows: one at a time
    nice python benchmarks/duckdb.py --rows tc_random_10000 --systems "duckdb" "duckdb no proofs" --repeat 1
    nice python benchmarks/duckdb.py --rows tc_random_10000 --systems "duckdb prove" --prove "path(1, 2)" --repeat 1

`--prove GOAL` adds the systems "python prove" and "duckdb prove": `crl prove GOAL FILE --engine E -o proof.json`
(the whole process: evaluation, then extraction), then `crl check proof.json`, whose verdict is printed.
"""

from __future__ import annotations

import argparse
import random
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import generate

HERE = Path(__file__).resolve().parent
CRL = [str(Path(sys.executable).parent / "crl")]
GRID_RULES = "% reach over a grid read from DIR/adj.tsv and DIR/start.tsv\n" \
             "reach(X) :- start(X).\nreach(Y) :- reach(X), adj(X, Y).\n"


def rows():
    return {
        "tc_chain_1000": lambda: generate.tc_chain(1000),
        "tc_rand": lambda: generate.tc_random(1000),
        "sg": lambda: generate.sg_tree(10),
        "grid_1000": lambda: None,
        "tc_random_3500": lambda: generate.tc_random(3500),
        "sg_12": lambda: generate.sg_tree(12),
        "tc_random_10000": lambda: generate.tc_random(10000),
    }


def write_grid(folder: Path, size: int = 1000, wall: float = 0.2, seed: int = 1) -> Path:
    """A size x size grid, each cell a wall with probability `wall` (seed 1), its open cells' moves as adj.tsv
    (cell y*size+x, both directions) and start.tsv (cell 0); the .crl holds only the rules."""
    rng = random.Random(seed)
    open_ = [[rng.random() >= wall or (x, y) == (0, 0) for x in range(size)] for y in range(size)]
    with open(folder / "adj.tsv", "w", encoding="utf-8") as f:
        for y in range(size):
            for x in range(size):
                if not open_[y][x]:
                    continue
                for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    nx, ny = x + dx, y + dy
                    if 0 <= nx < size and 0 <= ny < size and open_[ny][nx]:
                        f.write(f"{y * size + x}\t{ny * size + nx}\n")
    (folder / "start.tsv").write_text("0\n", encoding="utf-8")
    path = folder / "grid.crl"
    path.write_text(GRID_RULES, encoding="utf-8")
    return path


def run(cmd: list[str], timeout: float) -> dict:
    started = time.perf_counter()
    try:
        done = subprocess.run(["/usr/bin/time", "-v", *cmd], capture_output=True, text=True, cwd=HERE.parent,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"seconds": timeout, "cpu": None, "rss_mb": None, "out": "timeout"}
    seconds = time.perf_counter() - started
    err = done.stderr
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", err).group(1))
    system = float(re.search(r"System time \(seconds\): ([\d.]+)", err).group(1))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", err).group(1)) / 1024
    out = done.stdout
    if done.returncode != 0:
        lines = [line for line in err.splitlines() if not line.startswith("\t")]
        out = f"exit {done.returncode}: {lines[-1:] if lines else ''}"
    return {"seconds": seconds, "cpu": user + system, "rss_mb": rss, "out": out}


def count(output: str, pred: str) -> int | None:
    found = re.search(rf"^{pred}/\d+: ([\d,]+) fact", output, re.M)
    if found:
        return int(found.group(1).replace(",", ""))
    found = re.search(rf"{pred}\s+(\d+)", output)  # clingo_count.py
    return int(found.group(1)) if found else None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", nargs="*", default=None)
    parser.add_argument("--systems", nargs="*", default=None, help="e.g. python 'duckdb no proofs' clingo")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=600)
    parser.add_argument("--prove", default=None, help="a goal to prove with each engine, e.g. 'path(1, 2)'")
    args = parser.parse_args()
    table = rows()
    chosen = args.rows or list(table)
    clingo = _has_module("clingo")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'workload':<16} {'system':<18} {'wall s':>8} {'cpu s':>8} {'peak MB':>8} {'facts':>10}", flush=True)
        for name in chosen:
            inst = table[name]()
            extra: list[str] = []
            if inst is None:  # the grid, its facts in a file
                folder = Path(tmp) / name
                folder.mkdir()
                path = write_grid(folder)
                extra = ["--facts", str(folder)]
                pred, asp = "reach", None
            else:
                path = Path(tmp) / f"{name}.crl"
                path.write_text(inst.crl)
                pred, asp = inst.derived[0], inst.asp
            systems = {f"{engine}{' no proofs' if not proofs else ''}":
                       CRL + ["run", str(path), *extra, "--count", "--engine", engine] + ([] if proofs else ["--no-proofs"])
                       for proofs in (True, False) for engine in ("python", "duckdb", "auto")}
            proof = Path(tmp) / "proof.json"
            if args.prove is not None:
                systems.update({f"{engine} prove": CRL + ["prove", args.prove, str(path), *extra, "--engine", engine,
                                                          "-o", str(proof)] for engine in ("python", "duckdb")})
            if clingo and asp is not None:
                lp = Path(tmp) / f"{name}.lp"
                lp.write_text(asp)
                systems["clingo"] = [sys.executable, str(HERE / "clingo_count.py"), str(lp), pred]
            if args.systems is not None:
                systems = {k: v for k, v in systems.items() if k in args.systems}
            counts = set()
            for label, cmd in systems.items():
                results = [run(cmd, args.timeout) for _ in range(args.repeat)]
                best = sorted(results, key=lambda r: r["seconds"])[len(results) // 2]
                facts = count(best["out"], pred)
                if label.endswith(" prove"):  # no count: the verdict of the independent checker instead
                    facts = None
                    if best["out"] != "timeout" and not best["out"].startswith("exit"):
                        checked = subprocess.run([*CRL, "check", str(proof)], capture_output=True, text=True)
                        best["out"] = f"check exit {checked.returncode}: {checked.stdout.strip()[:40]}"
                        bad |= checked.returncode != 0
                elif best["out"] != "timeout":
                    counts.add(facts)
                cpu = f"{best['cpu']:.1f}" if best["cpu"] is not None else "-"
                rss = f"{best['rss_mb']:.0f}" if best["rss_mb"] is not None else "-"
                shown = f"{facts:,}" if facts is not None else best["out"].strip()[:60]
                print(f"{name:<16} {label:<18} {statistics.median(r['seconds'] for r in results):>8.2f} {cpu:>8} "
                      f"{rss:>8} {shown:>10}", flush=True)
            if len(counts) > 1:
                print(f"{name}: MISMATCH {sorted(counts, key=str)}")
                bad = 1
    return bad


def _has_module(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


if __name__ == "__main__":
    sys.exit(main())
