"""The public face of crl: parse, load, evaluate, prove, check, plan, and every command of the `crl` tool.

Everything a library user or the CLI needs goes through these names (see docs/api.md);
the stages behind them (syntax, program, engine, proof, checker, planning) may change shape.
The commands (`show`, `answer`, `prove`, `plan_via`, `compare`, `explain`, `check_file`) take
what a command line names and give back data or text; `write` (crl.output) writes any of it.

>>> import crl
>>> program = crl.parse("path(X, Y) :- edge(X, Y). path(X, Z) :- path(X, Y), edge(Y, Z).")
>>> program.add_facts("edge", [("a", "b"), ("b", 3)])
>>> model = crl.evaluate(program)
>>> sorted(model.facts("path"), key=str)
[('a', 'b'), ('a', 3), ('b', 3)]
>>> model.query("path(a, X)")
[{'X': 3}, {'X': 'b'}]
"""

from __future__ import annotations

import dataclasses
import functools
import re
from pathlib import Path

from crl import __version__
from crl.engine import Model as _EngineModel
from crl.engine import evaluate as _evaluate
from crl.errors import CrlError, Frozen, ProgramError, UsageError, frozen, plural
from crl.output import write, writing
from crl.program import Program
from crl.program.query import check_atom, parse_query


class _Checker:
    """crl.checker, imported when first used: planning and evaluating never need it, and it is a fifth of
    crl's start-up."""

    def __getattr__(self, name: str):
        import crl.checker

        return getattr(crl.checker, name)


_checker = _Checker()


def __getattr__(name: str):
    """The checker's names this module exports, imported when first asked for (see `_Checker`)."""
    if name in ("ProofFormatError", "BUNDLE_FORMAT"):
        return getattr(_checker, "BUNDLE" if name == "BUNDLE_FORMAT" else name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def parse(text: str, source: str = "inline") -> Program:
    """A program from text. `#include` paths are resolved relative to the current directory."""
    if not isinstance(text, str):
        raise UsageError(f"parse() takes a program's text (a str), got {type(text).__name__}",
                         hint="to read .crl files, use crl.load(path, ...)")
    _encodable(text, source)
    return Program.from_text(text, source)


def _encodable(text: str, source: str) -> None:
    """Refuse text with a lone surrogate: no file can hold it, and no proof could carry it."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        from crl.errors import ParseError, Source, span_of

        shown = re.sub("[\ud800-\udfff]", "\ufffd", text)  # the excerpt must print on any terminal
        raise ParseError(f"the text holds {text[exc.start]!r}, a lone surrogate that UTF-8 cannot encode",
                         span_of(Source(source, shown), exc.start, exc.start + 1),
                         hint="decode the text with errors='strict' (or 'replace') before parsing it") from None


def load(*paths: str | Path, facts: str | Path | None = None) -> Program:
    """A program from one or more .crl files, following `#include` relative to each including file.

    `facts` names a folder of fact files, PRED.tsv, PRED.csv or PRED.parquet, one per predicate
    the program mentions (docs/language.md, "Facts from files")."""
    if not paths:
        raise UsageError("load() needs at least one path")
    for path in paths:
        if not isinstance(path, (str, Path)):
            raise UsageError(f"load() takes paths of .crl files (str or Path), got {type(path).__name__}",
                             hint="to parse program text, use crl.parse(text)")
    if facts is not None and not isinstance(facts, (str, Path)):
        raise UsageError(f"load(facts=...) names a folder (str or Path), got {type(facts).__name__}")
    return Program.from_files(paths, facts)


class Model(_EngineModel):
    """An evaluated program: relations, queries, and proofs of any derived fact."""

    @functools.cached_property
    def lemmas(self) -> dict:
        """The proof steps this model's proofs have built, by fact (`crl.proof.Lemmas`): none is built twice."""
        return {}

    def proof(self, atom):
        """The proof of a ground atom, or of the answer to a query atom with the smallest proof.

        `atom` is text (`"path(a, X)"`) or a one-atom `Query` from `crl.parse_query`.
        Raises `UsageError` when the atom is not in the model, or when the model was evaluated
        with `proofs=False`; `ProgramError` (`unknown_predicate`, `arity_mismatch`) when the
        program has no such predicate.
        """
        from crl.proof import prove

        proofs = prove(self, atom, every=False, lemmas=self.lemmas)
        return proofs[0]

    def all_proofs(self, atom) -> list:
        """A proof of every answer of a query atom, smallest first."""
        from crl.proof import prove

        return prove(self, atom, every=True, lemmas=self.lemmas)


def evaluate(program: Program, *, proofs: bool = True, stop_when: str | None = None, goals=None,
             engine: str = "python") -> Model:
    """Evaluate a program to its model. `proofs=False` skips recording provenance (faster).

    `engine`: "python" (the default), "duckdb" (every stratum DuckDB can take, on DuckDB; the
    extra crl[duckdb]) or "auto" (per stratum, by its size; docs/performance.md, "DuckDB").

    `goals` (predicate names) restricts evaluation to the rules those predicates depend on;
    `stop_when` stops after the first iteration that derives a fact of that predicate.
    """
    if not isinstance(program, Program):
        raise UsageError(f"evaluate() needs a crl Program (from crl.parse or crl.load), got {type(program).__name__}")
    if not isinstance(proofs, bool):
        raise UsageError(f"evaluate(proofs=...) is True or False, got {proofs!r}")
    if stop_when is not None:
        _known(program, [stop_when], "stop_when")
    if isinstance(goals, str):
        goals = [goals]
    if goals is not None:
        if isinstance(goals, (bytes, dict)) or not _iterable(goals):
            raise UsageError(f"evaluate(goals=...) is a list of predicate names, got {type(goals).__name__}")
        goals = list(goals)
        _known(program, goals, "goals")
    if engine != "python":
        from crl.engine import duck

        duck.check_engine(engine)
        return duck.evaluate(program, engine=engine, proofs=proofs, stop_when=stop_when, goals=goals,
                             model_type=Model)
    return _evaluate(program, proofs=proofs, stop_when=stop_when, goals=goals, model_type=Model)


def _iterable(value) -> bool:
    try:
        iter(value)
    except TypeError:
        return False
    return True


def _known(program: Program, names: list, option: str) -> None:
    """Every name a predicate the program has: a name it lacks could only restrict evaluation to nothing."""
    for name in names:
        if not isinstance(name, str):
            wanted = "one predicate name (a str)" if option == "stop_when" else "a list of predicate names (str)"
            raise UsageError(f"evaluate({option}=...) is {wanted}, got {name!r}")
        if name not in program.arities:
            known = sorted(program.arities)
            raise ProgramError(f"the program never mentions {name}",
                               code="unknown_predicate",
                               hint=f"the program's predicates: {', '.join(known[:12])}{', ...' * (len(known) > 12)}")


def check(data, program: Program | None = None):
    """Check a proof (a dict, JSON text or bytes) with the independent checker.

    With `program`, also verify that the proof's embedded program is `program` (same rules,
    axioms among its facts, complete extensions): that part uses crl's parser and compiler.
    Returns the checker's result: `.valid`, `.message`, `.steps`, `.constructive`.
    One agent's proof of a team world assumes what the other agents do, so with that world as
    `program` it is also given the team check, which a lone agent's proof fails: check a team's
    bundle with `check_file`.
    """
    from crl.checker.schema import parse_json

    data = parse_json(data) if isinstance(data, (str, bytes, bytearray)) else data  # read once, as the checker reads
    result = _check_one(data, program)
    if not result.valid or program is None or not has_agents(program) or not _is_agent_proof(data):
        return result
    team = _checker.check_team([data], None, sorted(program.world.agents))
    return result if team.valid else dataclasses.replace(result, valid=False, message=team.message)


def _check_one(data, program: Program | None):
    """`check` of one proof, without the team check of an agent's proof (`check_file` runs it on the bundle)."""
    if program is not None and not isinstance(program, Program):
        raise UsageError(f"check(program=...) is a crl Program, got {type(program).__name__}",
                         hint="parse the text first: crl.check(proof, program=crl.parse(text))")
    result = _checker.check(data)
    if program is None or not result.valid:
        return result
    from crl.proof import compare_program

    if has_agents(program) and "team_goal" not in program.derived():
        # the world of a team plan: its proof embeds the world's rules with the team dynamics
        # (joint, one agent's timed search, or the relaxation), recomputed from the world
        from crl.planning.team_programs import checked_program

        program = checked_program(program, data)
    problem = compare_program(data, program)
    if problem is None:
        return result
    return dataclasses.replace(result, valid=False, message=f"invalid: {problem}")


def plan(program: Program, *, engine: str = "python"):
    """The shortest plan of a world program (a grid block plus rules), justified by its proof.

    `program` is a Program: a world file is read with `crl.plan(crl.load("worlds/paper.crl"))`.
    `engine`: as for `evaluate`.
    """
    from crl.planning import plan as _plan

    if not isinstance(program, Program):
        hint = {str: "a path is read with crl.load: crl.plan(crl.load(path))",
                Model: "plan evaluates the world itself: pass the Program, crl.plan(model.program)"}
        raise UsageError(f"plan() needs a world Program (from crl.load or crl.parse), got {type(program).__name__}",
                         hint=next((h for t, h in hint.items() if isinstance(program, t)),
                                   "load the world first: crl.plan(crl.load(path))"))

    _one_world(program, "crl.plan_conformant(program) plans for every world at once")
    if engine != "python":
        from crl.engine import duck

        duck.check_engine(engine)
        return _plan(program, engine=engine)
    return _plan(program)


def _one_world(program: Program, hint: str) -> None:
    """Refuse to answer for one world of a program with several possible worlds (docs/worlds.md)."""
    if program.worlds is not None:
        raise UsageError(f"{program.source} has {len(program.worlds)} possible worlds (uncertain input); this "
                         "answers in one world", code="uncertain_program", hint=hint)


# The commands of the `crl` tool, as functions: each takes what its command line names and gives back text or
# data; crl/cli.py only parses arguments, calls these, writes the result with `write` and picks the exit code.

STAGES = ("ast", "clauses", "strata", "joins", "sql", "magic")


def show(stage: str, paths, *, code: bool = False, engine: str | None = None, goal: str | None = None) -> str:
    """What one stage made of the program in `paths`: ast, clauses, strata or joins (`code`: with the
    generated Python of every join), or sql (what each stratum becomes on DuckDB), as the lines `crl show`
    prints. With `engine`, strata also says which engine each stratum gets and why. magic: the program
    `crl prove` evaluates first for `goal` (';'-separated goals), its magic-set transformation."""
    if stage not in STAGES:
        raise UsageError(f"no stage {stage!r}; the stages are {', '.join(STAGES)}")
    if (stage == "magic") != (goal is not None):
        raise UsageError("magic shows the transformation for a goal, and only magic takes one",
                         hint="crl show magic 'path(1, X)' FILE.crl")
    if code and stage != "joins":
        raise UsageError(f"--code prints the generated Python of joins, not of {stage}",
                         hint="use `crl show joins --code FILE.crl`")
    from crl.syntax import nodes as n

    if stage == "ast":
        from crl.syntax import load_items

        lines = [f"{type(item).__name__}: {item if not isinstance(item, n.GridBlock) else 'grid'}"
                 f"    % {getattr(item, 'span', None) or ''}"
                 for path in paths for item in load_items(path)]
        return "\n".join(lines) + "\n"
    program = load(*paths)
    lines: list[str] = []
    if stage == "clauses":
        for clause in program.rules:
            lines.append(f"r{clause.id}: {clause}    % {clause.where}")
        facts = sum(len(rows) for rows in program.facts.values())
        lines.append(f"% {plural(len(program.rules), 'rule')}, {plural(facts, 'input fact')} in "
                     f"{plural(len(program.facts), 'relation')}")
    elif stage == "magic":
        from crl.program.magic import transform
        from crl.program.query import goal_atom

        atoms = [goal_atom(g) for g in goal.split(";") if g.strip()]
        if not atoms:
            raise UsageError("no goal given", hint="name an atom, e.g. 'path(a, d)'")
        for atom in atoms:
            check_atom(program, atom, "goal")
        return transform(program, atoms).text()
    elif stage == "sql":
        from crl.engine import duck

        lines = duck.sql_text(program)
    elif stage == "strata":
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
            lines.extend(f"    r{clause.id}: {clause}" for clause in layer.rules)
        if engine is not None:
            from crl.engine import duck

            lines.extend(duck.strata_text(program, engine))
    else:
        lines = _joins(program, code)
    return "\n".join(lines) + "\n"


def _joins(program: Program, code: bool) -> list[str]:
    from crl.engine.compile import compile_variant
    from crl.engine.evaluate import make_relations
    from crl.engine.joins import plan_rule
    from crl.syntax import nodes as n

    relations = make_relations(program)
    lines = []
    for layer in program.strata.layers:
        for clause in layer.rules:
            lines.append(f"r{clause.id}: {clause.text or clause}    % {clause.where}")
            variants = [None] + [i for i, lit in enumerate(clause.body)
                                 if isinstance(lit, n.Atom) and lit.pred in layer.predicates]
            for variant in variants:
                label = "all facts" if variant is None else f"Δ{clause.body[variant].pred}"
                lines.append(f"  {label:>12}: " + "; ".join(s.describe() for s in plan_rule(clause, variant)))
                if code:
                    # Nothing derived is evaluated here, so only input relations count as complete.
                    compiled = compile_variant(clause, variant, relations, relations[clause.head.pred], True,
                                               program.derived())
                    lines.extend("      " + line for line in compiled.source.splitlines())
    return lines


@frozen  # (a dataclass written once, crl/errors.py: compiling one costs start-up)
class Answers(Frozen):
    """What `crl run` prints: each query with its answer rows, and (`relations`) the relations to list."""

    model: Model
    queries: list[tuple]            # (query, rows) pairs, rows in answer order
    relations: list[str] | None     # the predicates to print, or None when only the queries are asked

    def __init__(self, model: Model, queries: list[tuple], relations: list[str] | None):
        own = self.__dict__
        own["model"], own["queries"], own["relations"] = model, queries, relations

    def write(self, out, format: str = "text", *, count: bool = False) -> None:
        """Print to the stream `out` as text, json or csv; `count`: how many answers and facts, not them."""
        writers = {"text": _answers_text, "json": _answers_json, "csv": _answers_csv}
        if format not in writers:
            raise UsageError(f"no format {format!r}; the formats are {', '.join(writers)}")
        model = self.model
        rows = {p: model.count(p) if count else model.sorted_facts(p) for p in self.relations or ()}
        writers[format](self, rows, out, count)


def answer(program: Program, queries=None, *, every: bool = False, proofs: bool = True,
           engine: str = "python") -> Answers:
    """Evaluate `program` and answer `queries` (texts; default: the program's own `?-` queries).

    With `every`, or when there are no queries, every derived relation (with `every`: every
    relation) is listed too; otherwise only what the queries depend on is evaluated.
    """
    _one_world(program, "crl prove GOAL FILE answers a goal in each world")
    asked = [parse_query(q, "--query") for q in queries] if queries else list(program.queries)
    for atom in (atom for q in asked for atom in q.atoms()):
        check_atom(program, atom)  # before evaluating: a typo is an error at its position, not "no answer"
    listed = every or not asked
    goals = None if listed else {atom.pred for q in asked for atom in q.atoms()}
    model = evaluate(program, proofs=proofs, goals=goals, engine=engine)
    answered = [model.answers(q) for q in asked]
    relations = sorted(model.program.arities if every else model.program.derived()) if listed else None
    return Answers(model, answered, relations)


def _answers_text(answers: Answers, rows: dict, out, count: bool) -> None:
    from crl.syntax.nodes import format_value, formatter

    if count:
        for q, found in answers.queries:
            out.write(f"{q}  {plural(len(found), 'answer')}\n")
        for p, number in rows.items():
            out.write(f"{p}/{answers.model.program.arities[p][0]}: {plural(number, 'fact')}\n")
        return
    for q, found in answers.queries:
        lines = [str(q)]
        if not q.variables:
            lines.append("true" if found else "false")
        else:
            lines += [", ".join(f"{v} = {format_value(x)}" for v, x in zip(q.variables, row)) for row in found]
            lines.append(f"({plural(len(found), 'answer')})")
        out.write("\n".join(lines) + "\n\n")
    fmt = formatter()
    for p, facts in rows.items():
        out.write(f"% {p}: {plural(len(facts), 'fact')}\n")
        _write_facts(out, p, facts, fmt)


def _write_facts(out, pred: str, rows, fmt) -> None:
    """`pred(a,1).` lines, fast: when every value of a chunk of rows prints as itself (integers, bare
    symbols), one %-template formats each row in C; otherwise each value goes through `fmt`. `rows` is
    any sized iterable in order (a list, or a relation read from DuckDB in chunks)."""
    from itertools import islice

    rows = iter(rows)
    while True:
        chunk = list(islice(rows, 65536))
        if not chunk:
            return
        if not chunk[0]:
            out.write(f"{pred}.\n")
            return
        if all(type(v) is int or fmt(v) == v for v in {v for row in chunk for v in row}):
            template = pred + "(" + ",".join(["%s"] * len(chunk[0])) + ").\n"
            out.write("".join([template % row for row in chunk]))
        else:
            out.writelines(f"{pred}({','.join(map(fmt, row))}).\n" for row in chunk)


def _answers_json(answers: Answers, rows: dict, out, count: bool) -> None:
    import json

    if count:
        data = {"queries": [{"query": str(q), "answers": len(found)} for q, found in answers.queries]}
    else:
        data = {"queries": [{"query": str(q), "variables": q.variables,
                             "answers": [dict(zip(q.variables, row)) for row in found] if q.variables else bool(found)}
                            for q, found in answers.queries]}
    if answers.relations is not None:
        data["relations"] = rows if count else {p: [list(r) for r in facts] for p, facts in rows.items()}
    out.write(json.dumps(data, indent=1, ensure_ascii=False) + "\n")


def _answers_csv(answers: Answers, rows: dict, out, count: bool) -> None:
    import csv

    writer = csv.writer(out, lineterminator="\n")
    if count:
        writer.writerow(["query", "answers"])
        writer.writerows([str(q), len(found)] for q, found in answers.queries)
        if answers.relations is not None:
            writer.writerow(["relation", "facts"])
            writer.writerows(rows.items())
        return
    for q, found in answers.queries:
        writer.writerow(["query", *q.variables] if q.variables else ["query", "holds"])
        if q.variables:
            writer.writerows([str(q), *row] for row in found)
        else:
            writer.writerow([str(q), "true" if found else "false"])
    for p, facts in rows.items():
        writer.writerows([p, *row] for row in facts)




@frozen
class Proved(Frozen):
    """What `crl prove` found: one proof, every answer's proof (`every`), or one proof of a goal chain."""

    proofs: list                    # the proofs, smallest first; one for a chain
    chain: object = None            # the `ChainProof` of several goals, else None
    every: bool = False
    evaluation: str = ""            # how the model was evaluated: goal-directed or full, and why
    verdict = "every"               # a program with possible worlds: `WorldsProved.verdict`

    def __init__(self, proofs: list, chain: object = None, every: bool = False, evaluation: str = ""):
        own = self.__dict__
        own["proofs"], own["chain"], own["every"], own["evaluation"] = proofs, chain, every, evaluation

    def to_json(self) -> dict:
        """A `crl-proof` document, or with `every` a `crl-proof-bundle` of one per answer
        (docs/proof-format.md), which `crl check` reads."""
        if self.every:
            return {"format": _checker.BUNDLE, "version": 1, "proofs": [p.to_json() for p in self.proofs]}
        return self.proofs[0].to_json()

    def render(self, format: str) -> str:
        """The proof as `text`, `json` or `dot`."""
        import json

        if format == "json":
            return json.dumps(self.to_json(), indent=1, ensure_ascii=False) + "\n"
        if format == "dot":
            return "".join(p.to_dot() for p in self.proofs)
        if format == "text":
            return self.chain.to_text() if self.chain is not None else "\n".join(p.to_text() for p in self.proofs)
        raise UsageError(f"no format {format!r}; the formats are text, json, dot")

    def summary(self) -> str:
        """One line (a chain: its segments) saying what was proved."""
        if self.chain is not None:
            return self.chain.to_text().split("\n\n")[0]
        first = self.proofs[0]
        more = f" (+{plural(len(self.proofs) - 1, 'more answer')})" if len(self.proofs) > 1 else ""
        return f"proved {first.goal.fact}: {plural(first.steps, 'step')}, {plural(first.axioms, 'axiom')}{more}"


def prove(program: Program, goals: str, *, every: bool = False, engine: str = "python", full: bool = False) -> Proved:
    """Prove `goals` from `program`: one atom (`every`: each of its answers), or several separated
    by ';', proved in order as one proof in which each reuses what the earlier ones established.

    A goal with a constant is proved goal-directed: only the facts its proofs can need are derived
    (docs/performance.md, "Goal-directed proofs"); the proofs are those full evaluation gives, of
    least height. `full` evaluates the goals' whole cone instead; `Proved.evaluation` says which ran.

    Raises `CrlError` with code `not_derivable` when a goal has no answer.
    """
    from crl.program.query import goal_atom
    from crl.proof import prove_chain
    from crl.proof import prove as _prove

    if program.worlds is not None:
        if every:
            raise UsageError("--all proves every answer in one world; a program with possible worlds proves "
                             "one answer per world", hint="drop --all")
        return prove_worlds(program, goals)
    texts = [g for g in goals.split(";") if g.strip()]
    if not texts:
        raise UsageError("no goal given", hint="name an atom, e.g. 'path(a, d)'")
    atoms = [goal_atom(g) for g in texts]
    for atom in atoms:
        check_atom(program, atom, "goal")
    if every and len(texts) > 1:
        raise UsageError("--all proves every answer of one goal, not of a chain of goals",
                         hint="drop --all, or name one goal")
    model, how = _goal_model(program, atoms, engine, full)
    if len(texts) > 1:
        chain = prove_chain(model, texts)
        return Proved([chain.proof], chain, evaluation=how)
    return Proved(_prove(model, texts[0], every=every), every=every, evaluation=how)


def _goal_model(program: Program, atoms, engine: str, full: bool):
    """The model `prove` reads its proofs off, and how it was evaluated (`Proved.evaluation`).

    Goal-directed unless `full`: the magic-set transformation of the goals' cone (crl/program/magic.py)
    runs without proofs, and its relevant facts are the only ones the program derives with proofs.
    It needs a goal with a constant and the Python engine; an evaluation error in the transformed
    program (an arithmetic fault its different join order met) falls back to full evaluation."""
    from crl.errors import EvaluationError
    from crl.program.magic import transform

    goals = [atom.pred for atom in atoms]
    if full:
        return evaluate(program, goals=goals, engine=engine), "full evaluation: asked for"
    if engine != "python":
        return evaluate(program, goals=goals, engine=engine), f"full evaluation: the {engine} engine"
    magic = transform(program, atoms)
    if magic.program is None:
        return evaluate(program, goals=goals), magic.describe()
    try:
        keep = magic.relevant(_evaluate(magic.program, proofs=False))
    except EvaluationError as exc:
        return evaluate(program, goals=goals), f"full evaluation: the transformed program met {exc.code}"
    return _evaluate(program, goals=goals, keep=keep, model_type=Model), magic.describe()


def plan_via(program: Program, subgoals: str):
    """An optimal plan through `subgoals` ('has_key(a); at(3, 4)') in order, then to a goal (docs/chaining.md).
    `.plan` is the `Plan`, `.segments` one per subgoal, `.optimum` the unconstrained optimal length."""
    from crl.planning.chain import plan_via as _plan_via

    return _plan_via(program, subgoals)


LARGE_MAP = 100     # a map wider or taller than this many cells is printed only on request


def plan_text(result, *, show_map: bool | None = None) -> str:
    """A plan (or a `plan_via` result) as `crl plan` prints it: the map with the path, the steps, the total.
    `show_map`: print the map; by default only when it is at most `LARGE_MAP` cells wide and tall."""
    from crl.planning import Plan, describe

    if type(result) is Plan:  # the common case, without importing the other planners
        return describe(result, show_map=max(result.world.width, result.world.height) <= LARGE_MAP
                        if show_map is None else show_map)
    from crl.planning.agents import TeamPlan
    from crl.planning.agents import describe as describe_team
    from crl.planning.chain import ViaPlan

    if isinstance(result, TeamPlan):
        return describe_team(result)
    world = result.plan.world if isinstance(result, ViaPlan) else result.world
    if show_map is None:
        show_map = max(world.width, world.height) <= LARGE_MAP
    if isinstance(result, ViaPlan):
        return result.describe(show_map=show_map)
    return describe(result, show_map=show_map)


def plan_json(result) -> dict:
    """A plan (or a `plan_via` result) as `crl plan --format json` prints it."""
    from crl.planning import Plan, to_json

    if type(result) is Plan:  # the common case, without importing the other planners
        return to_json(result)
    from crl.planning.agents import TeamPlan
    from crl.planning.agents import to_json as team_json
    from crl.planning.chain import ViaPlan

    if isinstance(result, TeamPlan):
        return team_json(result)
    if not isinstance(result, ViaPlan):
        return to_json(result)
    data = to_json(result.plan)
    data["segments"] = [{"subgoal": seg.subgoal, "length": seg.length, "end": list(seg.end), "lemma": seg.lemma}
                        for seg in result.segments]
    data["optimum"] = result.optimum
    return data


def proof_file_text(data: dict) -> str:
    """A proof's JSON (`Proof.to_json()`) as crl writes a proof file: a line per node (crl/proof/encode.py)."""
    from crl.proof.encode import proof_file_text as _text

    return _text(data)


def plan_svg(result) -> str:
    """The map and the plan's path (keys picked up, doors opened) as an SVG picture."""
    from crl.grid import events, render_svg

    pickups, openings = events(result.world, result.path) if result.solvable else ([], [])
    return render_svg(result.world, result.path or None, pickups, openings)


MAX_SEEDS = 10_000    # --seeds: each seed trains a whole Q-learning run


def compare(program: Program, *, episodes: int | None = None, seeds: int = 5, label: str = "", progress=None,
            out: str | Path | None = None):
    """The paper's experiment (docs/experiment.md): the planner once, Q-learning for `episodes`
    (default 5000) on each of `seeds` seeds, in one simulator; `progress(done, total)` counts episodes.
    With `out`, comparison.json and the figures are written into that folder. Returns the comparison
    and the paths written.

    Every option, and whether figures can be drawn, is checked before any work. Raises `CrlError`
    with code `unreachable_goal` when no goal is reachable.
    """
    import json

    from crl.planning.experiment import compare as _compare
    from crl.planning.figures import require_matplotlib, write_figures
    from crl.planning.qlearning import QConfig

    if episodes is not None and episodes < 1:
        raise UsageError(f"--episodes needs at least 1, got {episodes}")
    if not 1 <= seeds <= MAX_SEEDS:
        raise UsageError(f"--seeds needs 1 to {MAX_SEEDS}, got {seeds}")
    config = QConfig(episodes=episodes, seed=0) if episodes is not None else QConfig()
    if out is not None:
        require_matplotlib()
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"cannot write {out}: it is a file, not a folder",
                             hint="--out names a folder for comparison.json and the figures")
    if has_agents(program):  # the team planner against independent Q-learners, one per agent
        from crl.planning.team_qlearning import compare_team

        team = plan_agents(program)
        if not team.solvable:
            raise CrlError(team.explanation, code="unreachable_goal")
        comparison = compare_team(team, config, range(seeds), label=label)
        if out is None:
            return comparison, []
        _folder(out)
        write(out / "comparison.json", json.dumps(comparison_json(comparison), indent=1) + "\n")
        return comparison, [out / "comparison.json"]
    world = plan(program).world  # with the cells and moves the world's rules block, for the simulator
    comparison = _compare(world, lambda _world: plan(program), config, range(seeds), label=label, progress=progress)
    if out is None:
        return comparison, []
    _folder(out)
    write(out / "comparison.json", json.dumps(comparison_json(comparison), indent=1) + "\n")
    return comparison, [out / "comparison.json", *write_figures(comparison, world, out)]


def _folder(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UsageError(f"cannot write {out}: {err.strerror or err}") from None



def progress_bar(stream, label: str = ""):
    """A one-line progress bar for `compare`'s `progress`, drawn on `stream` only when it is a terminal."""
    from crl.planning.progress import ProgressBar

    return ProgressBar(stream, label)


def elapsed(stream, label: str = "", after: float = 3.0):
    """A context that shows `label: N s` on `stream`, only a terminal, once a block has run `after` seconds."""
    from crl.planning.progress import Elapsed

    return Elapsed(stream, label, after)


def comparison_json(comparison) -> dict:
    """The comparison as `crl compare --format json` prints it."""
    from crl.planning.experiment import to_json
    from crl.planning.team_qlearning import TeamComparison, team_to_json

    return team_to_json(comparison) if isinstance(comparison, TeamComparison) else to_json(comparison)


def comparison_table(comparison) -> str:
    """The comparison as the table `crl compare` prints."""
    from crl.planning.experiment import render_table
    from crl.planning.team_qlearning import TeamComparison, render_team_table

    table = render_team_table(comparison) if isinstance(comparison, TeamComparison) else render_table(comparison)
    return table if table.endswith("\n") else table + "\n"


def read_proof(path: str | Path) -> dict:
    """The JSON of a proof file (a `crl-proof`, or a `crl-proof-bundle`), parsed as the checker parses it.
    Raises `ProofFormatError`, naming the file, when it cannot be read or is not a JSON object."""
    from crl.checker.schema import parse_json

    try:
        raw = Path(path).read_bytes()
        data = parse_json(raw)
        if not isinstance(data, dict):
            _checker.check(raw)  # raises, naming what the top level is instead
    except OSError as err:
        raise _checker.ProofFormatError(f"{path}: cannot read: {err.strerror or err}") from None
    except _checker.ProofFormatError as err:
        raise _checker.ProofFormatError(f"{path}: {err}") from None
    return data


def check_file(path: str | Path, program: Program | None = None) -> list:
    """The checker's verdict on each proof of a proof file: one for a `crl-proof`, one per proof
    of a `crl-proof-bundle`. Raises `ProofFormatError`, naming the file, for a file that is neither."""
    data = read_proof(path)
    proofs = [data]
    if data.get("format") == _checker.BUNDLE:
        try:
            proofs = _checker.bundle_proofs(data)
        except _checker.ProofFormatError as err:
            raise _checker.ProofFormatError(f"{path}: {err}") from None
    if program is not None and program.worlds is not None and data.get("kind") in ("worlds", "conformant"):
        return check_worlds(data, program)
    if program is not None and data.get("kind") == "contingent":
        return check_contingent(data, program)
    try:
        results = [(check_certificate if _checker.certificate.is_certificate(proof) else _check_one)(proof, program)
                   for proof in proofs]
        bundle = data.get("format") == _checker.BUNDLE and data.get("kind") == "team"
        # with the world, the proofs must also be one for each of its agents
        agents = sorted(program.world.agents) if program is not None and has_agents(program) else None
        # one agent's proof assumes what the others do: only its team's check says whether they do
        if bundle or agents is not None and any(_is_agent_proof(p) for p in proofs):
            results.append(_checker.check_team(proofs, data.get("order") if bundle else None, agents))
        return results
    except _checker.ProofFormatError as err:
        raise _checker.ProofFormatError(f"{path}: {err}") from None


def explain(path: str | Path, *, goal: str | None = None) -> tuple[bool, str]:
    """The chain behind a plan (a world file) or a proof (a proof file, or a program and its `goal`),
    docs/chaining.md: (False for an unsolvable world, the text). A proof that does not check is a
    `CrlError` with code `invalid_proof`, a goal not derivable one with code `not_derivable`."""
    from crl.planning.chain import explain_text
    from crl.proof import summarize, summarize_json

    path = str(path)
    if path.endswith(".json"):
        if goal is not None:
            raise UsageError(f"--goal names a goal of a program; {path} is a proof file, which has its goal",
                             hint=f"drop --goal: crl explain {path}")
        data = read_proof(path)
        if data.get("format") == _checker.BUNDLE:
            raise UsageError(f"{path} is a {_checker.BUNDLE}; explain reads one proof",
                             hint="prove the answer to explain on its own: crl prove GOAL FILE.crl -o proof.json")
        try:
            result = check(data)
        except _checker.ProofFormatError as err:
            raise _checker.ProofFormatError(f"{path}: {err}") from None
        if not result.valid:
            raise CrlError(f"{path} is not explained: {result.message}", code="invalid_proof")
        return True, summarize_json(data)
    program = load(path)
    if program.world is not None:
        if goal is not None:
            raise UsageError(f"--goal is for a program without a grid block; {path} is a world, explained by its plan",
                             hint=f"drop --goal: crl explain {path}")
        result = plan(program)
        return result.solvable, explain_text(result)
    if goal is None:
        raise UsageError(f"{path} has no grid block: name a goal to explain, e.g. --goal 'path(a, d)'")
    return True, summarize(prove(program, goal).proofs[0])


def minigrid(env_id: str, seeds, *, proof: str | None = None, render: str | None = None, optimum: bool = False):
    """Plan MiniGrid episodes with their dynamics as rules, execute them in the env, and report (crl[minigrid]).

    `seeds`: ints or text like "0-99". Returns (the report `crl minigrid` prints, whether every episode was solved
    and, with `optimum`, as short as a breadth-first search over MiniGrid's own state). docs/minigrid.md.
    """
    from crl.envs import minigrid as _minigrid

    seeds = _minigrid.parse_seeds(seeds) if isinstance(seeds, str) else [int(s) for s in seeds]
    return _minigrid.command(env_id, seeds, proof_path=proof, render_path=render, optimum=optimum)


def minigrid_compare(env_id: str, env_seed: int = 0, seeds: int = 3, episodes: int = 300) -> str:
    """The planner against tabular Q-learning in one MiniGrid layout: the table `crl compare --minigrid` prints."""
    from crl.envs import minigrid_qlearning as _q

    return _q.compare(env_id, env_seed, seeds, _q.QConfig(episodes=episodes)).table()


def certify_not_derivable(program: Program, goal: str) -> dict:
    """A certificate (a dict, format "crl-certificate") that no fact matching `goal` follows from `program`.

    Raises `UsageError` with code `derivable` when one does (prove it instead). docs/proof-format.md,
    "Certificates", says what the checker verifies.
    """
    from crl.proof.certify import not_derivable

    return not_derivable(program, goal)


def certify_plan(program: Program, result=None) -> dict:
    """A certificate for the plan of a world program (`result`, as `plan(program)` returns it, or planned now):
    "shortest" for a plan, "not derivable" of `plan_goal(X, Y, M)` for an unsolvable world."""
    from crl.proof.certify import shortest, unsolvable

    result = plan(program) if result is None else result
    return shortest(result) if result.solvable else unsolvable(program)


def _is_agent_proof(proof) -> bool:
    """Whether `proof` (read JSON) is one agent's proof of a team plan, of `timed_goal`."""
    goal = proof.get("goal") if isinstance(proof, dict) else None
    return isinstance(goal, dict) and goal.get("pred") == "timed_goal"


def check_certificate(data, program: Program | None = None):
    """`check` for a certificate; with `program`, also verify that its embedded rules and input facts are
    `program`'s (that part uses crl's parser and compiler)."""
    result = _checker.check(data)
    if program is None or not result.valid:
        return result
    from crl.proof.certify import compare_certificate

    if has_agents(program):  # the relaxation's certificate that a team is unsolvable (docs/agents.md)
        from crl.checker.schema import parse_json
        from crl.planning.team_programs import certified_program

        program = certified_program(program, data if isinstance(data, dict) else parse_json(data))
    problem = compare_certificate(data, program)
    if problem is None:
        return result
    return dataclasses.replace(result, valid=False, message=f"invalid: {problem}")


def export_coq(data) -> str:
    """A proof (a dict, JSON text or bytes) as a Coq .v file: coqc accepts it exactly when the derivation holds,
    and its `Print Assumptions goal` lists the negations over derived facts it assumes (docs/proof-format.md,
    "Coq")."""
    from crl.export import export_coq as _export_coq

    return _export_coq(data)


def certify_plan_via(program: Program, subgoals: str, result=None) -> dict:
    """A certificate (kind "segments") that the plan through `subgoals` (as `crl plan --via` takes them) is
    shortest segment by segment, each from where the previous one ended; `result` is its `plan_via` result, or
    planned now. Raises `UsageError` when the world has no plan through them."""
    from crl.planning.chain import condition, parse_subgoals, plan_via
    from crl.proof.certify import segments

    atoms = parse_subgoals(subgoals)
    result = plan_via(program, atoms) if result is None else result
    if not result.plan.solvable:
        raise UsageError(f"no plan through the subgoals to certify: {result.plan.explanation}")
    conditions = [", ".join(map(str, condition(atom, program))) for atom in atoms] + ["goal(X, Y)"]
    return segments(program, conditions, [segment.end for segment in result.segments])


TEAM_PLANNERS = ("central", "prioritised", "cbs")
"""`plan_agents(program, planner)`: the centralised planner, the prioritised one (then conflict-based search,
then the centralised planner for at most 3 agents), conflict-based search alone (docs/agents.md)."""


def team_planner(program: Program) -> str:
    """The planner `crl plan` uses for a world with agents when none is asked for: the centralised one
    (optimal) for a team it takes, at most `MAX_CENTRALISED` agents, else the prioritised one."""
    from crl.planning.agents import MAX_CENTRALISED

    return "central" if len(program.world.agents) <= MAX_CENTRALISED else "prioritised"


def plan_agents(program: Program, planner: str = "central"):
    """The joint plan of a world with agents (digits 1-9 in its map): with `planner="central"` least makespan,
    then least sum of costs, every step justified by its proof; "prioritised" or "cbs" the scalable planners,
    one proof per agent (docs/agents.md)."""
    from crl.planning.agents import plan_agents as _plan_agents

    if planner not in TEAM_PLANNERS:
        raise UsageError(f"unknown team planner {planner!r}", hint=f"choose one of {', '.join(TEAM_PLANNERS)}")
    from crl.planning.team_relaxed import certify_unsolvable  # no plan: the relaxation may prove none exists

    if planner == "prioritised":
        from crl.planning.prioritised import plan_prioritised

        return plan_prioritised(program)  # certifies an unsolvable team itself, as it is called from Python too
    if planner == "cbs":
        from crl.planning.cbs import plan_cbs

        return certify_unsolvable(program, plan_cbs(program))
    return certify_unsolvable(program, _plan_agents(program))


def team_proof_json(result) -> dict:
    """A solved team plan's proof: the centralised planner's one proof, or a `crl-proof-bundle` of kind `team`,
    one proof per agent in agent order, which `crl check` checks one by one and then together: no two agents
    meet or swap, and each reservation a proof assumed is what the others do (docs/agents.md, with the planning
    order of a prioritised plan, whose agents were each planned around those before them)."""
    if result.proof is not None:
        return result.proof.to_json()
    proofs = [result.proofs[a].to_json() for a in sorted(result.proofs)]
    order = {"order": list(result.order)} if result.planner == "prioritised" else {}
    return {"format": _checker.BUNDLE, "version": 1, "kind": "team"} | order | {"proofs": proofs}


def has_agents(program: Program) -> bool:
    """Whether `program` is a world with agents (digits 1-9 in its map), planned by `plan_agents`."""
    return program.world is not None and bool(program.world.agents)


def learn(program: Program, *, episodes: int = 50):
    """Learn a world with hidden dynamics by safe trial (docs/learning.md): the tries, what each taught,
    and the final plan whose proof cites the observations it rests on."""
    from crl.planning.learn import hidden_of, learn as _learn

    if not isinstance(program, Program):
        raise UsageError(f"learn() needs a world Program (from crl.load or crl.parse), got {type(program).__name__}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise UsageError(f"learn(episodes=...) is a positive integer, got {episodes!r}")
    return _learn(hidden_of(program), episodes=episodes)


def compare_learner(program: Program, *, seeds: int = 5, episodes: int | None = None,
                    out: str | Path | None = None, label: str = ""):
    """The safe learner, Q-learning over `seeds` and the planner with full knowledge on one hidden world:
    fatal and invalid actions, tries, moves until the first success and until the optimal plan is known.
    With `out`, comparison.json (the rows and the actions per episode) and learner_curves.png (cumulative
    invalid and fatal actions per episode, the three agents) are written into that folder, their paths
    in the comparison's `written`; whether they can be is checked before any work."""
    import json

    from crl.planning.learn import compare as _compare, hidden_of

    if not isinstance(program, Program):
        raise UsageError(f"compare_learner() needs a world Program, got {type(program).__name__}")
    for name, value in (("seeds", seeds), ("episodes", 500 if episodes is None else episodes)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise UsageError(f"compare_learner({name}=...) is a positive integer, got {value!r}")
    if out is not None:
        from crl.planning.figures import require_matplotlib

        require_matplotlib()
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"cannot write {out}: it is a file, not a folder",
                             hint="--out names a folder for comparison.json and the figure")
    comparison = _compare(hidden_of(program), seeds=seeds, episodes=500 if episodes is None else episodes)
    comparison.label = label
    comparison.written = []
    if out is not None:
        from crl.planning.figures import learner_curves

        _folder(out)
        data = {"rows": comparison.rows, "seeds": comparison.seeds, "episodes": comparison.episodes,
                "per_episode": comparison.per_episode()}
        write(out / "comparison.json", json.dumps(data, indent=1) + "\n")
        comparison.written = [out / "comparison.json", learner_curves(comparison, out / "learner_curves.png")]
    return comparison


def learner_table(comparison) -> str:
    from crl.planning.learn import comparison_table

    return comparison_table(comparison)


def learn_text(result) -> str:
    from crl.planning.learn import describe

    return describe(result)


def learn_json(result) -> dict:
    from crl.planning.learn import to_json

    return to_json(result)


__all__ = [
    "__version__",
    "Answers",
    "CrlError",
    "LARGE_MAP",
    "MAX_SEEDS",
    "Model",
    "Program",
    "ProofFormatError",  # noqa: F822 - served by the module's __getattr__
    "Proved",
    "STAGES",
    "WorldsProved",
    "answer",
    "certify_not_derivable",
    "certify_plan",
    "certify_plan_via",
    "check",
    "check_certificate",
    "check_file",
    "check_contingent",
    "check_worlds",
    "compare",
    "compare_learner",
    "comparison_json",
    "comparison_table",
    "conformant_json",
    "contingent_json",
    "contingent_svg",
    "contingent_text",
    "conformant_text",
    "elapsed",
    "evaluate",
    "explain",
    "export_coq",
    "has_agents",
    "learn",
    "learn_json",
    "learn_text",
    "learner_table",
    "load",
    "minigrid",
    "minigrid_compare",
    "parse",
    "parse_query",
    "plan",
    "plan_agents",
    "team_proof_json",
    "plan_conformant",
    "plan_contingent",
    "plan_json",
    "plan_svg",
    "plan_text",
    "plan_via",
    "progress_bar",
    "prove",
    "prove_worlds",
    "read_proof",
    "show",
    "write",
    "writing",
]


# Possible worlds (docs/worlds.md): a program with uncertain input proves a goal, and plans, in each world.

@frozen
class WorldsProved(Frozen):
    """What `crl prove` found on a program with possible worlds: per world, a proof or none."""

    goal: str
    choices: list                   # each world's choices, as strings
    proofs: dict                    # world index -> its proof, for the worlds where the goal holds
    chain: object = None

    def __init__(self, goal: str, choices: list, proofs: dict, chain: object = None):
        own = self.__dict__
        own["goal"], own["choices"], own["proofs"], own["chain"] = goal, choices, proofs, chain

    @property
    def verdict(self) -> str:
        """`every`, `some` or `none`: in how many worlds the goal holds."""
        return "every" if len(self.proofs) == len(self.choices) else "some" if self.proofs else "none"

    @property
    def failing(self) -> list[int]:
        return [i for i in range(len(self.choices)) if i not in self.proofs]

    def to_json(self) -> dict:
        """A `crl-proof-bundle` of the proofs, with `worlds` saying which world each one is of."""
        order = sorted(self.proofs)
        worlds = [{"world": i + 1, "choices": self.choices[i], "holds": i in self.proofs}
                  | ({"proof": order.index(i)} if i in self.proofs else {}) for i in range(len(self.choices))]
        return {"format": _checker.BUNDLE, "version": 1, "kind": "worlds", "goal": self.goal, "verdict": self.verdict,
                "worlds": worlds, "proofs": [self.proofs[i].to_json() for i in order]}

    def render(self, format: str) -> str:
        import json

        if format == "json":
            return json.dumps(self.to_json(), indent=1, ensure_ascii=False) + "\n"
        if format == "text":
            parts = [self.summary()]
            for i in sorted(self.proofs):
                parts.append(f"world {i + 1} ({_named(self.choices[i])}):\n{self.proofs[i].to_text().rstrip()}")
            return "\n\n".join(parts) + "\n"
        raise UsageError(f"no format {format!r} for possible worlds; the formats are text, json")

    def summary(self) -> str:
        head = (f"{self.goal} holds in every world ({len(self.choices)})" if self.verdict == "every"
                else f"{self.goal} holds in {len(self.proofs)} of {len(self.choices)} worlds")
        fails = "; ".join(f"world {i + 1} ({_named(self.choices[i])})" for i in self.failing[:8])
        more = f"; and {len(self.failing) - 8} more" if len(self.failing) > 8 else ""
        return head + (f"; it fails in {fails}{more}" if fails else "")


def _named(choices: list) -> str:
    return ", ".join(choices) or "no choice"


def prove_worlds(program: Program, goal: str) -> WorldsProved:
    """Prove one goal atom in every possible world of `program`: whether it holds in every world,
    some or none, with a proof per world where it holds. Raises `not_derivable`, naming the worlds,
    when it holds in none."""
    from crl.program.query import goal_atom
    from crl.proof import prove as _prove

    if program.worlds is None:
        raise UsageError(f"{program.source} has no uncertain input", hint="crl prove GOAL FILE proves it in the one world")
    if ";" in goal:
        raise UsageError("a program with possible worlds proves one goal at a time", hint="name one goal")
    atom = goal_atom(goal)
    worlds = program.worlds
    proofs, choices = {}, []
    for i in range(len(worlds)):
        world_program = worlds.program(i)
        check_atom(world_program, atom, "goal")
        choices.append(worlds.choices(i))
        try:
            proofs[i] = _prove(evaluate(world_program, goals=[atom.pred]), goal)[0]
        except CrlError as exc:
            if exc.code != "not_derivable":
                raise
    result = WorldsProved(goal.strip(), choices, proofs)
    if result.verdict == "none":
        raise UsageError(f"{atom} holds in none of the {len(choices)} possible worlds", code="not_derivable",
                         hint=f"it fails in world 1 ({_named(choices[0])}) and every other")
    return result


def plan_conformant(program: Program):
    """The shortest move sequence that is valid and ends on a goal in every possible world of a world
    program with uncertain input, with a proof per world (docs/worlds.md); `.solvable`, `.moves`, `.proofs`."""
    from crl.planning.conformant import plan_conformant as _plan

    if not isinstance(program, Program):
        raise UsageError(f"plan_conformant() needs a world Program (from crl.load or crl.parse), got "
                         f"{type(program).__name__}", hint="load the world first: crl.plan_conformant(crl.load(path))")
    return _plan(program)


def conformant_json(result) -> dict:
    """A conformant plan as a `crl-proof-bundle`: the moves, and per world its choices and proof."""
    worlds = [{"world": i + 1, "choices": c, "proof": i} for i, c in enumerate(result.choices)]
    return {"format": _checker.BUNDLE, "version": 1, "kind": "conformant", "moves": result.moves,
            "worlds": worlds, "proofs": [p.to_json() for p in result.proofs]}


def conformant_text(result) -> str:
    """What `crl plan` prints for a world with possible worlds."""
    if not result.solvable:
        return result.explanation + "\n"
    lines = [f"conformant plan: {plural(result.length, 'move')} valid in every one of {len(result.choices)} "
             f"possible worlds ({result.beliefs} belief states, {result.seconds:.2f} s)",
             " ".join(result.moves) or "(no move)"]
    for i, (choices, replay) in enumerate(zip(result.choices, result.replays)):
        lines.append(f"world {i + 1} ({_named(choices)}): goal at {replay.final_pos} after "
                     f"{plural(replay.moves_used, 'move')}, {plural(len(replay.invalid), 'invalid action')}")
    return "\n".join(lines) + "\n"


def check_worlds(data: dict, program: Program) -> list:
    """Check a possible-worlds bundle against the program it claims: each proof against its own world's
    program (a conformant plan's: the world's program following the bundle's moves), and, for a
    conformant plan, that every world of the program has its proof."""
    from crl.planning.conformant import follow_program

    if program.worlds is None:
        raise UsageError(f"{program.source} has no uncertain input, and the bundle is of possible worlds")
    entries = data.get("worlds")
    proofs = data.get("proofs")
    if not isinstance(entries, list) or not isinstance(proofs, list):
        raise _checker.ProofFormatError('a bundle of possible worlds needs lists "worlds" and "proofs"')
    results = []
    seen = set()
    follow = None  # world 1's program following the moves: every world's is it with that world's facts
    for entry in entries:
        if not isinstance(entry, dict) or "proof" not in entry:
            continue
        world, k = entry.get("world"), entry.get("proof")
        if type(world) is not int or not 1 <= world <= len(program.worlds) or type(k) is not int \
                or not 0 <= k < len(proofs):
            raise _checker.ProofFormatError(f"a world entry names world {world!r} and proof {k!r}, which do not exist")
        seen.add(world - 1)
        world_program = program.worlds.program(world - 1)
        if data.get("kind") == "conformant":
            moves = data.get("moves")
            if not isinstance(moves, list) or not all(isinstance(m, str) for m in moves):
                raise _checker.ProofFormatError('a conformant bundle needs a list of moves "moves"')
            if follow is None:
                follow = follow_program(program.worlds.program(0), moves)
            world_program = program.worlds.program(world - 1, base=follow)
        results.append(check(proofs[k], world_program))
    missing = [i for i in range(len(program.worlds)) if i not in seen]
    if data.get("kind") == "conformant" and missing:
        results.append(dataclasses.replace(results[0], valid=False, message=f"invalid: world {missing[0] + 1} "
                                           f"({_named(program.worlds.choices(missing[0]))}) has no proof"))
    return results


def plan_contingent(program: Program):
    """A policy tree that branches on what the agent observes, minimising the worst-case number of moves to a
    goal in every possible world, with a proof per world along its branch (docs/worlds.md, Contingent plans);
    `.solvable`, `.depth`, `.tree`, `.proofs`."""
    from crl.planning.contingent import plan_contingent as _plan

    if not isinstance(program, Program):
        raise UsageError(f"plan_contingent() needs a world Program (from crl.load or crl.parse), got "
                         f"{type(program).__name__}", hint="load the world first: crl.plan_contingent(crl.load(path))")
    return _plan(program)


def contingent_json(result) -> dict:
    """A contingent plan as a `crl-proof-bundle`: the policy tree, and per world its choices, leaf and proof."""
    from crl.planning.contingent import tree_json

    if not result.solvable:
        return {"solvable": False, "explanation": result.explanation}
    worlds = [{"world": i + 1, "choices": c, "leaf": result.leaf_of[i], "proof": i}
              for i, c in enumerate(result.choices)]
    return {"format": _checker.BUNDLE, "version": 1, "kind": "contingent", "depth": result.depth,
            "sense_arity": result.sense_arity, "tree": [tree_json(node) for node in result.tree],
            "worlds": worlds} | result.program | {"proofs": result.proofs}


def contingent_text(result) -> str:
    """What `crl plan --sense` prints: the worst case, the tree, and per world the simulator's run."""
    from crl.planning.contingent import tree_text

    if not result.solvable:
        return result.explanation + "\n"
    lines = [f"contingent plan: at most {plural(result.depth, 'move')} in every one of {len(result.choices)} "
             f"possible worlds, {len(result.leaves)} {'leaf' if len(result.leaves) == 1 else 'leaves'} ({result.beliefs} belief states, "
             f"{result.seconds:.2f} s)", tree_text(result).rstrip()]
    for i, (choices, (made, invalid, _)) in enumerate(zip(result.choices, result.replays)):
        if i < 16:
            lines.append(f"world {i + 1} ({_named(choices)}): goal after {plural(len(made), 'move')}, "
                         f"{plural(len(invalid), 'invalid action')}")
    if len(result.choices) > 16:
        lines.append(f"... and {len(result.choices) - 16} more worlds, each on a goal with 0 invalid actions")
    return "\n".join(lines) + "\n"


def contingent_svg(result) -> str:
    """The policy tree's branches as an SVG picture."""
    from crl.planning.contingent import tree_svg

    return tree_svg(result)


def check_contingent(data: dict, program: Program) -> list:
    """Check a contingent bundle against its program: the checker's reading of the tree (each world's proof
    follows its leaf's branch), then each proof against its own world's program following that branch."""
    from crl.planning.contingent import Leaf, branch_base, branch_program

    if program.worlds is None:
        raise UsageError(f"{program.source} has no uncertain input, and the bundle is of possible worlds")
    from crl.planning.contingent import sense_arity

    proofs = _checker.bundle_proofs(data)
    arity = sense_arity(program.worlds.first)
    branches = {}

    def walk(nodes, moves, sees):
        for node in nodes:
            seen = sees + [tuple(tuple(row) for row in node["sees"])]
            if node["goal"]:
                for w in node["worlds"]:
                    branches[w] = Leaf(moves, seen, [])
            else:
                walk(node["then"], moves + [node["move"]], seen)

    walk(data["tree"], [], [])
    missing = [i for i in range(len(program.worlds)) if i + 1 not in branches]
    if missing or len(branches) != len(program.worlds):
        raise _checker.ProofFormatError(f"the tree has no branch for world {missing[0] + 1 if missing else len(branches)} "
                               f"of {len(program.worlds)}")
    base = branch_base(program.worlds.first, arity)
    results = []
    for entry in data["worlds"]:
        world = entry["world"]
        mine = program.worlds.program(world - 1, base=branch_program(base, branches[world]))
        results.append(check(proofs[entry["proof"]], mine))
    return results


def short_lived() -> None:
    """Declare this process short-lived, as the `crl` command is: what bulk steps build (facts read
    from files, an evaluated model) is then frozen out of the cyclic collector's sight, so that no
    later collection walks millions of tuples again (crl/collector.py). A long-lived program using
    the library should not call it: a cycle among objects alive at a freeze is never collected."""
    from crl import collector

    collector.keep_built()
