"""The multi-agent baseline: independent Q-learners in the team simulator."""

from __future__ import annotations

import crl
from crl.planning.agents import plan_agents
from crl.planning.qlearning import QConfig
from crl.planning.team_qlearning import compare_team, render_team_table, team_to_json, train_team

EASY = "grid {\n######\n#1..G#\n#2..G#\n######\n}\ngoal_of(1, 4, 1).\ngoal_of(2, 4, 2).\n"
CROSSING = "grid {\n#####\n#1.2#\n##.##\n#####\n}\ngoal_of(1, 3, 1).\ngoal_of(2, 1, 1).\n"


def test_learners_find_the_optimal_joint_policy_on_an_easy_world():
    plan = plan_agents(crl.parse(EASY, "easy.crl"))
    run = train_team(plan.simulator, QConfig(episodes=1000, seed=1), optimal_makespan=plan.makespan)
    assert run.stable_episode is not None and run.final_makespan == plan.makespan == 3


def test_a_run_is_a_function_of_its_seed():
    plan = plan_agents(crl.parse(CROSSING, "crossing.crl"))
    runs = [train_team(plan.simulator, QConfig(episodes=40, seed=s), optimal_makespan=plan.makespan)
            for s in (3, 3, 4)]
    assert runs[0] == runs[1] and runs[0] != runs[2]


def test_learners_collide_and_err_where_the_planner_does_neither():
    plan = plan_agents(crl.parse(CROSSING, "crossing.crl"))
    comparison = compare_team(plan, QConfig(episodes=30), seeds=range(2), label="crossing")
    assert plan.replay.collisions == [] and plan.replay.invalid == []
    assert all(run.total_collisions > 0 and run.total_invalid > 0 for run in comparison.runs)
    table = render_team_table(comparison)
    assert "collisions" in table and f"{plan.makespan}" in table
    data = team_to_json(comparison)
    assert [run["collisions"] for run in data["runs"]] == [run.total_collisions for run in comparison.runs]
