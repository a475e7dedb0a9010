"""How long parsing 100,000 fact lines takes, in process: this checkout's parser against another version of it.

    git show b5a5da2:crl/syntax/parse.py > /tmp/old_parse.py
    python benchmarks/parse_facts.py --against /tmp/old_parse.py

Two texts: plain fact lines, and the same with a rule and a `%` comment on every tenth line.
Runs alternate between the two parsers (the machine's load hits both alike); each figure is
the least CPU time of the runs. `--no-gc` keeps the cycle collector off throughout, which
shows the parsers' own work without the collector's.
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import time

import crl.syntax.parse as current


def texts(n: int) -> dict[str, str]:
    plain = "".join(f"edge({i}, n{i % 97}).\n" for i in range(n))
    comments = "path(X, Y) :- edge(X, Y). % rule\n" + "".join(
        f"edge({i}, n{i % 97}).{' % c' if i % 10 == 0 else ''}\n" for i in range(n))
    return {"plain": plain, "comments": comments}


def load(path: str):
    spec = importlib.util.spec_from_file_location("other_parse", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.grammar_text = current.grammar_text  # the copy is outside the checkout that holds the grammar
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="PARSE.py", help="another crl/syntax/parse.py to compare with")
    parser.add_argument("--lines", type=int, default=100_000)
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--no-gc", action="store_true")
    args = parser.parse_args()
    parsers = {"this": current}
    if args.against:
        parsers["other"] = load(args.against)
    for module in parsers.values():
        module.parse_text("p(1).")  # builds lark's tables
    if args.no_gc:
        gc.disable()
    for name, text in texts(args.lines).items():
        best = {label: float("inf") for label in parsers}
        for _ in range(args.runs):
            for label, module in parsers.items():
                start = time.process_time()
                module.parse_text(text)
                best[label] = min(best[label], time.process_time() - start)
        shown = ", ".join(f"{label} {seconds * 1000:.0f} ms" for label, seconds in best.items())
        ratio = f", this/other {best['this'] / best['other']:.3f}" if "other" in best else ""
        print(f"{name}: {shown}{ratio}")


if __name__ == "__main__":
    main()
