"""The program a team's proof must embed, recomputed from the world it claims to plan (for
`crl check PROOF --program WORLD`, docs/proof-format.md, "Team plans").

Owns: `checked_program(program, data)` for proofs and `certified_program(program, data)` for
certificates. A team world has two kinds of proof, told apart by the goal's predicate: the
centralised planner's joint plan (`team_goal`) and one agent's plan in a team bundle (`timed_goal`:
the world's program with crl/grid/agents.crl and crl/grid/timed.crl, and the reservation facts the
proof states); and one kind of certificate, the relaxation's that the world is unsolvable
(`team_possible` not derivable, crl/planning/team_relaxed.py). The reservation facts (`me`,
`busy`, ...) and the agent's own errand facts (`errand`, `errands_required`) are the one part taken from the proof: what they say of the other agents is checked
by the team check (crl/checker/team.py), against the other agents' proofs.

Does not own: the comparison itself (`crl.proof.compare_program`), nor the checker.
"""

from __future__ import annotations

import json

from crl.planning.agents import checked_program as joint_program
from crl.planning.prioritised import OWN, RESERVATIONS, timed_program
from crl.planning.team_relaxed import GOAL, relaxed_program
from crl.program import Program


def checked_program(program: Program, data) -> Program:
    """The program the proof `data` (a dict, JSON text or bytes, already read by the checker) must embed
    when it was made in the team world `program`."""
    data = data if isinstance(data, dict) else json.loads(data)
    if data["goal"]["pred"] != "timed_goal":
        return joint_program(program, data)
    given: dict[str, set] = {pred: set() for pred in RESERVATIONS + OWN}
    for fact in data["axioms"]:
        if fact["pred"] in given:
            given[fact["pred"]].add(tuple(fact["args"]))
    for pred, rows in data["extensions"].items():
        if pred in given:
            given[pred].update(tuple(row) for row in rows)
    timed = timed_program(program)
    return timed.with_facts({pred: (rows, timed.facts.get(pred, set())) for pred, rows in given.items()})


def certified_program(program: Program, data) -> Program:
    """The program the certificate `data` (a dict, already read by the checker) must embed when it was made in
    the team world `program`: the relaxation's, for a certificate that `team_possible` does not follow."""
    if data.get("goal", {}).get("pred") == GOAL:
        return relaxed_program(program)
    return program
