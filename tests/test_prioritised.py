"""The prioritised planner: always collision-free and checked, never better than the optimum,
and its proofs assume of each agent exactly what the agents planned before it do."""

from __future__ import annotations

from pathlib import Path

import pytest

import crl
from crl.planning import prioritised
from crl.planning.cbs import plans_match
from crl.planning.prioritised import plan_prioritised, reservations_match

from agentgen import crowd, world
from agents_reference import solve

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"


def _sound(plan) -> None:
    replay = plan.replay
    assert replay.collisions == [] and replay.invalid == [] and replay.unknown_messages == [] and replay.at_goals
    assert (replay.makespan, replay.sum_of_costs) == (plan.makespan, plan.sum_of_costs)
    if plan.planner == "centralised":  # the fallback for small teams: one joint proof
        assert crl.check(plan.proof.to_json(), plan.program).valid
        return
    assert (plans_match(plan) if plan.planner == "cbs" else reservations_match(plan, plan.order))
    for agent, proof in plan.proofs.items():
        result = crl.check(proof.to_json())
        assert result.valid, (agent, result.message)


@pytest.mark.parametrize("seed", range(0, 150, 2))
def test_on_generated_worlds_plans_are_sound_and_no_shorter_than_the_optimum(seed):
    w = world(seed)
    plan = plan_prioritised(crl.parse(w.text, f"gen{seed}.crl"), fallback=0, cbs=False)
    answer = solve(w.map, w.goals, w.codes, (), w.no_move)
    if plan.solvable:
        _sound(plan)
        assert answer.solvable and plan.makespan >= answer.makespan
    else:
        assert "prioritised planning" in plan.explanation


@pytest.mark.parametrize("seed", range(1, 150, 4))
def test_with_the_fallback_it_solves_what_the_optimum_solves(seed):
    w = world(seed)
    plan = plan_prioritised(crl.parse(w.text, f"gen{seed}.crl"))
    answer = solve(w.map, w.goals, w.codes, (), w.no_move)
    assert plan.solvable == answer.solvable
    if plan.solvable:
        _sound(plan)
        assert plan.makespan >= answer.makespan


@pytest.mark.parametrize("seed, size, agents, keys", [(1, 8, 5, 1), (2, 10, 7, 2), (3, 12, 9, 2), (4, 16, 9, 3)])
def test_crowds_replay_without_collisions_and_every_proof_checks(seed, size, agents, keys):
    plan = plan_prioritised(crl.parse(crowd(seed, size, agents, keys).text, "crowd.crl"))
    assert plan.solvable
    _sound(plan)


def test_it_finds_plans_on_most_generated_worlds_the_optimum_solves():
    found = solvable = 0
    for seed in range(0, 150, 5):
        w = world(seed)
        if solve(w.map, w.goals, w.codes, (), w.no_move).solvable:
            solvable += 1
            found += plan_prioritised(crl.parse(w.text, "w.crl")).solvable
    assert solvable and found / solvable >= 0.6


def test_proofs_planned_in_one_order_do_not_match_another():
    plan = plan_prioritised(crl.parse(crowd(1, 8, 5, 1).text, "crowd.crl"))
    assert plan.solvable and reservations_match(plan, plan.order)
    assert not reservations_match(plan, plan.order[::-1])


def test_a_corridor_defeats_every_order_and_says_so():
    plan = plan_prioritised(crl.load(WORLDS / "corridor.crl"), fallback=0, cbs=False)
    assert not plan.solvable and "tried 2 orders" in plan.explanation
    assert crl.planning.agents.plan_agents(crl.load(WORLDS / "corridor.crl")).solvable


@pytest.mark.parametrize("name, planner", [("corridor", "cbs"), ("three", "cbs"), ("handover", "prioritised"),
                                           ("relay", "prioritised"), ("relay3", "prioritised")])
def test_small_teams_no_order_plans_go_to_errands_then_conflict_based_search(name, planner):
    plan = plan_prioritised(crl.load(WORLDS / f"{name}.crl"))
    assert plan.solvable and plan.planner == planner
    assert ("conflict-based search instead" if planner == "cbs" else "planned with errands") in plan.explanation
    _sound(plan)


@pytest.mark.parametrize("name", ["handover", "relay", "relay3"])
def test_without_errands_small_teams_that_need_a_helper_go_to_the_centralised_planner(name):
    plan = plan_prioritised(crl.load(WORLDS / f"{name}.crl"), errands=False)
    assert plan.solvable and plan.planner == "centralised" and "centralised planner instead" in plan.explanation
    _sound(plan)


def test_unsolvable_stays_unsolvable_with_the_fallback():
    plan = plan_prioritised(crl.load(WORLDS / "unsolvable.crl"))
    assert not plan.solvable and "never knows code" in plan.explanation


def test_a_tell_through_glass_is_planned_agent_by_agent():
    plan = plan_prioritised(crl.load(WORLDS / "glass.crl"), fallback=0)
    assert plan.solvable and plan.planner == "prioritised" and plan.order == [1, 2]
    _sound(plan)
    tells = [s for s in plan.timelines[1] if s.action.startswith("tell")]
    assert [(s.time, s.action) for s in tells] == [(5, "tell 2 c")]
    assert "received from agent 1 at t=5 (who read it at t=1)" in plan.timelines[2][5].reason
    hear = [f for f in plan.proofs[2].to_json()["axioms"] if f["pred"] == "hear"]
    assert [f["args"] for f in hear] == [[5, 5, 2, 1, 1]]  # step 5, to (5,2), code bit 1, from agent 1


def forged_hear(self, horizon):
    """A forged `_Reservations._hear`: every agent's last knowledge at every time, moving or not."""
    out = set()
    for sender, cells in self.cells.items():
        for t in range(horizon):
            x, y = cells[min(t, len(cells) - 1)]
            out.update((t + 1, x + dx, y + dy, self.known[sender][-1], sender)
                       for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0)) if self.known[sender][-1])
    return out


def test_a_tell_moved_before_the_sender_knew_the_code_does_not_match(monkeypatch):
    honest = plan_prioritised(crl.load(WORLDS / "glass.crl"), fallback=0, cbs=False)
    monkeypatch.setattr(prioritised._Reservations, "_hear", forged_hear)
    forged = plan_prioritised(crl.load(WORLDS / "glass.crl"), fallback=0, cbs=False)
    monkeypatch.undo()
    assert forged.solvable and forged.makespan < honest.makespan
    told = [s for s in forged.timelines[1] if s.action.startswith("tell")]
    assert told and told[0].time <= 1  # before agent 1 read the code at t=1
    for proof in forged.proofs.values():  # each proof checks on its own: its hear fact is an axiom
        assert crl.check(proof.to_json()).valid
    assert not reservations_match(forged, forged.order)
    replay = forged.replay
    assert replay.unknown_messages or replay.invalid or replay.collisions or not replay.at_goals
