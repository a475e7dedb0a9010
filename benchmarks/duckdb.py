"""The DuckDB engine (crl/engine/duck.py) beside the Python engine and clingo, in one process per run.

Each row: one workload of benchmarks/generate.py (tc_chain, tc_random, sg) or a random-graph TC, evaluated by
`crl run --count` with --engine python, duckdb and auto, with and without proofs, and by clingo when it is
installed; wall seconds of the whole process, the median of --repeat runs, and the derived fact counts, which
must agree (a disagreement is printed as MISMATCH and makes the exit code 1).

    python benchmarks/duckdb.py                    # every row, median of 3
    python benchmarks/duckdb.py --rows tc_random --repeat 1
"""

from __future__ import annotations

import argparse
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import generate

HERE = Path(__file__).resolve().parent
CRL = [str(Path(sys.executable).parent / "crl")]


def rows():
    return {
        "tc_chain_1000": generate.tc_chain(1000),
        "tc_random_1000": generate.tc_random(1000),
        "sg_12": generate.sg_tree(12),
        "tc_random_3000": generate.tc_random(3000),
    }


def run(cmd: list[str]) -> tuple[float, str]:
    started = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE.parent)
    seconds = time.perf_counter() - started
    if done.returncode != 0:
        return seconds, f"exit {done.returncode}: {done.stderr.strip().splitlines()[-1:]}"
    return seconds, done.stdout


def count(output: str, pred: str) -> int | None:
    found = re.search(rf"^{pred}/\d+: ([\d,]+) fact", output, re.M)
    if found:
        return int(found.group(1).replace(",", ""))
    found = re.search(rf"{pred}\s+(\d+)", output)  # clingo_count.py
    return int(found.group(1)) if found else None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", nargs="*", default=None)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    table = rows()
    chosen = args.rows or list(table)
    clingo = shutil.which("clingo") is not None or _has_module("clingo")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'workload':<16} {'system':<22} {'seconds':>8} {'facts':>10}")
        for name in chosen:
            inst = table[name]
            path = Path(tmp) / f"{name}.crl"
            path.write_text(inst.crl)
            pred = inst.derived[0]
            systems = {f"crl {engine}{' no proofs' if not proofs else ''}":
                       CRL + ["run", str(path), "--count", "--engine", engine] + ([] if proofs else ["--no-proofs"])
                       for proofs in (True, False) for engine in ("python", "duckdb", "auto")}
            if clingo and inst.asp is not None:
                lp = Path(tmp) / f"{name}.lp"
                lp.write_text(inst.asp)
                systems["clingo"] = [sys.executable, str(HERE / "clingo_count.py"), str(lp), pred]
            counts = set()
            for label, cmd in systems.items():
                times, result = [], None
                for _ in range(args.repeat):
                    seconds, result = run(cmd)
                    times.append(seconds)
                facts = count(result, pred)
                counts.add(facts)
                print(f"{name:<16} {label:<22} {statistics.median(times):>8.2f} {facts if facts is not None else result!s:>10}",
                      flush=True)
            if len(counts) > 1:
                print(f"{name}: MISMATCH {sorted(counts, key=str)}")
                bad = 1
    return bad


def _has_module(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


if __name__ == "__main__":
    sys.exit(main())
