"""Conflict-based search: its plans replay collision-free in the simulator and check, its sum of
costs on worlds without keys, doors or codes is the least one an independent search finds, and
a plan whose proofs do not assume each other's paths is rejected."""

from __future__ import annotations

import heapq
import itertools
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

import crl
from crl.planning.agents import plan_agents
from crl.planning.cbs import _Search, plan_cbs, plans_match
from crl.planning.prioritised import plan_prioritised

from agentgen import crowd, world
from agents_reference import Team, solve

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"


def least_sum_of_costs(text: str, goals, codes=(), no_move=()) -> int | None:
    """The least sum of costs of any joint plan (of any makespan), by uniform-cost search over joint
    states with a done flag per agent (done: on its goal for good; a step costs one per agent not
    done), over the reference's own successors. None: no plan."""
    team = Team(text, goals, set(codes), set(), set(no_move))
    start, n = team.start(), len(team.agents)

    def on_goal(state, i):
        return state[0][i] in team.goals[team.agents[i]]

    tie = itertools.count()
    best: dict = {}
    queue: list = []
    for flags in itertools.product((0, 1), repeat=n):
        if all(not f or on_goal(start, i) for i, f in enumerate(flags)):
            best[(start, flags)] = 0
            queue.append((0, next(tie), start, flags))
    while queue:
        cost, _, state, flags = heapq.heappop(queue)
        if best[(state, flags)] < cost:
            continue
        if all(flags):
            return cost
        for teller, succ in team.successors(state):
            if any(f and succ[0][i] != state[0][i] for i, f in enumerate(flags)) or (teller is not None
                                                                                   and flags[teller]):
                continue  # a done agent stays and does not tell
            options = [(1,) if f else ((0, 1) if on_goal(succ, i) else (0,)) for i, f in enumerate(flags)]
            for new in itertools.product(*options):
                key = (succ, new)
                if cost + flags.count(0) < best.get(key, cost + flags.count(0) + 1):
                    best[key] = cost + flags.count(0)
                    heapq.heappush(queue, (cost + flags.count(0), next(tie), succ, new))
    return None


def _plain(w) -> bool:
    """No keys, doors, terminals or code doors: plain multi-agent path finding."""
    return not any(c.isalpha() and c != "G" for c in w.map)


def _sound(plan) -> None:
    replay = plan.replay
    assert replay.collisions == [] and replay.invalid == [] and replay.unknown_messages == [] and replay.at_goals
    assert (replay.makespan, replay.sum_of_costs) == (plan.makespan, plan.sum_of_costs)
    assert plans_match(plan)
    for agent, proof in plan.proofs.items():
        result = crl.check(proof.to_json())
        assert result.valid, (agent, result.message)


# Unsolvable plain worlds are left out: conflict-based search cannot tell that there is no plan
# and only gives up at its limits (the centralised planner says so instead).
# (Only plain worlds are solved here, at collection: every test process collects this list.)
SEEDS = [s for s in range(0, 150, 3) if not _plain(world(s)) or solve(world(s).map, world(s).goals, world(s).codes,
                                                                     (), world(s).no_move).solvable]


@pytest.mark.parametrize("seed", SEEDS)
def test_on_generated_worlds_plans_are_sound_and_optimal_without_keys(seed):
    w = world(seed)
    plan = plan_cbs(crl.parse(w.text, f"gen{seed}.crl"), max_nodes=100, seconds=5)
    answer = solve(w.map, w.goals, w.codes, (), w.no_move)
    if not plan.solvable:
        assert "conflict-based search found no plan" in plan.explanation
        return
    _sound(plan)
    assert answer.solvable and plan.makespan >= answer.makespan
    least = least_sum_of_costs(w.map, w.goals, w.codes, w.no_move)
    assert plan.sum_of_costs >= least
    if _plain(w):
        assert plan.sum_of_costs == least


def test_the_independent_least_sum_of_costs_is_at_most_the_centralised_one():
    for seed in range(0, 30, 3):
        w = world(seed)
        answer = solve(w.map, w.goals, w.codes, (), w.no_move)
        least = least_sum_of_costs(w.map, w.goals, w.codes, w.no_move)
        assert (least is None) == (not answer.solvable)
        if answer.solvable:
            assert least <= answer.sum_of_costs


@pytest.mark.parametrize("name, makespan, cost", [("corridor", 6, 11), ("three", 9, 21)])
def test_shipped_worlds_where_an_agent_waits_for_another_are_solved_optimally(name, makespan, cost):
    plan = plan_cbs(crl.load(WORLDS / f"{name}.crl"))
    assert plan.solvable and plan.planner == "cbs"
    _sound(plan)
    assert (plan.makespan, plan.sum_of_costs) == (makespan, cost)
    assert plan.sum_of_costs == plan_agents(crl.load(WORLDS / f"{name}.crl")).sum_of_costs


@pytest.mark.parametrize("name", ["handover", "relay", "relay3", "unsolvable"])
def test_without_errands_a_world_that_needs_a_detour_for_another_is_not_planned_and_says_why(name):
    plan = plan_cbs(crl.load(WORLDS / f"{name}.crl"), errands=False)
    assert not plan.solvable and "finds no way to its goal even alone" in plan.explanation


@pytest.mark.parametrize("name", ["handover", "relay", "relay3"])
def test_with_errands_a_world_that_needs_a_detour_for_another_is_planned(name):
    plan = plan_cbs(crl.load(WORLDS / f"{name}.crl"))
    assert plan.solvable and plan.explanation.startswith("errands: agent ")
    _sound(plan)


def test_with_errands_an_unsolvable_world_stays_unsolved_and_says_why():
    plan = plan_cbs(crl.load(WORLDS / "unsolvable.crl"))
    assert not plan.solvable and "nor with errands of the others for it" in plan.explanation


def test_the_prioritised_planner_hands_a_corridor_to_conflict_based_search():
    plan = plan_prioritised(crl.load(WORLDS / "corridor.crl"), fallback=0)
    assert plan.solvable and plan.planner == "cbs" and "tried 2 orders" in plan.explanation
    _sound(plan)


def test_a_key_both_agents_pick_up_is_branched_on():
    text = "grid {\n#######\n#1.a..#\n#2...A#\n#######\n}\ngoal_of(1, 5, 1).\ngoal_of(2, 5, 2).\n"
    plan = plan_cbs(crl.parse(text, "key.crl"))
    assert plan.solvable and "0 key conflicts" not in plan.explanation
    _sound(plan)
    holders = [a for a, steps in plan.timelines.items() if any("picks up key a" in s.reason for s in steps)]
    assert holders == [2]


def test_plans_that_ignore_each_other_check_one_by_one_but_are_rejected():
    program = crl.load(WORLDS / "corridor.crl")
    honest = plan_cbs(program)
    search = _Search(program)
    alone = {a: search.plan(a, frozenset(), {}).proof for a in (1, 2)}
    for proof in alone.values():  # each agent's shortest way, planned as if alone: each proof checks
        assert crl.check(proof.to_json()).valid
    forged = honest
    forged.proofs = alone
    assert not plans_match(forged)
    replay = forged.simulator.replay({a: _moves(p) for a, p in alone.items()})
    assert replay.collisions


def test_a_tampered_proof_is_rejected():
    plan = plan_cbs(crl.load(WORLDS / "corridor.crl"))
    data = plan.proofs[1].to_json()
    step = next(node["fact"] for node in data["nodes"]
                if node["fact"]["pred"] == "at_t" and node["fact"]["args"][0] == 2)
    step["args"][1] += 1  # agent 1 one cell further on at t=2 than its step allows
    assert not crl.check(data).valid


def _moves(proof) -> list[str]:
    from crl.grid import DIRECTIONS
    from crl.planning.prioritised import _read

    cells = _read(proof)[0]
    return [DIRECTIONS.get((b[0] - a[0], b[1] - a[1]), "wait") for a, b in zip(cells, cells[1:])]


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 10_000), size=st.integers(6, 9), agents=st.integers(2, 10), keys=st.integers(0, 2))
def test_generated_crowds_replay_without_collisions_and_check(seed, size, agents, keys):
    agents = min(agents, (size * size) // 6)
    plan = plan_cbs(crl.parse(crowd(seed, size, agents, keys).text, "crowd.crl"), max_nodes=40, seconds=20)
    if plan.solvable:
        assert len(plan.proofs) == agents
        _sound(plan)
    else:
        assert "conflict-based search found no plan" in plan.explanation


def test_crl_plan_with_planner_cbs_writes_one_proof_per_agent_that_crl_check_checks(capsys, tmp_path):
    from crl import cli

    proof = tmp_path / "proofs.json"
    assert cli.main(["plan", str(WORLDS / "corridor.crl"), "--planner", "cbs", "-o", str(proof)]) == 0
    assert "makespan 6, sum of costs 11" in capsys.readouterr().out
    assert cli.main(["check", str(proof)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("proof 1 of 3: valid: timed_goal(") and "proof 2 of 3: valid" in out
    assert "proof 3 of 3: valid: team of 2 agents" in out  # the proofs fit together (tests/test_team_bundle.py)
    assert cli.main(["plan", str(WORLDS / "unsolvable.crl"), "--planner", "cbs"]) == 1
    assert "finds no way to its goal even alone" in capsys.readouterr().out
    assert cli.main(["plan", str(WORLDS / "handover.crl"), "--planner", "cbs"]) == 0
    assert "t=4 agent 1: wait at (4,1): errand: opens door A for agent 2" in capsys.readouterr().out
    assert cli.main(["plan", str(WORLDS / "handover.crl"), "--planner", "prioritised"]) == 0
    assert cli.main(["plan", str(WORLDS.parent / "maze.crl"), "--planner", "cbs"]) == 2
