"""Errands (crl/planning/errands.py): the scalable planners, with no centralised fallback, make a
helper detour for another agent (open a door, walk over to tell a code). Every such plan replays
collision-free in the team simulator, every proof checks, the reservations match and the team
checker accepts the bundle; a helper's proof planned without its errand does not fit the others';
the makespan is never below the one an independent joint search finds; and the relaxed search
that diagnoses what an agent lacks finds, with nothing assumed, the length a plain breadth-first
search written here finds."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import pytest

import crl
from crl.api import team_proof_json
from crl.checker import check_team
from crl.engine import evaluate
from crl.errors import UsageError
from crl.planning.agents import plan_agents
from crl.planning.cbs import plans_match, plan_cbs
from crl.planning.errands import Relaxed
from crl.planning.prioritised import plan_prioritised, reservations_match, timed_program

from agentgen import world
from agents_reference import solve

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"
PLANNERS = {"prioritised": lambda p: plan_prioritised(p, fallback=0, cbs=False),
            "cbs": lambda p: plan_cbs(p)}


def _sound(plan) -> None:
    replay = plan.replay
    assert replay.collisions == [] and replay.invalid == [] and replay.unknown_messages == [] and replay.at_goals
    assert (replay.makespan, replay.sum_of_costs) == (plan.makespan, plan.sum_of_costs)
    assert (plans_match(plan) if plan.planner == "cbs" else reservations_match(plan, plan.order))
    for agent, proof in plan.proofs.items():
        result = crl.check(proof.to_json())
        assert result.valid, (agent, result.message)
    bundle = team_proof_json(plan)
    verdict = check_team(bundle["proofs"], bundle.get("order"))
    assert verdict.valid, verdict.message


@pytest.mark.parametrize("planner", sorted(PLANNERS))
@pytest.mark.parametrize("name, helpers, optimum", [("handover", {1}, (8, 13)), ("relay", {1}, (13, 24)),
                                                    ("relay3", {1, 2}, (6, 16))])
def test_worlds_that_need_a_helper_are_planned_with_errands_and_no_fallback(name, helpers, optimum, planner):
    program = crl.load(WORLDS / f"{name}.crl")
    plan = PLANNERS[planner](program)
    assert plan.solvable and plan.planner == planner and "errands: agent " in plan.explanation
    assert set(plan.errands) == helpers
    _sound(plan)
    assert plan.makespan >= optimum[0] and plan.sum_of_costs >= optimum[1]  # the centralised optimum (test_agents)
    named = [s for a in helpers for s in plan.timelines[a] if "errand: " in s.reason]
    assert len(named) == sum(len(e) for e in plan.errands.values())  # one step runs each errand


@pytest.mark.parametrize("planner", sorted(PLANNERS))
@pytest.mark.parametrize("name", ["handover", "relay", "relay3"])
def test_without_errands_the_scalable_planners_do_not_plan_them(name, planner):
    program = crl.load(WORLDS / f"{name}.crl")
    plan = plan_prioritised(program, fallback=0, cbs=False, errands=False) if planner == "prioritised" \
        else plan_cbs(program, errands=False)
    assert not plan.solvable


@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_six_agents_with_a_relay_and_a_handover(planner):
    program = crl.load(WORLDS / "large" / "errands6.crl")
    with pytest.raises(UsageError, match="at most 4 agents"):
        plan_agents(program)
    plan = PLANNERS[planner](program)
    assert plan.solvable and len(plan.proofs) == 6
    assert set(plan.errands) == {1, 3}
    _sound(plan)
    tells = [s.action for s in plan.timelines[1] if s.action.startswith("tell")]
    assert tells == ["tell 2 c"]
    assert any("door B opened by agent 3" in s.reason for s in plan.timelines[4])


def test_a_helper_planned_without_its_errand_does_not_fit_the_others():
    program = crl.load(WORLDS / "handover.crl")
    plan = plan_prioritised(program, fallback=0, cbs=False)
    assert plan.solvable and plan.order == [1, 2]
    assert not plan_prioritised(program, order=[1, 2], fallback=0, cbs=False).solvable  # no errands in one order
    bundle = team_proof_json(plan)
    from crl.planning.cbs import _Search

    search = _Search(program)
    bundle["proofs"][0] = search.plan(1, frozenset(), {}).proof.to_json()
    assert crl.check(bundle["proofs"][0]).valid
    verdict = check_team(bundle["proofs"], bundle.get("order"))
    assert not verdict.valid and "agent 2 (proof 2) assumes" in verdict.message  # what agent 1 no longer does


def test_the_errand_facts_only_constrain_the_helper():
    """Dropping errands_required from a helper's proof (so its goal needs nothing) is not a proof."""
    plan = plan_prioritised(crl.load(WORLDS / "relay.crl"), fallback=0, cbs=False)
    data = plan.proofs[1].to_json()
    required = [f for f in data["axioms"] if f["pred"] == "errands_required"]
    assert required and required[0]["args"][0] > 0
    required[0]["args"][0] = 0
    assert not crl.check(data).valid


def _bfs(w, agent: int) -> int | None:
    """Plain breadth-first search of one agent alone over (cell, keys, codes): doors need the key,
    code doors the code, no other agent anywhere."""
    grid = w.map.splitlines()
    cells = {(x, y): ch for y, row in enumerate(grid) for x, ch in enumerate(row) if ch != "#"}
    start = next(c for c, ch in cells.items() if ch == str(agent))
    goals = (w.goals or {}).get(agent) or {c for c, ch in cells.items() if ch == "G"}
    queue, seen = deque([(start, frozenset(), 0)]), {(start, frozenset())}
    while queue:
        cell, have, t = queue.popleft()
        if cell in goals:
            return t
        for d, (dx, dy) in (("right", (1, 0)), ("left", (-1, 0)), ("down", (0, 1)), ("up", (0, -1))):
            nxt = (cell[0] + dx, cell[1] + dy)
            if nxt not in cells or (*cell, d) in w.no_move:
                continue
            ch = cells[nxt]
            if ch.isupper() and ch != "G" and ch.lower() not in have:
                continue
            gained = have | {ch} if ch.islower() else have
            if (nxt, gained) not in seen:
                seen.add((nxt, gained))
                queue.append((nxt, gained, t + 1))
    return None


@pytest.mark.parametrize("seed", range(0, 60, 4))
def test_the_relaxed_search_assuming_nothing_is_a_plain_search(seed):
    w = world(seed)
    program = crl.parse(w.text, f"gen{seed}.crl")
    timed = timed_program(program)
    model = evaluate(timed.with_facts({"me": ({(1,)}, set()), "horizon": ({(0,)}, set())}))
    relaxed = Relaxed(program.world, model, w.codes)
    for agent in sorted(program.world.agents):
        goals = relaxed.goals.get(agent, set())
        path = relaxed.search((program.world.agents[agent], 0, 0, 0, 0), lambda c, m, k, e, a: c in goals,
                              0, 0, [], assume=False)
        assert (None if path is None else len(path) - 1) == _bfs(w, agent)


def test_on_generated_worlds_errands_never_break_a_plan():
    """On some generated rooms the prioritised planner, with errands and no fallback, plans only what the
    independent joint search solves, and each plan it finds is sound."""
    for seed in (75, 132, 0, 30, 60):  # 75 and 132 need errands
        w = world(seed)
        answer = solve(w.map, w.goals, w.codes, (), w.no_move)
        plan = plan_prioritised(crl.parse(w.text, f"gen{seed}.crl"), fallback=0, cbs=False)
        assert not plan.solvable or answer.solvable
        if plan.solvable:
            _sound(plan)
            assert plan.makespan >= answer.makespan


@pytest.mark.parametrize("seed", range(2, 150, 15))
def test_generated_relays_are_planned_exactly_when_the_independent_search_plans_them(seed):
    """Relays (tests/agentgen.py): two regions a window joins, the terminal on one side and the code door on
    the other. With errands and no fallback, both scalable planners plan each one the joint search solves."""
    w = world(seed)
    assert w.kind == "relay"
    answer = solve(w.map, w.goals, w.codes, (), w.no_move)
    for planner in sorted(PLANNERS):
        plan = PLANNERS[planner](crl.parse(w.text, f"gen{seed}.crl"))
        assert plan.solvable == answer.solvable, (planner, plan.explanation)
        if plan.solvable:
            _sound(plan)
            assert plan.makespan >= answer.makespan


@pytest.mark.parametrize("bit, reaches", [(1, False), (3, False), (0, False)])
def test_an_errand_fact_can_never_give_a_code(bit, reaches):
    """A proof states its own errand facts, so the rules must not let one set a key or code bit: an
    errand on agent 2's start whose bit is code c's (1), overlaps it (3) or is no bit (0) never takes
    agent 2 through code door C; without the guard in crl/grid/timed.crl bit 1 would."""
    text = (WORLDS / "relay.crl").read_text()
    assert crl.parse(text, "relay.crl").world.key_bits() == {"c": 1}
    given = "me(2). horizon(20). claimed_mask(0). settle(8, 4, 0). errands_required(0).\n"
    given += "".join(f"open_mask({t}, 0).\n" for t in range(21))
    program = crl.parse(text + given + f"errand(1, 4, 0, 0, 0, {bit}).\n", "relay.crl")
    model = evaluate(timed_program(program))
    assert bool(model.relation("timed_goal").facts) is reaches
    # The same search with a true errand bit (above every key and code bit) runs the errand.
    program = crl.parse(text + given + "errand(1, 4, 0, 0, 0, 2).\n", "relay.crl")
    states = evaluate(timed_program(program)).relation("at_t").facts
    assert any(k == 2 for (_, x, y, _, k) in states if (x, y) == (1, 4))
