"""`crl plan` and `crl compare` on worlds with agents."""

from __future__ import annotations

import json
from pathlib import Path

from crl import cli

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"


def test_plan_prints_one_timeline_per_agent_and_the_totals(capsys):
    assert cli.main(["plan", str(WORLDS / "relay.crl")]) == 0
    out = capsys.readouterr().out
    assert "agent 1 (cost 11):" in out and "agent 2 (cost 13):" in out
    assert "t=9 agent 1: tell 2 c at (4,3)" in out
    assert "makespan 13, sum of costs 24" in out and "0 collisions, 0 invalid actions" in out


def test_plan_json_and_its_proof_check(capsys, tmp_path):
    proof = tmp_path / "proof.json"
    assert cli.main(["plan", str(WORLDS / "handover.crl"), "--format", "json", "-o", str(proof)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["makespan"], data["sum_of_costs"], data["collisions"]) == (8, 13, 0)
    assert [s["action"] for s in data["timelines"]["1"]][:3] == ["right", "right", "right"]
    assert cli.main(["check", str(proof)]) == 0
    assert capsys.readouterr().out.startswith("valid: team_goal(13)")


def test_plan_without_a_joint_plan_exits_1_with_the_reason(capsys):
    assert cli.main(["plan", str(WORLDS / "unsolvable.crl")]) == 1
    assert "agent 2 never knows code c" in capsys.readouterr().out


def test_single_agent_options_are_refused(capsys, tmp_path):
    assert cli.main(["plan", str(WORLDS / "corridor.crl"), "--svg", str(tmp_path / "p.svg")]) == 2
    assert "--via and --svg are for a world with one agent" in capsys.readouterr().err


def test_compare_sets_the_planner_against_q_learners(capsys):
    assert cli.main(["compare", str(WORLDS / "corridor.crl"), "--episodes", "5", "--seeds", "2",
                     "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["makespan"] == 6 and [run["episodes"] for run in data["runs"]] == [5, 5]


def test_a_team_proof_checks_against_its_world_and_no_other(capsys, tmp_path):
    proof = tmp_path / "proof.json"
    assert cli.main(["plan", str(WORLDS / "relay.crl"), "-o", str(proof)]) == 0
    capsys.readouterr()
    assert cli.main(["check", str(proof), "--program", str(WORLDS / "relay.crl")]) == 0
    assert capsys.readouterr().out.startswith("valid: team_goal(24)")
    assert cli.main(["check", str(proof), "--program", str(WORLDS / "corridor.crl")]) == 1
    assert "is not a fact of the given program" in capsys.readouterr().out


def test_a_team_too_big_for_the_centralised_planner_gets_the_prioritised_one(capsys, tmp_path):
    """Without --planner, six agents go to the prioritised planner (the centralised one takes at
    most 4, and says so when asked for by name); its team bundle checks against the world."""
    world, proof = WORLDS / "large" / "errands6.crl", tmp_path / "team.json"
    assert cli.main(["plan", str(world), "--format", "json", "-o", str(proof)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["planner"] == "prioritised" and data["collisions"] == 0
    assert cli.main(["check", str(proof), "--program", str(world)]) == 0
    assert cli.main(["plan", str(world), "--planner", "central"]) == 2
    assert "at most 4 agents" in capsys.readouterr().err
