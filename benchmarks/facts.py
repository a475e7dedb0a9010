"""How fast crl reads facts from a file, and what each costs in memory, against a plain set-of-tuples reader.

    python benchmarks/facts.py --facts 5000000 --repeat 3        # whole processes: seconds, CPU, peak RSS
    python benchmarks/facts.py --facts 200000 --breakdown         # in process: bytes per fact, by structure

Writes DIR/edge.tsv with N distinct random edges between N/5 integer nodes (seed 1), then measures, each as its own
process through measure.py (interleaved, median of --repeat):
- `crl run trivial.crl --facts DIR --count` (proofs on, the default) on `into_one(X) :- edge(X, 1).`, which
  derives a handful of facts: the run is the facts' loading;
- a plain reader, `len({tuple(map(int, line.split("\\t"))) for line in file})`: the set of tuples any Python
  program would hold;
- with --symbols, the nodes are symbols (`n17`) and the plain reader keeps the split strings;
- with --crl-text, `crl run` on the same facts written as `edge(a, b).` lines (the grammar's fast path).
`--index-build` times building the index on position 0 in process: the engine's loop against bulk groupings.
`--breakdown` loads the program in this process and counts, with tracemalloc, what the program's fact sets, the
engine's relation and its index, and provenance hold per fact.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
PROGRAM = "into_one(X) :- edge(X, 1).\n"
PLAIN = ("import sys\nwith open(sys.argv[1], encoding='utf-8') as f:\n"
         "    rows = {tuple(map(int, line.split('\\t'))) for line in f}\nprint(len(rows))\n")
PLAIN_SYMBOLS = ("import sys\nwith open(sys.argv[1], encoding='utf-8') as f:\n"
                 "    rows = {tuple(line.rstrip('\\n').split('\\t')) for line in f}\nprint(len(rows))\n")


def write_facts(folder: Path, n: int, symbols: bool = False) -> int:
    """DIR/edge.tsv with `n` distinct random edges over n // 5 nodes (named `n17` with `symbols`, else
    integers); returns how many were written."""
    rng = random.Random(1)
    nodes = max(2, n // 5)
    edges: set[tuple[int, int]] = set()
    while len(edges) < n:
        edges.add((rng.randrange(nodes), rng.randrange(nodes)))
    with open(folder / "edge.tsv", "w", encoding="utf-8") as f:
        name = "n" if symbols else ""
        f.write("".join(f"{name}{a}\t{name}{b}\n" for a, b in edges))
    (folder / "trivial.crl").write_text(PROGRAM, encoding="utf-8")
    (folder / "plain.py").write_text(PLAIN_SYMBOLS if symbols else PLAIN, encoding="utf-8")
    return len(edges)


def measure(cmd: list[str], folder: Path, timeout: float) -> dict:
    wrapper = [sys.executable, "-I", "-S", str(HERE / "measure.py"), str(folder / "out"), str(folder / "err"),
               str(timeout), "--", *cmd]
    result = json.loads(subprocess.run(wrapper, capture_output=True, text=True, check=True).stdout)
    if result["returncode"] != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {(folder / 'err').read_text()[-500:]}")
    result["out"] = (folder / "out").read_text().strip()
    return result


def breakdown(folder: Path, n: int) -> None:
    """Bytes per fact held by each structure, counted by tracemalloc in this process."""
    import gc
    import tracemalloc

    import crl
    from crl.engine.evaluate import make_relations

    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    program = crl.load(folder / "trivial.crl", facts=folder)
    loaded = tracemalloc.get_traced_memory()[0]
    relations = make_relations(program)
    in_relation = tracemalloc.get_traced_memory()[0]
    relations["edge"].index((1,))
    indexed = tracemalloc.get_traced_memory()[0]
    peak = tracemalloc.get_traced_memory()[1]
    del relations
    model = crl.evaluate(program)
    evaluated = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    facts = len(program.facts["edge"])
    print(f"{facts} facts ({n} asked for); bytes per fact:")
    print(f"  the program's fact set (tuples, their integers, the set): {(loaded - base) / facts:7.1f}")
    print(f"  the engine's relation (the same Rows, handed over):       {(in_relation - loaded) / facts:7.1f}")
    print(f"  one hash index on one position:                           {(indexed - in_relation) / facts:7.1f}")
    print(f"  the evaluated model, proofs on (relation, index, derived): {(evaluated - loaded) / facts:7.1f}")
    print(f"  peak while loading, per fact:                             {(peak - base) / facts:7.1f}")
    print(f"  derived: {len(model.facts('into_one'))} into_one facts")


def index_build(folder: Path) -> None:
    """CPU seconds, in this process, to build the hash index on position 0 of the loaded edges: the engine's
    loop (`Relation.index`) against two bulk groupings, which must give the same index, bucket order included."""
    import gc
    import time
    from itertools import groupby
    from operator import itemgetter

    import crl
    from crl.engine.relation import Relation

    rows = crl.load(folder / "trivial.crl", facts=folder).facts["edge"]
    key = itemgetter(0)

    def engine():
        rel = Relation("edge", 2)
        rel.add_inputs(rows, share=True)
        return rel.index((0,))

    def sort_groupby():  # sorted is stable: each bucket keeps the rows' order
        grouped = {k: dict.fromkeys(g) for k, g in groupby(sorted(rows, key=key), key)}
        return {k: grouped[k] for k in dict.fromkeys(map(key, rows))}

    def lists_then_dicts():
        lists: dict = {}
        add = lists.setdefault
        for row in rows:
            add(key(row), []).append(row)
        return {k: dict.fromkeys(v) for k, v in lists.items()}

    gc.disable()
    reference = None
    for name, build in {"engine loop": engine, "sorted + groupby": sort_groupby,
                        "setdefault lists, then dicts": lists_then_dicts}.items():
        started = time.process_time()
        built = build()
        seconds = time.process_time() - started
        reference = reference or built
        assert list(built) == list(reference) and all(list(built[k]) == list(reference[k]) for k in reference)
        print(f"{name:30}{seconds:7.2f} s CPU")
        del built


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--facts", type=int, default=5_000_000, metavar="N")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--crl-text", action="store_true", help="also run crl on the facts written as .crl lines")
    parser.add_argument("--symbols", action="store_true", help="nodes named n17 (symbols), not integers")
    parser.add_argument("--index-build", action="store_true", help="ways of building an index, in process")
    parser.add_argument("--breakdown", action="store_true", help="bytes per fact by structure, in process")
    parser.add_argument("--workdir", metavar="DIR", help="keep the files here (default: a temporary folder)")
    parser.add_argument("--timeout", type=float, default=600)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.workdir or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        n = write_facts(folder, args.facts, args.symbols)
        if args.breakdown:
            breakdown(folder, n)
            return
        if args.index_build:
            index_build(folder)
            return
        crl_bin = str(Path(sys.executable).parent / "crl")
        engines = {"crl --facts": [sys.executable, crl_bin, "run", str(folder / "trivial.crl"), "--facts",
                                   str(folder), "--count"],
                   "plain set of tuples": [sys.executable, str(folder / "plain.py"), str(folder / "edge.tsv")]}
        if args.crl_text:
            with open(folder / "text.crl", "w", encoding="utf-8") as f:
                f.write(PROGRAM + "".join(f"edge({line.replace(chr(9), ',')}).\n"
                                          for line in (folder / "edge.tsv").read_text().splitlines()))
            engines["crl .crl facts"] = [sys.executable, crl_bin, "run", str(folder / "text.crl"), "--count"]
        samples: dict[str, list[dict]] = {name: [] for name in engines}
        for _ in range(args.repeat):
            for name, cmd in engines.items():
                samples[name].append(measure(cmd, folder, args.timeout))
        print(f"{n:,} facts in edge.tsv ({(folder / 'edge.tsv').stat().st_size / 2**20:.0f} MiB), median of "
              f"{args.repeat}:")
        print(f"{'':22}{'seconds':>9}{'cpu s':>8}{'MiB':>7}{'bytes/fact':>12}  output")
        medians = {}
        for name, runs in samples.items():
            seconds = statistics.median(r["seconds"] for r in runs)
            cpu = statistics.median(r["cpu"] for r in runs)
            mib = statistics.median(r["maxrss_kib"] for r in runs) / 1024
            medians[name] = (seconds, cpu, mib)
            print(f"{name:22}{seconds:9.2f}{cpu:8.2f}{mib:7.0f}{mib * 2**20 / n:12.0f}  {runs[-1]['out'].splitlines()[0]}")
        crl_s, crl_cpu, crl_mib = medians["crl --facts"]
        plain_s, plain_cpu, plain_mib = medians["plain set of tuples"]
        print(f"crl / plain: {crl_s / plain_s:.2f}x the time ({crl_cpu / plain_cpu:.2f}x CPU), "
              f"{crl_mib / plain_mib:.2f}x the peak memory")


if __name__ == "__main__":
    main()
