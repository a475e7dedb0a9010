"""The public face of crl: parse, load, evaluate, prove, check.

Everything a library user or the CLI needs goes through these names (see docs/api.md);
the stages behind them (syntax, program, engine, proof, checker, planning) may change shape.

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
import re
from pathlib import Path

from crl import checker as _checker
from crl.engine import Model as _EngineModel
from crl.engine import evaluate as _evaluate
from crl.engine import parse_query
from crl.errors import CrlError, ProgramError, UsageError
from crl.program import Program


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


def load(*paths: str | Path) -> Program:
    """A program from one or more .crl files, following `#include` relative to each including file."""
    if not paths:
        raise UsageError("load() needs at least one path")
    for path in paths:
        if not isinstance(path, (str, Path)):
            raise UsageError(f"load() takes paths of .crl files (str or Path), got {type(path).__name__}",
                             hint="to parse program text, use crl.parse(text)")
    return Program.from_files(paths)


class Model(_EngineModel):
    """An evaluated program: relations, queries, and proofs of any derived fact."""

    def proof(self, atom):
        """The proof of a ground atom, or of the answer to a query atom with the smallest proof.

        `atom` is text (`"path(a, X)"`) or a one-atom `Query` from `crl.parse_query`.
        Raises `UsageError` when the atom is not in the model, or when the model was evaluated
        with `proofs=False`; `ProgramError` (`unknown_predicate`, `arity_mismatch`) when the
        program has no such predicate.
        """
        from crl.proof import prove

        proofs = prove(self, atom, every=False)
        return proofs[0]

    def all_proofs(self, atom) -> list:
        """A proof of every answer of a query atom, smallest first."""
        from crl.proof import prove

        return prove(self, atom, every=True)


def evaluate(program: Program, *, proofs: bool = True, stop_when: str | None = None, goals=None) -> Model:
    """Evaluate a program to its model. `proofs=False` skips recording provenance (faster).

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
    """
    if program is not None and not isinstance(program, Program):
        raise UsageError(f"check(program=...) is a crl Program, got {type(program).__name__}",
                         hint="parse the text first: crl.check(proof, program=crl.parse(text))")
    result = _checker.check(data)
    if program is None or not result.valid:
        return result
    from crl.proof import compare_program

    problem = compare_program(data, program)
    if problem is None:
        return result
    return dataclasses.replace(result, valid=False, message=f"invalid: {problem}")


def plan(program: Program):
    """The shortest plan of a world program (a grid block plus rules), justified by its proof.

    `program` is a Program: a world file is read with `crl.plan(crl.load("worlds/paper.crl"))`.
    """
    from crl.planning import plan as _plan

    if not isinstance(program, Program):
        hint = {str: "a path is read with crl.load: crl.plan(crl.load(path))",
                Model: "plan evaluates the world itself: pass the Program, crl.plan(model.program)"}
        raise UsageError(f"plan() needs a world Program (from crl.load or crl.parse), got {type(program).__name__}",
                         hint=next((h for t, h in hint.items() if isinstance(program, t)),
                                   "load the world first: crl.plan(crl.load(path))"))

    return _plan(program)


__all__ = ["CrlError", "Model", "Program", "check", "evaluate", "load", "parse", "parse_query", "plan"]
