"""The `crl` command: arguments -> crl.api -> output and exit codes.

Owns: the command line (options, their checks that need no work) and `EXIT_CODES`, the one table of what
each exit code means, printed by `crl --help` and copied in the README. Every operation is a `crl.api`
function, and every output goes through `api.write`/`api.writing`, so a failed write is exit 2 with
`cannot write FILE: reason`. Errors are printed as their message, never as a traceback (set CRL_DEBUG=1 to
see one).
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import sys

from crl import api
from crl.errors import CrlError, UsageError

EXIT_CODES = {
    0: "success",
    1: 'a "no": not derivable, invalid proof, unsolvable world',
    2: "bad input or usage: parse, program, world or option errors, unreadable or unwritable files",
    3: "internal error (please report it)",
    130: "interrupted",
}

# Errors that are answers, not faults: the request was understood and the answer is no.
NO_CODES = {"not_derivable", "unreachable_goal", "invalid_proof"}


def _exit_table() -> str:
    return "exit codes:\n" + "\n".join(f"  {code:<4} {meaning}" for code, meaning in EXIT_CODES.items())


def _load(paths, facts=None):
    program = api.load(*paths, facts=facts)
    for warning in program.warnings:
        print(warning, file=sys.stderr)
    return program


def _output(path: str | None) -> str | None:
    """The file an `-o`-like option names: None for stdout; an empty name is refused, not read as stdout."""
    if path is not None and not path:
        raise UsageError("an empty file name was given for an output", hint="name a file, or leave the option out")
    return path


def _distinct(*paths: str | None) -> None:
    """Refuse two outputs to one file, before any work (the second would overwrite the first)."""
    seen: dict[str, str] = {}
    for path in filter(None, paths):
        resolved = os.path.realpath(path)
        if resolved in seen:
            raise UsageError(f"two outputs to one file: {seen[resolved]} and {path}",
                             hint="give each output its own file")
        seen[resolved] = path


def cmd_run(args) -> int:
    answers = api.answer(_load(args.files, args.facts), args.query, every=args.all, proofs=not args.no_proofs,
                         engine=args.engine)
    with api.writing(None) as out:
        answers.write(out, args.format, count=args.count)
    return 0


def cmd_show(args) -> int:
    files, goal = args.files, None
    if args.stage == "magic":  # crl show magic GOAL FILE.crl...
        if len(files) < 2:
            raise UsageError("crl show magic needs a goal and a file", hint="crl show magic 'path(1, X)' FILE.crl")
        goal, files = files[0], files[1:]
    api.write(None, api.show(args.stage, files, code=args.code, engine=args.engine, goal=goal))
    return 0


def cmd_prove(args) -> int:
    output = _output(args.output)
    if args.certify and not output:
        raise UsageError("--certify writes a certificate, and needs -o FILE for it", hint="add -o cert.json")
    if args.certify and ";" in args.goal:
        raise UsageError("--certify certifies one goal, not a chain", hint="give one goal")
    coq = _output(args.coq)
    _distinct(output, coq)
    if coq and args.all:
        raise UsageError("--coq exports one proof, not every answer's", hint="drop --all, or name one answer")
    program = _load(args.files, args.facts)
    try:
        proved = api.prove(program, args.goal, every=args.all, engine=args.engine, full=args.full)
    except CrlError as exc:
        if args.certify and exc.code == "not_derivable":
            api.write(output, json.dumps(api.certify_not_derivable(program, args.goal)) + "\n")
            print(f"wrote the certificate to {output}", file=sys.stderr)
        raise
    if coq:
        if not isinstance(proved, api.Proved):
            raise UsageError("--coq exports the proof of one world; a program with possible worlds has one per world",
                             hint="write the bundle with -o, then export one proof of it")
        api.write(coq, api.export_coq(proved.to_json()))
    text = proved.render(args.format or ("json" if output else "text"))
    api.write(output, text)
    if output:
        separator = "; " if proved.chain is None else "\n"  # a chain's summary is one line per goal
        api.write(None, f"{proved.summary()}{separator}wrote {output}\n")
    return 0 if proved.verdict == "every" else 1


def cmd_check(args) -> int:
    results = api.check_file(args.proof, program=_load([args.program], args.facts) if args.program else None)
    if len(results) == 1:
        api.write(None, results[0].message + "\n")
    else:
        api.write(None, "".join(f"proof {i} of {len(results)}: {r.message}\n" for i, r in enumerate(results, 1)))
    return 0 if all(r.valid for r in results) else 1


def cmd_plan(args) -> int:
    output, svg, certify, coq = _output(args.output), _output(args.svg), _output(args.certify), _output(args.coq)
    _distinct(output, svg, certify, coq)
    program = _load(args.files, args.facts)
    if args.sense:
        return _plan_sensing(args, program, output, svg, certify or coq)
    if program.worlds is not None:
        return _plan_worlds(args, program, output, svg or certify or coq)
    if api.has_agents(program) and (args.via is not None or svg):
        raise UsageError("--via and --svg are for a world with one agent",
                         hint="a world with agents takes --format, --map, -o and --certify")
    planner = args.planner or (api.team_planner(program) if api.has_agents(program) else None)
    if planner not in (None, "central") and (not api.has_agents(program) or coq):
        raise UsageError("--planner is for a world with agents, and --coq only with the centralised planner",
                         hint="the prioritised planner and conflict-based search give one proof per agent")
    with api.elapsed(sys.stderr, "planning"):
        if api.has_agents(program):
            result = shown = api.plan_agents(program, planner)
        elif args.via is not None:
            via = api.plan_via(program, args.via)
            result, shown = via.plan, via
        else:
            result = shown = api.plan(program, engine=args.engine)
    data = api.plan_json(shown) if args.format == "json" else None
    team = api.has_agents(program)
    if (output or coq) and result.solvable:
        # The proof's JSON is built once: a one-agent plan's JSON holds it already.
        proof = api.team_proof_json(result) if team else data["proof"] if data is not None else result.proof.to_json()
    if output and result.solvable:
        api.write(output, json.dumps(proof, indent=1, ensure_ascii=False) + "\n" if team else api.proof_file_text(proof))
    if coq and result.solvable:
        api.write(coq, api.export_coq(proof))
    if svg:
        api.write(svg, api.plan_svg(result))
    if certify and args.via is not None and not result.solvable:
        print("no certificate written: a plan through subgoals that fails has none", file=sys.stderr)
    elif certify and team:  # a team's certificate is the relaxation's that it is unsolvable (docs/agents.md)
        if result.certificate is not None:
            api.write(certify, json.dumps(result.certificate) + "\n")
        else:
            print("no certificate written: a team has one only when it is unsolvable and the relaxation proves it"
                  + (" (its plan's proofs are written with -o)" if result.solvable else ""), file=sys.stderr)
    elif certify:
        certificate = (api.certify_plan_via(program, args.via, shown) if args.via is not None
                       else api.certify_plan(program, result))
        api.write(certify, json.dumps(certificate) + "\n")
    if data is not None:
        api.write(None, json.dumps(data, ensure_ascii=False, check_circular=False) + "\n")
    else:
        api.write(None, api.plan_text(shown, show_map=args.map))
    return 0 if result.solvable else 1


def _plan_worlds(args, program, output, unsupported) -> int:
    if args.via is not None or unsupported:
        raise UsageError("--via, --svg, --certify and --coq are for a world without uncertainty",
                         hint="a world with possible worlds takes --format and -o (docs/worlds.md)")
    with api.elapsed(sys.stderr, "planning"):
        result = api.plan_conformant(program)
    if output and result.solvable:
        api.write(output, json.dumps(api.conformant_json(result), indent=1, ensure_ascii=False) + "\n")
    if args.format == "json":
        data = api.conformant_json(result) if result.solvable else {"solvable": False}
        api.write(None, json.dumps(data | {"explanation": result.explanation}, ensure_ascii=False) + "\n")
    else:
        api.write(None, api.conformant_text(result))
    return 0 if result.solvable else 1


def _plan_sensing(args, program, output, svg, unsupported) -> int:
    if args.via is not None or unsupported or program.worlds is None:
        raise UsageError("--sense plans a policy for a world with possible worlds, without --via, --certify or --coq",
                         hint="give a world with one_of { ... } or an uncertain legend entry (docs/worlds.md)")
    with api.elapsed(sys.stderr, "planning"):
        result = api.plan_contingent(program)
    data = api.contingent_json(result)
    if output and result.solvable:
        api.write(output, json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    if svg and result.solvable:
        api.write(svg, api.contingent_svg(result))
    if args.format == "json":
        api.write(None, json.dumps(data, ensure_ascii=False) + "\n")
    else:
        api.write(None, api.contingent_text(result))
    return 0 if result.solvable else 1


def cmd_learn(args) -> int:
    output = _output(args.output)
    if args.episodes < 1:
        raise UsageError(f"--episodes is a positive number, got {args.episodes}")
    result = api.learn(_load(args.files), episodes=args.episodes)
    data = api.learn_json(result)
    if output and data["plan"]:
        api.write(output, json.dumps(data["plan"]["proof"], indent=1, ensure_ascii=False) + "\n")
    if args.format == "json":
        api.write(None, json.dumps(data, ensure_ascii=False) + "\n")
    else:
        api.write(None, api.learn_text(result))
    return 0 if data["plan"] else 1


def cmd_export(args) -> int:
    api.write(_output(args.output), api.export_coq(api.read_proof(args.proof)))
    return 0


def cmd_compare(args) -> int:
    if args.minigrid:
        api.write(None, api.minigrid_compare(args.minigrid, args.env_seed, args.seeds, args.episodes or 300))
        return 0
    if not args.files:
        raise UsageError("compare needs a world file or --minigrid ENV_ID")
    if args.learner:
        comparison = api.compare_learner(_load(args.files), seeds=args.seeds, episodes=args.episodes,
                                         out=_output(args.out), label=", ".join(args.files))
        if comparison.written:
            print("wrote " + ", ".join(str(p) for p in comparison.written), file=sys.stderr)
        if args.format == "json":
            api.write(None, json.dumps({"rows": comparison.rows, "seeds": comparison.seeds,
                                        "episodes": comparison.episodes}, indent=1) + "\n")
        else:
            api.write(None, api.learner_table(comparison))
        return 0
    out = _output(args.out)
    with api.progress_bar(sys.stderr, "q-learning") as bar:
        comparison, written = api.compare(_load(args.files), episodes=args.episodes, seeds=args.seeds,
                                          label=", ".join(args.files), progress=bar, out=out)
    if written:
        print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    if args.format == "json":
        api.write(None, json.dumps(api.comparison_json(comparison), indent=1) + "\n")
    else:
        api.write(None, api.comparison_table(comparison))
    return 0


def cmd_minigrid(args) -> int:
    seeds = args.seeds if args.seeds is not None else [args.seed]
    proof, render = _output(args.output), _output(args.render)
    _distinct(proof, render)
    text, ok = api.minigrid(args.env_id, seeds, proof=proof, render=render, optimum=args.optimum)
    api.write(None, text)
    return 0 if ok else 1


def cmd_explain(args) -> int:
    found, text = api.explain(args.file, goal=args.goal)
    api.write(None, text)
    return 0 if found else 1


class _Parser(argparse.ArgumentParser):
    """argparse, with --help and --version written like every other output (a full disk is exit 2)."""

    def _print_message(self, message: str, file=None) -> None:
        if message and (file is None or file is sys.stdout):
            api.write(None, message)
        else:
            super()._print_message(message, file)


def _engine_option(command) -> None:
    command.add_argument("--engine", choices=["auto", "python", "duckdb"], default="python",
                         help="evaluate strata in Python (default), on DuckDB, or choose per stratum "
                              "(auto); duckdb and auto need crl[duckdb] (docs/performance.md)")


def _run_command(sub) -> None:
    run = sub.add_parser("run", help="evaluate programs and answer their ?- queries",
                         description="Evaluate .crl files together and print the answers to their ?- queries "
                                     "(or every derived relation when there are none).")
    run.add_argument("files", nargs="+", metavar="FILE.crl")
    run.add_argument("--query", "-q", action="append", metavar="Q", help="ask Q instead of the file's queries "
                     "(repeatable), e.g. 'path(a, X)'")
    run.add_argument("--all", action="store_true", help="also print every relation, input ones included")
    run.add_argument("--format", choices=["text", "json", "csv"], default="text")
    run.add_argument("--no-proofs", action="store_true", help="do not record provenance (faster, less memory)")
    run.add_argument("--count", action="store_true", help="print how many answers and facts, not the facts "
                     "(in the chosen --format)")
    run.add_argument("--facts", metavar="DIR", help="also read the facts of each predicate from DIR/PRED.tsv, "
                     "PRED.csv or PRED.parquet")
    _engine_option(run)
    run.set_defaults(handler=cmd_run)


def _show_command(sub) -> None:
    show = sub.add_parser("show", help="print what a stage made of a program",
                          description="Print one stage's output: ast (parsed items), clauses (after lowering), "
                                      "strata (evaluation layers), joins (the join order of every rule variant), "
                                      "magic GOAL (what crl prove derives first for a goal with a constant).")
    show.add_argument("stage", choices=list(api.STAGES))
    show.add_argument("files", nargs="+", metavar="FILE.crl")
    show.add_argument("--code", action="store_true", help="with joins: also print the generated Python")
    show.add_argument("--engine", choices=["auto", "python", "duckdb"], default=None,
                      help="with strata: also say which engine each stratum gets and why")
    show.set_defaults(handler=cmd_show)


def _prove_command(sub) -> None:
    prove = sub.add_parser("prove", help="prove a goal and print or save the proof",
                           description="Prove GOAL from the program. With variables in GOAL, proves the answer with "
                                       "the smallest proof (--all: every answer). Exit 1 if not derivable.")
    prove.add_argument("goal", metavar="GOAL", help="an atom, e.g. 'path(a, d)'; several separated by ';' are "
                       "proved in order, each reusing what the earlier ones established, as one proof")
    prove.add_argument("files", nargs="+", metavar="FILE.crl")
    prove.add_argument("-o", "--output", metavar="proof.json", help="write the proof here (JSON unless --format)")
    prove.add_argument("--format", choices=["text", "json", "dot"], default=None)
    prove.add_argument("--all", action="store_true", help="prove every answer of GOAL (as JSON: a bundle of "
                       "proofs, which crl check reads)")
    prove.add_argument("--coq", metavar="FILE.v", help="also write the proof as a Coq file that coqc checks "
                       "(docs/proof-format.md, Coq)")
    prove.add_argument("--certify", action="store_true", help="when GOAL is not derivable, write a certificate of "
                       "that to -o FILE (docs/proof-format.md, Certificates)")
    prove.add_argument("--facts", metavar="DIR", help="also read the facts of each predicate from DIR/PRED.tsv, "
                       "PRED.csv or PRED.parquet")
    prove.add_argument("--full", action="store_true", help="evaluate the goal's whole cone; by default a goal with "
                       "a constant derives only the facts its proofs can need (crl show magic GOAL FILE)")
    _engine_option(prove)
    prove.set_defaults(handler=cmd_prove)


def _check_command(sub) -> None:
    check = sub.add_parser("check", help="verify a proof file with the independent checker",
                           description="Verify proof.json (a proof, or a bundle of them) with crl's independent "
                                       "checker (standard library only, shares no code with the engine). Exit 0 "
                                       "valid, 1 invalid, 2 unreadable.")
    check.add_argument("proof", metavar="proof.json")
    check.add_argument("--program", metavar="FILE.crl", help="also verify that the proof's program is this one "
                       "(uses crl's parser)")
    check.add_argument("--facts", metavar="DIR", help="with --program: its facts from DIR/PRED.tsv, PRED.csv or "
                       "PRED.parquet")
    check.set_defaults(handler=cmd_check)


def _plan_command(sub) -> None:
    plan = sub.add_parser("plan", help="the shortest plan of a gridworld, each step justified by its proof",
                          description="Plan in a world file (a grid block plus optional rules): the shortest "
                                      "sequence of moves to a goal, found by proving a plan_goal fact. Exit 1 "
                                      "with an explanation if no goal is reachable.")
    plan.add_argument("files", nargs="+", metavar="WORLD.crl")
    plan.add_argument("--format", choices=["text", "json"], default="text")
    plan.add_argument("--planner", choices=api.TEAM_PLANNERS, default=None,
                      help="a world with agents: the centralised optimal planner (the default for at most 4 "
                      "agents), the prioritised one (then conflict-based search; the default for more) or "
                      "conflict-based search alone (docs/agents.md)")
    plan.add_argument("-o", "--output", metavar="proof.json", help="write the plan's proof here")
    plan.add_argument("--svg", metavar="FILE.svg", help="draw the map and the plan as SVG")
    plan.add_argument("--via", metavar="SUBGOALS", help="plan through ordered subgoals, e.g. "
                      "'has_key(a); at(3, 4); has_key(b)': each segment optimal from where the last one ended")
    plan.add_argument("--map", action=argparse.BooleanOptionalAction, default=None,
                      help=f"print the map with the path (default: only if at most {api.LARGE_MAP} cells "
                           f"wide and tall)")
    plan.add_argument("--sense", action="store_true", help="a world with possible worlds: a policy tree that "
                      "branches on what the agent observes next to it (docs/worlds.md, Contingent plans)")
    plan.add_argument("--coq", metavar="FILE.v", help="also write the plan's proof as a Coq file that coqc checks")
    plan.add_argument("--certify", metavar="CERT.json", help="write a certificate that the plan is shortest (or "
                      "that the world is unsolvable) here; with --via, that each segment is")
    plan.add_argument("--facts", metavar="DIR", help="also read the facts of each predicate from DIR/PRED.tsv, "
                      "PRED.csv or PRED.parquet")
    _engine_option(plan)
    plan.set_defaults(handler=cmd_plan)


def _learn_command(sub) -> None:
    learn = sub.add_parser("learn", help="learn a world with hidden dynamics by safe trial (docs/learning.md)",
                           description="Run episodes in a world whose doors, ? and ! cells are hidden from the "
                                       "agent: plan with what it knows, try what it does not, never risk a fatal "
                                       "move. Prints the tries, what each taught and the final plan, whose proof "
                                       "cites the observations it rests on. Exit 1 if no plan was learned.")
    learn.add_argument("files", nargs="+", metavar="WORLD.crl")
    learn.add_argument("--episodes", type=int, default=50, help="the most episodes to run (default 50)")
    learn.add_argument("--format", choices=["text", "json"], default="text")
    learn.add_argument("-o", "--output", metavar="proof.json", help="write the final plan's proof here")
    learn.set_defaults(handler=cmd_learn)


def _export_command(sub) -> None:
    export = sub.add_parser("export", help="a proof file for another proof checker (Coq)",
                            description="Write proof.json as a Coq file: `coqc Proof.v` re-checks it with Coq's "
                                        "kernel, and its Print Assumptions lists what it assumes.")
    export.add_argument("target", choices=["coq"])
    export.add_argument("proof", metavar="proof.json")
    export.add_argument("-o", "--output", metavar="Proof.v", help="write it here (default: stdout)")
    export.set_defaults(handler=cmd_export)


def _compare_command(sub) -> None:
    compare = sub.add_parser("compare", help="the paper's experiment: the planner against Q-learning",
                             description="Run the constructive planner once and a tabular Q-learning agent over "
                                         "several seeds in the same simulator; print invalid actions, episodes "
                                         "until a stable policy, plan length against the optimum, wall time and "
                                         "whether each action is justified (docs/experiment.md).")
    compare.add_argument("files", nargs="*", metavar="WORLD.crl")
    compare.add_argument("--episodes", type=int, metavar="N", help="Q-learning episodes per seed (default 5000)")
    compare.add_argument("--seeds", type=int, default=5, metavar="K",
                         help=f"seeds 0..K-1 (default 5, at most {api.MAX_SEEDS})")
    compare.add_argument("--out", metavar="DIR", help="write comparison.json and the figures (PNG) here")
    compare.add_argument("--format", choices=["text", "json"], default="text")
    compare.add_argument("--minigrid", metavar="ENV_ID", help="compare in a MiniGrid env instead (crl[minigrid], "
                         "docs/minigrid.md); Q-learning's episodes default to 300")
    compare.add_argument("--learner", action="store_true", help="on a hidden world (docs/learning.md): the safe "
                         "learner against Q-learning and the planner with full knowledge; Q-learning's episodes "
                         "default to 500")
    compare.add_argument("--env-seed", type=int, default=0, metavar="N", help="the MiniGrid layout's seed (default 0)")
    compare.set_defaults(handler=cmd_compare)


def _minigrid_command(sub) -> None:
    minigrid = sub.add_parser("minigrid", help="plan a MiniGrid env with its dynamics as rules; execute the plan",
                              description="Reset a MiniGrid env (crl[minigrid]) with a seed, plan its mission with "
                                          "MiniGrid's dynamics as crl rules, execute the plan in the env and print "
                                          "the map, the justified actions, the reward and terminated; with --seeds, "
                                          "one summary line. Exit 1 unless every episode is rewarded "
                                          "(docs/minigrid.md).")
    minigrid.add_argument("env_id", metavar="ENV_ID", help="e.g. MiniGrid-DoorKey-8x8-v0")
    which = minigrid.add_mutually_exclusive_group()
    which.add_argument("--seed", type=int, default=0, metavar="N", help="the env's seed (default 0)")
    which.add_argument("--seeds", metavar="RANGE", help="many seeds: 0-99 or 1,4,9-12")
    minigrid.add_argument("-o", "--output", metavar="proof.json", help="write the plan's proof here (one seed)")
    minigrid.add_argument("--render", metavar="FILE.png|FILE.gif", help="save the env's rgb_array frames (one seed)")
    minigrid.add_argument("--optimum", action="store_true", help="also check the plan length against a "
                          "breadth-first search over MiniGrid's own state (slow on large envs)")
    minigrid.set_defaults(handler=cmd_minigrid)


def _explain_command(sub) -> None:
    explain = sub.add_parser("explain", help="the chain of subgoals a plan or a proof depends on",
                             description="For a world: the keys the shortest plan must hold before the doors it "
                                         "passes, in order, each with the proof lines that justify it. For a proof "
                                         "file (or a program with --goal): the longest chain of derived facts under "
                                         "the goal, as a summary of the DAG.")
    explain.add_argument("file", metavar="WORLD.crl|proof.json")
    explain.add_argument("--goal", metavar="ATOM", help="with a program that has no grid: the goal to explain")
    explain.set_defaults(handler=cmd_explain)


_COMMANDS = {"run": _run_command, "show": _show_command, "prove": _prove_command, "check": _check_command,
             "plan": _plan_command, "learn": _learn_command, "export": _export_command, "compare": _compare_command,
             "minigrid": _minigrid_command, "explain": _explain_command}
"""Each command and what adds its parser, in the order `crl --help` lists them."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command; with `command`, one of them, the parser of that command alone.

    `main` parses a command line with the parser of its command: building all ten took a fifth of
    `crl plan`'s start-up, and a command's parsing, help and errors need no other command's.
    """
    parser = _Parser(prog="crl", description="A Datalog engine whose every answer comes with a "
                                     "proof, and a planner built on it.", epilog=_exit_table(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"crl {api.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, add in _COMMANDS.items():
        if command in (None, name):
            add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    # Results may hold integers of any size; inputs are bounded where they are read.
    sys.set_int_max_str_digits(0)
    words = sys.argv[1:] if argv is None else argv
    parser = build_parser(words[0] if words and words[0] in _COMMANDS else None)
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "handler", None):
            parser.print_help()
            return 2
        return args.handler(args)
    except CrlError as exc:
        if exc.code in NO_CODES:
            print(f"{exc.code.replace('_', ' ')}: {exc.message}" + (f"\nhint: {exc.hint}" if exc.hint else ""),
                  file=sys.stderr)
            return 1
        print(str(exc), file=sys.stderr)
        return exc.exit_code
    except api.ProofFormatError as exc:  # the checker's own error: not a crl-proof (or bundle) at all
        print(f"error: {exc}", file=sys.stderr)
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


def entry() -> None:
    """The `crl` console script: `main`, then the process ends without freeing what it built.

    Freeing a big model's millions of tuples one by one at exit costs more than some whole
    commands (0.2 s after a plan over 40,000 states), and nothing is left to do by then: every
    file is written and closed inside `main` (crl/output.py), so only the standard streams are
    flushed here before `os._exit`. A failed flush exits 120, as Python's own exit does; a
    reader that went away is not an error, as in `main`. `main` itself returns normally, for
    tests and programs that call it, and leaves the collector alone; only here does the process
    declare itself short-lived (`api.short_lived`: what loading and evaluation built is frozen
    out of the cyclic collector's sight).
    """
    api.short_lived()
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BrokenPipeError:
            pass
        except (OSError, ValueError):
            code = code or 120
    # The exit handlers still run (a DuckDB store's spill directory is removed by one, weakref.finalize);
    # only the freeing of every object is skipped.
    atexit._run_exitfuncs()
    os._exit(code if isinstance(code, int) else 3)


if __name__ == "__main__":
    sys.exit(main())
