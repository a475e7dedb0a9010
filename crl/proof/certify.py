"""Certificates for "no" and for "shortest" (format "crl-certificate", docs/proof-format.md, "Certificates").

Owns: writing them from crl's own evaluation, and `compare_certificate` (are a certificate's embedded program and
input facts the ones of a given program?). Nothing here decides validity: `crl.checker` re-derives everything.

- `not_derivable(program, goal)`: the model of the goal's cone, which the checker shows closed under every rule.
- `unsolvable(program)`: the same for a world's `plan_goal(X, Y, M)`: the reachable states, closed under every move.
- `segments(program, conditions, ends)`: for a chained plan, one shortest certificate per segment, each from
  where the previous segment ended.
- `shortest(plan)`: the breadth-first layers of the states `at(X, Y, M)` before the plan's goal, read off the
  recorded provenance of the (stopped) planning model: a state's depth is one more than its `at` premise's.
"""

from __future__ import annotations

import copy
import dataclasses
import json

from crl.engine import evaluate
from crl.errors import UsageError
from crl.program import Program
from crl.program import arith
from crl.program.query import goal_atom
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
    atom = goal_atom(goal)
    model = evaluate(program, goals=[atom.pred], proofs=False)
    found = model.matching(atom)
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
    data = _header(model.program, "shortest", goal_json(goal_atom(PLAN_GOAL)),
                   model.program.strata.cone(["plan_goal"]))
    return _layers(data, _depths(model), plan.length)


def segments(program: Program, conditions: list[str], ends: list[tuple]) -> dict:
    """The certificate that a chained plan is shortest segment by segment: segment k reaches, from where segment
    k - 1 ended (from the start, for the first), a state satisfying `conditions[k]` (a rule body over X, Y, M,
    e.g. `key_bit(a, B), M band B != 0` or `goal(X, Y)`) in the fewest moves, and ends in state `ends[k]`.

    Segment k's program is the world's, with the rules that start `at` replaced by input facts (the states
    where segment k - 1 ended) and one more rule, `segment_goal(X, Y, M) :- at(X, Y, M), CONDITION.` Raises
    UsageError when a segment does not end in a state its condition first holds in.
    """
    from crl.program.clauses import lower_rule
    from crl.syntax.parse import parse_text

    steps = [rule for rule in program.rules
             if rule.head.pred != STATE or any(atom.pred == STATE for atom in rule.positives)]
    rules = [dataclasses.replace(rule, id=i) for i, rule in enumerate(steps)]
    starts = evaluate(program, goals=[STATE], proofs=False, stop_when=STATE).facts(STATE)
    arities = dict(program.arities, segment_goal=(3, None))
    out = []
    for k, (condition, end) in enumerate(zip(conditions, ends), start=1):
        text = f"segment_goal(X, Y, M) :- at(X, Y, M), {condition}."
        goal_rule = lower_rule(parse_text(text, f"segment {k}").items[0], len(rules))
        segment = Program(rules + [goal_rule], dict(program.facts, **{STATE: set(starts)}), [], arities,
                          program.world, f"{program.source}, segment {k}")
        model = evaluate(segment, goals=["segment_goal"], stop_when="segment_goal")
        depths = _depths(model)
        end = tuple(end)
        if end not in model.facts("segment_goal"):
            raise UsageError(f"segment {k} ends in {end}, which is not a first state where {condition} holds")
        data = _header(segment, "shortest", goal_json(goal_atom("segment_goal(X, Y, M)")),
                       segment.strata.cone(["segment_goal"]))
        out.append(_layers(data, depths, depths[end]))
        starts = {end}
    return {"format": FORMAT, "version": VERSION, "kind": "segments", "segments": out}


def _depths(model) -> dict[tuple, int]:
    """Each `at` state's depth: 0 for an input or start state, else one more than its recorded `at` premise's."""
    rules = {clause.id: clause for clause in model.program.rules}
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
    return depth


def _layers(data: dict, depths: dict, length: int) -> dict:
    layers = [[] for _ in range(length)]
    for state, d in depths.items():
        if d < length:
            layers[d].append(state)
    data.update({"state": STATE, "length": length, "layers": [_rows(layer) for layer in layers]})
    return data


def compare_certificate(data, program: Program) -> str | None:
    """Why a certificate's embedded program or input facts are not `program`'s, or None when they are."""
    from crl.proof.encode import compare_program

    if isinstance(data, (str, bytes)):
        data = json.loads(data)
    if data.get("kind") == "segments":
        raise UsageError("a segments certificate embeds one program per segment, derived from the world's, so it "
                         "cannot be compared with a program", hint="check it without --program")
    problem = compare_program({"program": data["program"], "axioms": [], "extensions": {}}, program)
    if problem is not None:
        return problem.replace("the proof's", "the certificate's").replace("the proof", "the certificate")
    for pred, rows in data["inputs"].items():
        if {tuple(r) for r in rows} != program.facts.get(pred, set()):
            return f"the certificate's input facts of {pred} are not the given program's facts of {pred}"
    return None
