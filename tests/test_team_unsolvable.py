"""Unsolvable teams of any size (docs/agents.md, "Unsolvable teams"): the relaxation of crl/grid/relaxed.crl says
which agents could never reach a goal, and its certificate that `team_possible` does not follow checks.

The relaxation is compared with a plain fixpoint written here (`_stuck`), and its one claim, that a team it calls
impossible has no joint plan, with the independent joint-state search of tests/agents_reference.py on generated
worlds; a plan the planners find is never called impossible. Forged certificates (a model with a state left out,
the goal listed, rules or facts that are not the world's) are rejected, alone or against the world."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

import crl
from crl import cli
from crl.api import check_certificate
from crl.planning.agents import agents_items
from crl.planning.prioritised import plan_prioritised
from crl.planning.team_relaxed import GOAL, relax, relaxed_items, relaxed_program, team_rules
from crl.proof.certify import not_derivable

from agentgen import crowd, world
from agents_reference import solve

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"
MOVES = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}


def _stuck(text: str, goals, codes, no_move=(), blocked=(), starts=None) -> list[int]:
    """Plainly: the agents that cannot reach a goal when each agent walks the map alone, a door opens once an
    agent that reached its key can step onto it, a code door lets through an agent that read the code on a
    terminal or was told it by an agent on a neighbouring cell, everything repeated until nothing changes."""
    rows = [r for r in text.split("\n") if r]
    cell = {(x, y): c for y, row in enumerate(rows) for x, c in enumerate(row) if c != "#"}
    starts = dict(starts or {}) | {int(c): xy for xy, c in cell.items() if c.isdigit()}
    everywhere = {xy for xy, c in cell.items() if c == "G"}
    targets = {a: set(goals[a]) if goals and a in goals else everywhere for a in starts}
    reach = {a: {xy} for a, xy in starts.items()}
    opened, known = set(), {a: set() for a in starts}

    def moves(xy):
        for name, (dx, dy) in MOVES.items():
            to = (xy[0] + dx, xy[1] + dy)
            if to in cell and to not in blocked and (*xy, name) not in no_move:
                yield to

    changed = True
    while changed:
        changed = False
        for a in starts:
            frontier = list(reach[a])
            while frontier:
                for to in moves(frontier.pop()):
                    letter = cell[to]
                    if to in reach[a] or letter.isupper() and letter != "G" and \
                            (letter.lower() not in known[a] if letter.lower() in codes else letter not in opened):
                        continue
                    reach[a].add(to)
                    frontier.append(to)
                    changed = True
            new = {cell[xy] for xy in reach[a] if cell[xy] in codes} - known[a]
            known[a] |= new
            changed |= bool(new)
        for door in {c for c in cell.values() if c.isupper() and c != "G" and c.lower() not in codes} - opened:
            if any(cell[xy] == door.lower() for a in starts for xy in reach[a]
                   if any(cell[to] == door for here in reach[a] for to in moves(here))):
                opened.add(door)
                changed = True
        for s in starts:
            for here in reach[s]:
                for dx, dy in MOVES.values():
                    near = (here[0] + dx, here[1] + dy)
                    for r in starts:
                        if near in reach[r] and known[s] - known[r]:
                            known[r] |= known[s]
                            changed = True
    return sorted(a for a in starts if not reach[a] & targets[a])


def _program(name: str):
    return crl.load(WORLDS / f"{name}.crl")


def test_the_generated_rules_are_made_of_integers_only():
    assert team_rules(3, 5) == "relax_mask(5).\nteam_possible :- could_finish(1), could_finish(2), could_finish(3).\n"
    for bad in ((0, 1), (2, -1), ("1", 1), (True, 1)):
        with pytest.raises(crl.CrlError):
            team_rules(*bad)


def test_on_generated_worlds_the_relaxation_is_the_plain_one_and_never_calls_a_solvable_team_impossible():
    impossible = unsolvable = 0
    for seed in range(75):
        w = world(seed)
        program = crl.parse(w.text, f"gen{seed}.crl")
        relaxed = relax(program)
        assert relaxed.stuck == _stuck(w.map, w.goals, w.codes, w.no_move), seed
        answer = solve(w.map, w.goals, w.codes, (), w.no_move)
        unsolvable += not answer.solvable
        if answer.solvable:
            assert relaxed.possible, seed
        if not relaxed.possible:
            impossible += 1
            assert not answer.solvable, seed
            assert crl.check(relaxed.certificate).valid
            assert check_certificate(relaxed.certificate, program).valid
    assert impossible >= 8 and unsolvable > impossible  # corridors too narrow to pass are beyond it


def test_on_a_crowd_a_planned_team_is_possible_and_one_with_a_walled_goal_is_certified():
    agents = 6
    w = crowd(4, 10, agents, 1, codes=1)
    program = crl.parse(w.text, "crowd.crl")
    relaxed = relax(program)
    assert relaxed.stuck == _stuck(w.map, w.goals, w.codes, w.no_move, starts=w.starts)
    plan = plan_prioritised(program, fallback=0, cbs=False)
    if plan.solvable:
        assert relaxed.possible
    (x, y), = w.goals[agents]
    walls = {(x + dx, y + dy) for dx, dy in MOVES.values()}
    text = w.text + "".join(f"blocked({a}, {b}).\n" for a, b in sorted(walls))
    walled = crl.parse(text, "walled.crl")
    assert _stuck(w.map, w.goals, w.codes, w.no_move, walls, w.starts) == relax(walled).stuck == [agents]
    plan = plan_prioritised(walled, order=list(range(1, agents + 1)), fallback=0, cbs=False)
    assert not plan.solvable and plan.certificate is not None and plan.explanation.startswith("unsolvable: agent")
    assert check_certificate(plan.certificate, walled).valid


@pytest.mark.parametrize("name,planners,stuck", [("unsolvable", ("central", "prioritised", "cbs"), 2),
                                                 ("large/unsolvable6", ("prioritised", "cbs"), 6)])
def test_the_shipped_unsolvable_worlds_are_certified_by_every_planner(name, planners, stuck, tmp_path, capsys):
    path = WORLDS / f"{name}.crl"
    for planner in planners:
        cert = tmp_path / f"{planner}.json"
        assert cli.main(["plan", str(path), "--planner", planner, "--certify", str(cert)]) == 1
        out = capsys.readouterr().out
        assert f"unsolvable: agent {stuck} cannot reach any of its goals" in out
        assert cli.main(["check", str(cert), "--program", str(path)]) == 0
        assert capsys.readouterr().out.startswith(f"valid: not derivable: {GOAL}:")
        assert cli.main(["check", str(cert), "--program", str(WORLDS / "relay.crl")]) == 1
        assert capsys.readouterr().out.startswith("invalid: the certificate's")
    assert cli.main(["plan", str(path), "--planner", planners[-1], "--format", "json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["solvable"] is False and data["certificate"]["kind"] == "not-derivable"
    assert crl.check(data["certificate"]).valid


def test_the_two_agent_unsolvable_world_has_no_plan_in_the_reference_either():
    text = (WORLDS / "unsolvable.crl").read_text()
    grid = text[text.index("grid {\n") + 7:text.index("}")]
    answer = solve(grid, {1: {(4, 1)}, 2: {(8, 4)}}, {"c"})
    assert not answer.solvable
    assert _stuck(grid, {1: {(4, 1)}, 2: {(8, 4)}}, {"c"}) == [2]


def test_a_solvable_team_gets_no_certificate(tmp_path, capsys):
    cert = tmp_path / "cert.json"
    assert cli.main(["plan", str(WORLDS / "corridor.crl"), "--certify", str(cert)]) == 0
    assert not cert.exists() and "no certificate written" in capsys.readouterr().err
    assert relax(_program("relay")).possible and relax(_program("handover")).possible


@pytest.fixture(scope="module")
def certified():
    program = _program("unsolvable")
    return program, relax(program).certificate


def _verdicts(data: dict, program) -> tuple[bool, bool, str]:
    alone = crl.check(data)
    against = check_certificate(data, program)
    return alone.valid, against.valid, against.message


def test_a_state_left_out_of_the_model_or_the_goal_listed_is_rejected(certified):
    program, cert = certified
    assert _verdicts(cert, program)[:2] == (True, True)
    left_out = copy.deepcopy(cert)
    left_out["model"]["can_be"] = left_out["model"]["can_be"][1:]
    assert _verdicts(left_out, program)[:2] == (False, False)
    listed = copy.deepcopy(cert)
    listed["model"][GOAL] = [[]]
    assert _verdicts(listed, program)[:2] == (False, False)
    told = copy.deepcopy(cert)
    told["model"]["could_know"] = [row for row in told["model"]["could_know"] if row[0] != 1]
    assert not crl.check(told).valid  # agent 1 reads the code: the model is not closed without it


def test_a_certificate_whose_rules_cannot_open_doors_is_rejected_against_the_world():
    program = _program("handover")  # agent 1 opens door A for agent 2
    items = [item for item in relaxed_items() if not str(item).startswith("openable(")]
    assert len(items) == len(relaxed_items()) - 1
    forged_program = relaxed_program(program)
    from crl.errors import Source
    from crl.program import build
    from crl.syntax.parse import parse_text

    text = team_rules(len(program.world.agents), 1)
    forged_program = build(list(program.items) + list(agents_items()) + items +
                           list(parse_text(text, Source("<relaxed team>", text)).items), program.source)
    forged = not_derivable(forged_program, GOAL)
    alone, against, message = _verdicts(forged, program)
    assert alone and not against
    assert "is not in the certificate's program" in message or "is not in the given program" in message


def test_a_certificate_of_a_world_with_one_more_wall_is_rejected_against_the_world():
    text = (WORLDS / "relay.crl").read_text()
    forged = relax(crl.parse(text + "blocked(4, 2).\n", "relay.crl"))
    assert not forged.possible  # agent 1 no longer reaches the terminal
    alone, against, message = _verdicts(forged.certificate, _program("relay"))
    assert alone and not against and "blocked" in message


def test_an_edited_rule_breaks_the_digest(certified):
    program, cert = certified
    edited = copy.deepcopy(cert)
    rule = next(r for r in edited["program"]["rules"] if r["head"]["pred"] == "could_finish")
    rule["head"]["pred"] = "could_finish_not"
    alone, against, message = _verdicts(edited, program)
    assert not alone and not against and "digest" in message
