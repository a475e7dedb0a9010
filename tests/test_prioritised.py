"""The prioritised planner: always collision-free and checked, never better than the optimum,
and its proofs assume of each agent exactly what the agents planned before it do."""

from __future__ import annotations

from pathlib import Path

import pytest

import crl
from crl.planning.prioritised import plan_prioritised, reservations_match

from agentgen import crowd, world
from agents_reference import solve

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"


def _sound(plan) -> None:
    replay = plan.replay
    assert replay.collisions == [] and replay.invalid == [] and replay.at_goals
    assert (replay.makespan, replay.sum_of_costs) == (plan.makespan, plan.sum_of_costs)
    assert reservations_match(plan, plan.order)
    for agent, proof in plan.proofs.items():
        result = crl.check(proof.to_json())
        assert result.valid, (agent, result.message)


@pytest.mark.parametrize("seed", range(0, 150, 2))
def test_on_generated_worlds_plans_are_sound_and_no_shorter_than_the_optimum(seed):
    w = world(seed)
    plan = plan_prioritised(crl.parse(w.text, f"gen{seed}.crl"))
    answer = solve(w.map, w.goals, w.codes, (), w.no_move)
    if plan.solvable:
        _sound(plan)
        assert answer.solvable and plan.makespan >= answer.makespan
    else:
        assert "prioritised planning" in plan.explanation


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
    plan = plan_prioritised(crl.load(WORLDS / "corridor.crl"))
    assert not plan.solvable and "tried 2 orders" in plan.explanation
    assert crl.planning.agents.plan_agents(crl.load(WORLDS / "corridor.crl")).solvable
