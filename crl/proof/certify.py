"""Certificates for "no" and for "shortest" (format "crl-certificate", docs/proof-format.md, "Certificates").

Owns: writing them from crl's own evaluation, and `compare_certificate` (are a certificate's embedded program and
input facts the ones of a given program?). Nothing here decides validity: `crl.checker` re-derives everything.

- `not_derivable(program, goal)`: the model of the goal's cone, which the checker shows closed under every rule.
- `unsolvable(program)`: the same for a world's `plan_goal(X, Y, M)`: the reachable states, closed under every move.
- `shortest(plan)`: the breadth-first layers of the states `at(X, Y, M)` before the plan's goal, read off the
  recorded provenance of the (stopped) planning model: a state's depth is one more than its `at` premise's.
"""

from __future__ import annotations

import copy
import json

from crl.engine import evaluate
from crl.errors import UsageError
from crl.program import Program
from crl.program import arith
from crl.proof.encode import _sort_key, program_digest, program_json
from crl.proof.extract import _shape
from crl.syntax import nodes as n

FORMAT = "crl-certificate"
VERSION = 1
PLAN_GOAL = "plan_goal(X, Y, M)"
STATE = "at"


def goal_json(atom: n.Atom) -> dict:
    """A goal atom as a certificate writes it: constants, and variables (each `_` a distinct one)."""
    args, anonymous = [], 0
    for term in atom.args:
        if isinstance(term, n.Var):
            anonymous += term.name == "_"
            args.append({"var": f"_{anonymous}" if term.name == "_" else term.name})
        elif not n.variables(term):
            args.append(term.value if isinstance(term, n.Const) else arith.evaluate(term, {}))
        else:
            raise UsageError(f"goal argument {term} is an expression with variables; give a constant or a variable")
    return {"pred": atom.pred, "args": args}


def _rows(rows) -> list:
    return sorted((list(row) for row in rows), key=_sort_key)


def _header(program: Program, kind: str, goal: dict, cone: set) -> dict:
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "goal": goal,
        "program": copy.deepcopy(program_json(program)),
        "program_sha256": program_digest(program),
        "inputs": {pred: _rows(program.facts.get(pred, ())) for pred in sorted(cone)},
    }


def not_derivable(program: Program, goal: str) -> dict:
    """The certificate that no fact matching `goal` (an atom, constants and variables) is derivable.

    Raises UsageError (code `derivable`) when one is: then there is a proof to give instead.
    """
    from crl.proof import goal_atom, matching_facts

    atom = goal_atom(goal)
    model = evaluate(program, goals=[atom.pred], proofs=False)
    found = matching_facts(model, atom)
    if found:
        raise UsageError(f"{n.format_fact(atom.pred, found[0])} is derivable, so there is no certificate that "
                         f"{atom} is not", hint="prove it instead", code="derivable")
    cone = program.strata.cone([atom.pred])
    data = _header(program, "not-derivable", goal_json(atom), cone)
    data["model"] = {pred: _rows(model.facts(pred)) for pred in sorted(cone & program.derived())}
    return data


def unsolvable(program: Program) -> dict:
    """The certificate that a world has no plan: the reachable states, closed under every move, hold no goal."""
    return not_derivable(program, PLAN_GOAL)


def shortest(plan) -> dict:
    """The certificate that `plan` (a solvable `crl.planning.Plan`) is a shortest plan of its world.

    The layers are the `at` states of depth 0..L-1 in the model the planner stopped, L the plan's length.
    """
    if not plan.solvable:
        raise UsageError("an unsolvable world has no shortest plan; certify that it is unsolvable instead")
    model = plan.proof.model
    program = model.program
    rules = {clause.id: clause for clause in program.rules}
    depth: dict[tuple, int] = {}
    for args in model.facts(STATE):
        stack = [args]
        while stack:
            state = stack[-1]
            if state in depth:
                stack.pop()
                continue
            prov = model.provenance(STATE, state)
            previous = None
            if prov is not None:
                preds = _shape(rules[prov[0]]).preds
                previous = next((fact for pred, fact in zip(preds, prov[1:]) if pred == STATE), None)
            if previous is None:
                depth[state] = 0
            elif previous in depth:
                depth[state] = depth[previous] + 1
            else:
                stack.append(previous)
                continue
            stack.pop()
    layers = [[] for _ in range(plan.length)]
    for state, d in depth.items():
        if d < plan.length:
            layers[d].append(state)
    data = _header(program, "shortest", goal_json(_plan_goal()), program.strata.cone(["plan_goal"]))
    data.update({"state": STATE, "length": plan.length, "layers": [_rows(layer) for layer in layers]})
    return data


def _plan_goal() -> n.Atom:
    from crl.proof import goal_atom

    return goal_atom(PLAN_GOAL)


def compare_certificate(data, program: Program) -> str | None:
    """Why a certificate's embedded program or input facts are not `program`'s, or None when they are."""
    from crl.proof.encode import compare_program

    if isinstance(data, (str, bytes)):
        data = json.loads(data)
    problem = compare_program({"program": data["program"], "axioms": [], "extensions": {}}, program)
    if problem is not None:
        return problem.replace("the proof's", "the certificate's").replace("the proof", "the certificate")
    for pred, rows in data["inputs"].items():
        if {tuple(r) for r in rows} != program.facts.get(pred, set()):
            return f"the certificate's input facts of {pred} are not the given program's facts of {pred}"
    return None
