"""The `crl` command: arguments -> crl.api -> output and exit codes.

Exit codes: 0 success; 1 a "no" (goal not derivable, proof invalid, world unsolvable);
2 bad input (parse, program, world or usage errors, unreadable proof files); 3 an internal error.
Every error is printed as its message, never as a traceback (set CRL_DEBUG=1 to see one).
Output files are written atomically: to a temporary file beside the target, then renamed.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
from pathlib import Path

from crl import __version__
from crl.errors import CrlError, UsageError


def write_atomic(path: str | Path, text: str) -> None:
    """Write `text` to `path` so that a reader sees the old file or the whole new one, never a part."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise UsageError(f"cannot write {target}: no directory {directory}")
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _load(paths):
    from crl import api

    program = api.load(*paths) if len(paths) > 1 else api.load(paths[0])
    for warning in program.warnings:
        print(warning, file=sys.stderr)
    return program


# crl run ----------------------------------------------------------------------------------------------------

def _format_answers(query, rows) -> list[str]:
    from crl.syntax.nodes import format_value

    lines = [str(query)]
    if not query.variables:
        lines.append("true" if rows else "false")
        return lines
    for row in rows:
        lines.append(", ".join(f"{v} = {format_value(x)}" for v, x in zip(query.variables, row)))
    lines.append(f"({len(rows)} answer{'s' * (len(rows) != 1)})")
    return lines


def cmd_run(args) -> int:
    from crl import api
    from crl.engine.model import sorted_rows
    from crl.syntax.nodes import formatter

    program = _load(args.files)
    queries = [api.parse_query(q, "--query") for q in args.query] if args.query else list(program.queries)
    show_all = args.all or not queries
    # Only what the queries depend on is evaluated, unless every relation is to be printed.
    goals = None if show_all else {atom.pred for q in queries for atom in q.atoms()}
    model = api.evaluate(program, proofs=not args.no_proofs, goals=goals)
    answered = [model.answers(q) for q in queries]
    preds = sorted(model.relations() if args.all else model.program.derived())
    out = sys.stdout
    if args.count:
        for q, rows in answered:
            out.write(f"{q}  {len(rows)} answer{'s' * (len(rows) != 1)}\n")
        if show_all:
            for p in preds:
                count = len(model.relation(p))
                out.write(f"{p}/{model.program.arities[p][0]}: {count} fact{'s' * (count != 1)}\n")
        return 0
    if args.format == "json":
        data = {"queries": [{"query": str(q), "variables": q.variables,
                             "answers": [dict(zip(q.variables, row)) for row in rows] if q.variables else bool(rows)}
                            for q, rows in answered]}
        if show_all:
            data["relations"] = {p: [list(r) for r in sorted_rows(model.relation(p).facts)] for p in preds}
        out.write(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    elif args.format == "csv":
        writer = csv.writer(out, lineterminator="\n")
        for q, rows in answered:
            writer.writerow(["query", *q.variables] if q.variables else ["query", "holds"])
            writer.writerows([str(q), *row] for row in rows) if q.variables else \
                writer.writerow([str(q), "true" if rows else "false"])
        if show_all:
            for p in preds:
                writer.writerows([p, *row] for row in sorted_rows(model.relation(p).facts))
    else:
        fmt = formatter()
        blocks = ["\n".join(_format_answers(q, rows)) for q, rows in answered]
        for block in blocks:
            out.write(block + "\n\n")
        if show_all:
            for p in preds:
                facts = sorted_rows(model.relation(p).facts)
                out.write(f"% {p}: {len(facts)} fact{'s' * (len(facts) != 1)}\n")
                _write_facts(out, p, facts, fmt)
    return 0


def _write_facts(out, pred: str, rows: list[tuple], fmt) -> None:
    """`pred(a,1).` lines, fast: when every value prints as itself (integers, bare symbols), one
    %-template per relation formats each row in C; otherwise each value goes through `fmt`."""
    if not rows:
        return
    if not rows[0]:
        out.write(f"{pred}.\n")
        return
    plain = all(type(v) is int or fmt(v) == v for v in {v for row in rows for v in row})
    if plain:
        template = pred + "(" + ",".join(["%s"] * len(rows[0])) + ").\n"
        for start in range(0, len(rows), 65536):
            out.write("".join([template % row for row in rows[start:start + 65536]]))
    else:
        out.writelines(f"{pred}({','.join(map(fmt, row))}).\n" for row in rows)


# crl show ---------------------------------------------------------------------------------------------------

def cmd_show(args) -> int:
    from crl.engine.compile import compile_variant
    from crl.engine.evaluate import make_relations
    from crl.engine.joins import plan_rule
    from crl.syntax import nodes as n

    program = _load(args.files)
    lines: list[str] = []
    if args.stage == "clauses":
        for clause in program.rules:
            lines.append(f"r{clause.id}: {clause}    % {clause.where}")
        facts = sum(len(rows) for rows in program.facts.values())
        lines.append(f"% {len(program.rules)} rule{'s' * (len(program.rules) != 1)}, {facts} input "
                     f"fact{'s' * (facts != 1)} in {len(program.facts)} relation"
                     + "s" * (len(program.facts) != 1))
    elif args.stage == "strata":
        derived = program.derived()
        inputs = sorted(p for p in program.arities if p not in derived)
        lines.append(f"input: {', '.join(f'{p}/{program.arities[p][0]}' for p in inputs) or '(none)'}")
        for layer in program.strata.layers:
            sccs = []
            for scc in layer.sccs:
                names = ", ".join(f"{p}/{program.arities[p][0]}" for p in sorted(scc))
                recursive = any(program.strata.graph.has_edge(a, b) for a in scc for b in scc)
                sccs.append(f"{{{names}}}" + (" recursive" if recursive else ""))
            lines.append(f"stratum {layer.index}: " + "; ".join(sccs))
            for clause in layer.rules:
                lines.append(f"    r{clause.id}: {clause}")
    elif args.stage == "joins":
        relations = make_relations(program)
        for layer in program.strata.layers:
            for clause in layer.rules:
                lines.append(f"r{clause.id}: {clause.text or clause}    % {clause.where}")
                variants = [None] + [i for i, lit in enumerate(clause.body)
                                     if isinstance(lit, n.Atom) and lit.pred in layer.predicates]
                for variant in variants:
                    label = "all facts" if variant is None else f"Δ{clause.body[variant].pred}"
                    lines.append(f"  {label:>12}: " + "; ".join(s.describe() for s in plan_rule(clause, variant)))
                    if args.code:
                        # Nothing derived is evaluated here, so only input relations count as complete.
                        compiled = compile_variant(clause, variant, relations, relations[clause.head.pred], True,
                                                   program.derived())
                        lines.extend("      " + line for line in compiled.source.splitlines())
    else:  # ast
        for item in _items(args.files):
            lines.append(f"{type(item).__name__}: {item if not isinstance(item, n.GridBlock) else 'grid'}"
                         f"    % {getattr(item, 'span', None) or ''}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def _items(paths):
    from crl.syntax import load_items

    items = []
    for path in paths:
        items.extend(load_items(path))
    return items


# crl prove / check -------------------------------------------------------------------------------------------

def cmd_prove(args) -> int:
    from crl import api
    from crl.proof import prove

    from crl.proof import goal_atom

    program = _load(args.files)
    goals = [g for g in args.goal.split(";") if g.strip()]
    atoms = [goal_atom(g) for g in goals]
    model = api.evaluate(program, goals=[atom.pred for atom in atoms])
    if len(goals) > 1:
        return _prove_chain(model, goals, args)
    try:
        proofs = prove(model, args.goal, every=args.all)
    except UsageError as exc:
        if exc.code == "not_derivable":
            print(f"not derivable: {exc.message}", file=sys.stderr)
            return 1
        raise
    if args.format == "json" or (args.output and args.format is None):
        data = [p.to_json() for p in proofs]
        text = json.dumps(data if args.all else data[0], indent=1, ensure_ascii=False) + "\n"
    elif args.format == "dot":
        text = "".join(p.to_dot() for p in proofs)
    else:
        text = "\n".join(p.to_text() for p in proofs)
    if args.output:
        write_atomic(args.output, text)
        first = proofs[0]
        print(f"proved {first.goal.fact}: {first.steps} step{'s' * (first.steps != 1)}, "
              f"{first.axioms} axiom{'s' * (first.axioms != 1)}"
              + (f" (+{len(proofs) - 1} more answers)" if len(proofs) > 1 else "") + f"; wrote {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def _prove_chain(model, goals, args) -> int:
    from crl.proof import prove_chain

    try:
        chain = prove_chain(model, goals)
    except UsageError as exc:
        if exc.code == "not_derivable":
            print(f"not derivable: {exc.message}", file=sys.stderr)
            return 1
        raise
    if args.format == "json" or (args.output and args.format is None):
        text = json.dumps(chain.proof.to_json(), indent=1, ensure_ascii=False) + "\n"
    elif args.format == "dot":
        text = chain.proof.to_dot()
    else:
        text = chain.to_text()
    if args.output:
        write_atomic(args.output, text)
        print(chain.to_text().split("\n\n")[0] + f"\nwrote {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def cmd_check(args) -> int:
    from crl import api
    from crl import checker

    try:
        raw = Path(args.proof).read_bytes()
    except OSError as exc:
        raise UsageError(f"cannot read {args.proof}: {exc.strerror or exc}") from None
    try:
        result = api.check(raw, program=_load([args.program]) if args.program else None)
    except checker.ProofFormatError as exc:
        print(f"error: {args.proof}: {exc}", file=sys.stderr)
        return 2
    print(result.message)
    return 0 if result.valid else 1


# crl plan ---------------------------------------------------------------------------------------------------

def cmd_plan(args) -> int:
    from crl import api
    from crl.grid import events, render_svg
    from crl.planning import describe, to_json

    program = _load(args.files)
    via = None
    if args.via:
        from crl.planning.chain import plan_via

        via = plan_via(program, args.via)
        result = via.plan
    else:
        result = api.plan(program)
    if args.output and result.solvable:
        write_atomic(args.output, json.dumps(result.proof.to_json(), indent=1, ensure_ascii=False) + "\n")
    if args.svg:
        pickups, openings = events(result.world, result.path) if result.solvable else ([], [])
        write_atomic(args.svg, render_svg(result.world, result.path or None, pickups, openings))
    if args.format == "json":
        data = to_json(result)
        if via is not None:
            data["segments"] = [{"subgoal": seg.subgoal, "length": seg.length, "end": list(seg.end),
                                 "lemma": seg.lemma} for seg in via.segments]
            data["optimum"] = via.optimum
        sys.stdout.write(json.dumps(data, ensure_ascii=False) + "\n")
    else:
        sys.stdout.write(via.describe() if via is not None else describe(result))
    return 0 if result.solvable else 1


def cmd_compare(args) -> int:
    from crl import api
    from crl.planning.experiment import ProgressBar, compare, render_table, to_json
    from crl.planning.qlearning import QConfig

    program = _load(args.files)
    first = api.plan(program)
    world = first.world  # with the cells and moves the world's rules block, for the simulator
    config = QConfig(episodes=args.episodes, seed=0) if args.episodes else QConfig()
    if args.seeds < 1:
        raise UsageError("--seeds needs at least 1")
    with ProgressBar(sys.stdout, "q-learning") as bar:
        comparison = compare(world, lambda _world: api.plan(program), config, range(args.seeds),
                             label=", ".join(args.files), progress=bar)
    data = to_json(comparison)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "comparison.json", json.dumps(data, indent=1) + "\n")
        written = [out / "comparison.json"]
        try:
            from crl.planning.figures import write_figures

            written += write_figures(comparison, world, out)
        except ImportError as exc:
            print(f"figures skipped: {exc}", file=sys.stderr)
        print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    if args.format == "json":
        sys.stdout.write(json.dumps(data, indent=1) + "\n")
    else:
        table = render_table(comparison)
        sys.stdout.write(table if table.endswith("\n") else table + "\n")
    return 0


def cmd_explain(args) -> int:
    from crl import api
    from crl.planning.chain import explain_text, summarize, summarize_json

    if args.file.endswith(".json"):
        from crl import checker

        try:
            raw = Path(args.file).read_bytes()
        except OSError as exc:
            raise UsageError(f"cannot read {args.file}: {exc.strerror or exc}") from None
        try:
            result = checker.check(raw)
        except checker.ProofFormatError as exc:
            print(f"error: {args.file}: {exc}", file=sys.stderr)
            return 2
        if not result.valid:
            print(f"not explained, the proof does not check: {result.message}", file=sys.stderr)
            return 1
        sys.stdout.write(summarize_json(json.loads(raw)))
        return 0
    program = _load([args.file])
    if program.world is None:
        if not args.goal:
            raise UsageError(f"{args.file} has no grid block: name a goal to explain, e.g. --goal 'path(a, d)'")
        model = api.evaluate(program, goals=[args.goal.split("(")[0].strip()])
        sys.stdout.write(summarize(model.proof(args.goal)))
        return 0
    result = api.plan(program)
    sys.stdout.write(explain_text(result))
    return 0 if result.solvable else 1


# the parser --------------------------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="crl", description="A Datalog engine whose every answer comes with a "
                                     "proof, and a planner built on it.")
    parser.add_argument("--version", action="version", version=f"crl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="evaluate programs and answer their ?- queries",
                         description="Evaluate .crl files together and print the answers to their ?- queries "
                                     "(or every derived relation when there are none).")
    run.add_argument("files", nargs="+", metavar="FILE.crl")
    run.add_argument("--query", "-q", action="append", metavar="Q", help="ask Q instead of the file's queries "
                     "(repeatable), e.g. 'path(a, X)'")
    run.add_argument("--all", action="store_true", help="also print every relation, input ones included")
    run.add_argument("--format", choices=["text", "json", "csv"], default="text")
    run.add_argument("--no-proofs", action="store_true", help="do not record provenance (faster, less memory)")
    run.add_argument("--count", action="store_true", help="print how many answers and facts, not the facts")
    run.set_defaults(handler=cmd_run)

    show = sub.add_parser("show", help="print what a stage made of a program",
                          description="Print one stage's output: ast (parsed items), clauses (after lowering), "
                                      "strata (evaluation layers), joins (the join order of every rule variant).")
    show.add_argument("stage", choices=["ast", "clauses", "strata", "joins"])
    show.add_argument("files", nargs="+", metavar="FILE.crl")
    show.add_argument("--code", action="store_true", help="with joins: also print the generated Python")
    show.set_defaults(handler=cmd_show)

    prove = sub.add_parser("prove", help="prove a goal and print or save the proof",
                           description="Prove GOAL from the program. With variables in GOAL, proves the answer with "
                                       "the smallest proof (--all: every answer). Exit 1 if not derivable.")
    prove.add_argument("goal", metavar="GOAL", help="an atom, e.g. 'path(a, d)'; several separated by ';' are "
                       "proved in order, each reusing what the earlier ones established, as one proof")
    prove.add_argument("files", nargs="+", metavar="FILE.crl")
    prove.add_argument("-o", "--output", metavar="proof.json", help="write the proof here (JSON unless --format)")
    prove.add_argument("--format", choices=["text", "json", "dot"], default=None)
    prove.add_argument("--all", action="store_true", help="prove every answer of GOAL")
    prove.set_defaults(handler=cmd_prove)

    check = sub.add_parser("check", help="verify a proof file with the independent checker",
                           description="Verify proof.json with crl's independent checker (standard library only, "
                                       "shares no code with the engine). Exit 0 valid, 1 invalid, 2 unreadable.")
    check.add_argument("proof", metavar="proof.json")
    check.add_argument("--program", metavar="FILE.crl", help="also verify that the proof's program is this one "
                       "(uses crl's parser)")
    check.set_defaults(handler=cmd_check)

    plan = sub.add_parser("plan", help="the shortest plan of a gridworld, each step justified by its proof",
                          description="Plan in a world file (a grid block plus optional rules): the shortest "
                                      "sequence of moves to a goal, found by proving a plan_goal fact. Exit 1 "
                                      "with an explanation if no goal is reachable.")
    plan.add_argument("files", nargs="+", metavar="WORLD.crl")
    plan.add_argument("--format", choices=["text", "json"], default="text")
    plan.add_argument("-o", "--output", metavar="proof.json", help="write the plan's proof here")
    plan.add_argument("--svg", metavar="FILE.svg", help="draw the map and the plan as SVG")
    plan.add_argument("--via", metavar="SUBGOALS", help="plan through ordered subgoals, e.g. "
                      "'has_key(a); at(3, 4); has_key(b)': each segment optimal from where the last one ended")
    plan.set_defaults(handler=cmd_plan)

    compare = sub.add_parser("compare", help="the paper's experiment: the planner against Q-learning",
                             description="Run the constructive planner once and a tabular Q-learning agent over "
                                         "several seeds in the same simulator; print invalid actions, episodes "
                                         "until a stable policy, plan length against the optimum, wall time and "
                                         "whether each action is justified (docs/experiment.md).")
    compare.add_argument("files", nargs="+", metavar="WORLD.crl")
    compare.add_argument("--episodes", type=int, metavar="N", help="Q-learning episodes per seed (default 5000)")
    compare.add_argument("--seeds", type=int, default=5, metavar="K", help="seeds 0..K-1 (default 5)")
    compare.add_argument("--out", metavar="DIR", help="write comparison.json and the figures (PNG) here")
    compare.add_argument("--format", choices=["text", "json"], default="text")
    compare.set_defaults(handler=cmd_compare)

    explain = sub.add_parser("explain", help="the chain of subgoals a plan or a proof depends on",
                             description="For a world: the keys the shortest plan must hold before the doors it "
                                         "passes, in order, each with the proof lines that justify it. For a proof "
                                         "file (or a program with --goal): the longest chain of derived facts under "
                                         "the goal, as a summary of the DAG.")
    explain.add_argument("file", metavar="WORLD.crl|proof.json")
    explain.add_argument("--goal", metavar="ATOM", help="with a program that has no grid: the goal to explain")
    explain.set_defaults(handler=cmd_explain)
    return parser


def main(argv: list[str] | None = None) -> int:
    # Results may hold integers of any size; inputs are bounded where they are read.
    sys.set_int_max_str_digits(0)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        return args.handler(args)
    except CrlError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except RecursionError as exc:  # pragma: no cover - a bug: nothing in crl recurses on data
        print(f"internal error: recursion too deep ({exc}); please report this", file=sys.stderr)
        return 3
    except Exception as exc:  # pragma: no cover - a bug, reported without a traceback
        if os.environ.get("CRL_DEBUG"):
            raise
        print(f"internal error: {type(exc).__name__}: {exc}\nrerun with CRL_DEBUG=1 for a traceback and please "
              f"report it", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
