"""Unsolvable teams of any size, with a certificate: a relaxation of the joint dynamics that every joint
plan satisfies, and, when it fails, a certificate that it does.

Owns: `relaxed_program(program)` (the world's program with crl/grid/agents.crl, crl/grid/relaxed.crl
and what is generated from integers for the team: the fact `relax_mask(All)` and the rule
`team_possible :- could_finish(1), ..., could_finish(n).`), `relax(program) -> Relaxed` (which
agents could not finish, and the certificate when one could not) and `certify_unsolvable(program,
result)`, which the team planners' callers use when they give up.

The relaxation is monotone Datalog over the map: per agent the cells it could ever be on, ignoring
the other agents (docs/agents.md, "Unsolvable teams", argues that every joint plan's states are
among them). When `team_possible` does not follow, the certificate is the "not derivable" one of
docs/proof-format.md ("Certificates"): the relaxation's model, which the checker shows closed
under every rule and free of `team_possible`. (A proof of `team_unsolvable :- not team_possible.`
would say the same, but the checker recomputes a negated cone by fixpoint iteration: on twenty
agents on a 32 x 32 map it gave up at its join limit; the closed model is checked in one pass.)

Does not own: the planners (crl/planning/agents.py, prioritised.py, cbs.py), which say when they give
up, nor the per-agent relations (crl/grid/agents.crl).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

from crl.engine import evaluate
from crl.errors import Source, UsageError
from crl.planning.agents import agents_items, team_world
from crl.program import Program, build
from crl.proof.certify import not_derivable
from crl.syntax.parse import parse_text

RELAXED_NAME = "crl/grid/relaxed.crl"
GOAL = "team_possible"


@functools.cache
def relaxed_items() -> tuple:
    """The parsed rules of crl/grid/relaxed.crl (parsed once per process)."""
    text = resources.files("crl.grid").joinpath("relaxed.crl").read_text(encoding="utf-8")
    return parse_text(text, Source(RELAXED_NAME, text)).items


def team_rules(n: int, mask: int) -> str:
    """The rules generated for a team of `n` agents whose key bits make `mask`: crl text made only of
    integers and fixed names.

    >>> print(team_rules(2, 3), end="")
    relax_mask(3).
    team_possible :- could_finish(1), could_finish(2).
    """
    if type(n) is not int or n < 1 or type(mask) is not int or mask < 0:
        raise UsageError(f"a relaxed team has at least one agent and a mask >= 0, got {n!r} and {mask!r}")
    finish = ", ".join(f"could_finish({a})" for a in range(1, n + 1))
    return f"relax_mask({mask}).\n{GOAL} :- {finish}.\n"


@functools.cache
def _team_items(n: int, mask: int) -> tuple:
    text = team_rules(n, mask)
    return parse_text(text, Source(f"<relaxed team of {n} agents>", text)).items


def relaxed_program(program: Program) -> Program:
    """The world's program with the per-agent relations, the relaxation and the team's generated rules.

    Raises `UsageError` for a world whose rules derive `key_bit` (the mask of the key bits is read off
    the map's facts)."""
    world = team_world(program, limit=None)
    if program.items is None:
        raise UsageError("the program was not built from parsed items; load it with crl.load or crl.parse")
    if "key_bit" in program.derived():
        raise UsageError("the world's rules derive key_bit: the relaxation reads the key bits off the map")
    mask = 0
    for _, bit in program.facts.get("key_bit", set()):
        if type(bit) is int and bit > 0:
            mask |= bit
    items = list(program.items) + list(agents_items()) + list(relaxed_items()) + list(_team_items(len(world.agents),
                                                                                                  mask))
    relaxed = build(items, program.source)
    relaxed.world = program.world
    return relaxed


@dataclass
class Relaxed:
    """What the relaxation says of a team: `possible` (every agent could reach its goal; a joint plan may
    still not exist), the agents that could not (`stuck`), and when there are any, `certificate`, the
    certificate (a dict) that `team_possible` is not derivable, and `reason`, one sentence."""

    possible: bool
    stuck: list[int]
    certificate: dict | None
    reason: str
    program: Program


def relax(program: Program) -> Relaxed:
    """The relaxation of a team world: whether every agent could reach its goal, and if not, the certificate.

    >>> import crl
    >>> walled = "grid {\\n#######\\n#1.#2G#\\n#######\\n}\\ngoal_of(1, 4, 1).\\n"
    >>> relaxed = relax(crl.parse(walled))
    >>> relaxed.possible, relaxed.stuck, relaxed.reason
    (False, [1], 'agent 1 cannot reach any of its goals even if every other agent stood aside')
    >>> crl.check(relaxed.certificate).valid
    True
    """
    relaxed = relaxed_program(program)
    model = evaluate(relaxed, proofs=False)
    agents = sorted(program.world.agents)
    finish = {row[0] for row in model.facts("could_finish")}
    stuck = [a for a in agents if a not in finish]
    if not stuck:
        return Relaxed(True, [], None, "every agent could reach a goal if the others stood aside", relaxed)
    return Relaxed(False, stuck, not_derivable(relaxed, GOAL), _reason(model, stuck), relaxed)


def _reason(model, stuck: list[int]) -> str:
    """Per stuck agent, the doors and code doors on the border of the cells it could be on."""
    letters = {bit: letter for letter, bit in model.facts("key_bit")}
    steps: dict = {}
    for x, y, x2, y2, _ in model.facts("step_to"):
        steps.setdefault((x, y), set()).add((x2, y2))
    enter = {(x, y): (d, s) for x, y, d, _, s, _ in model.facts("enter")}
    parts = []
    for agent in stuck:
        region = {(x, y) for a, x, y in model.facts("can_be") if a == agent}
        border = {cell for here in region for cell in steps.get(here, ()) if cell not in region}
        needs = set()
        for cell in border:
            door, code = enter.get(cell, (0, 0))
            needs.update(f"door {letters[b].upper()} is never opened" for b in letters if door & b)
            needs.update(f"it never knows code {letters[b]}" for b in letters if code & b)
        detail = f" ({', '.join(sorted(needs))})" if needs else ""
        parts.append(f"agent {agent} cannot reach any of its goals even if every other agent stood aside{detail}")
    return "; ".join(parts)


def certify_unsolvable(program: Program, result):
    """`result`, a team planner's `TeamPlan` that found no plan, with the relaxation's verdict: when it
    proves the world unsolvable, `result.certificate` is the certificate that `team_possible` is not
    derivable and the explanation says so. A result that is solvable, or certified already, is returned
    as it is."""
    if result.solvable or result.certificate is not None:
        return result
    try:
        relaxed = relax(program)
    except UsageError:
        return result
    if not relaxed.possible:
        result.certificate = relaxed.certificate
        result.explanation = f"unsolvable: {relaxed.reason}; certified by the relaxation of docs/agents.md " \
                             f"(its certificate that {GOAL} does not follow checks with crl check)" + \
                             (f"; {result.explanation}" if result.explanation else "")
    return result
