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
from pathlib import Path

from crl import checker as _checker
from crl.engine import Model as _EngineModel
from crl.engine import evaluate as _evaluate
from crl.engine import parse_query
from crl.errors import CrlError, UsageError
from crl.program import Program


def parse(text: str, source: str = "inline") -> Program:
    """A program from text. `#include` paths are resolved relative to the current directory."""
    return Program.from_text(text, source)


def load(*paths: str | Path) -> Program:
    """A program from one or more .crl files, following `#include` relative to each including file."""
    if not paths:
        raise UsageError("load() needs at least one path")
    return Program.from_files(paths)


class Model(_EngineModel):
    """An evaluated program: relations, queries, and proofs of any derived fact."""

    def proof(self, atom: str):
        """The proof of a ground atom, or of the answer to a query atom with the smallest proof.

        Raises `UsageError` when the atom is not in the model, or when the model was evaluated
        with `proofs=False`.
        """
        from crl.proof import prove

        proofs = prove(self, atom, every=False)
        return proofs[0]

    def all_proofs(self, atom: str) -> list:
        """A proof of every answer of a query atom, smallest first."""
        from crl.proof import prove

        return prove(self, atom, every=True)


def evaluate(program: Program, *, proofs: bool = True, stop_when: str | None = None, goals=None) -> Model:
    """Evaluate a program to its model. `proofs=False` skips recording provenance (faster).

    `goals` (predicate names) restricts evaluation to the rules those predicates depend on;
    `stop_when` stops after the first iteration that derives a fact of that predicate.
    """
    if isinstance(goals, str):
        goals = [goals]
    if not isinstance(program, Program):
        raise UsageError(f"evaluate() needs a crl Program (from crl.parse or crl.load), got {type(program).__name__}")
    return _evaluate(program, proofs=proofs, stop_when=stop_when, goals=goals, model_type=Model)


def check(data, program: Program | None = None):
    """Check a proof (a dict, JSON text or bytes) with the independent checker.

    With `program`, also verify that the proof's embedded program is `program` (same rules,
    axioms among its facts, complete extensions): that part uses crl's parser and compiler.
    Returns the checker's result: `.valid`, `.message`, `.steps`, `.constructive`.
    """
    result = _checker.check(data)
    if program is None or not result.valid:
        return result
    from crl.proof import compare_program

    problem = compare_program(data, program)
    if problem is None:
        return result
    return dataclasses.replace(result, valid=False, message=f"invalid: {problem}")


def plan(program: Program):
    """The shortest plan of a world program (a grid block plus rules), justified by its proof."""
    from crl.planning import plan as _plan

    return _plan(program)


__all__ = ["CrlError", "Model", "Program", "check", "evaluate", "load", "parse", "parse_query", "plan"]


def plan_agents(program: Program):
    """The joint plan of a world with agents (digits 1-9 in its map): least makespan, then least
    sum of costs, every step justified by its proof (docs/agents.md)."""
    from crl.planning.agents import plan_agents as _plan_agents

    return _plan_agents(program)
