"""Joint plans of several agents: the centralised planner against an independent solver, the
team simulator, the checker on honest and forged proofs, and the map errors of agents."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import crl
from crl.errors import WorldError
from crl.grid import facts
from crl.grid.team import TeamSimulator
from crl.planning.agents import agent_goals, agents_items, joint_rules, plan_agents, pruning_facts, team_program
from crl.program import build
from crl.proof import extract
from crl.proof.extract import instantiate
from crl.proof.encode import digest, program_json
from crl.syntax.parse import parse_text

from agentgen import KINDS, world
from agents_reference import solve

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"
SEEDS = range(150)


def _agreed(plan, answer) -> None:
    assert plan.solvable == answer.solvable
    if not answer.solvable:
        assert plan.explanation.startswith("no joint plan")
        return
    assert (plan.makespan, plan.sum_of_costs) == (answer.makespan, answer.sum_of_costs)
    replay = plan.replay
    assert replay.collisions == [] and replay.invalid == [] and replay.at_goals
    assert (replay.makespan, replay.sum_of_costs) == (plan.makespan, plan.sum_of_costs)
    assert sum(plan.costs.values()) == plan.sum_of_costs
    result = crl.check(plan.proof.to_json())
    assert result.valid, result.message


@pytest.mark.parametrize("seed", SEEDS)
def test_generated_worlds_match_an_independent_joint_search(seed):
    w = world(seed)
    plan = plan_agents(crl.parse(w.text, f"gen{seed}.crl"))
    _agreed(plan, solve(w.map, w.goals, w.codes, (), w.no_move))


def test_the_generated_worlds_cover_every_kind_solvable_and_not():
    worlds = [world(seed) for seed in SEEDS]
    seen = {(w.kind, solve(w.map, w.goals, w.codes, (), w.no_move).solvable) for w in worlds}
    assert seen == {(kind, solvable) for kind in KINDS for solvable in (True, False)}
    maps = [w.map for w in worlds]
    assert any("3" in m for m in maps) and any("C" in m for m in maps) and any("A" in m for m in maps)


def _reference_inputs(text: str):
    """Goals, codes and forbidden moves of a shipped world, read with regexes (not with crl)."""
    block = re.search(r"grid \{\n(.*?)\n\}", text, re.S).group(1)
    goals: dict[int, set] = {}
    for a, x, y in re.findall(r"^goal_of\((\d), (\d+), (\d+)\)\.", text, re.M):
        goals.setdefault(int(a), set()).add((int(x), int(y)))
    codes = set(re.findall(r"^code\((\w)\)\.", text, re.M))
    no_move = {(int(x), int(y), d) for x, y, d in re.findall(r"^no_move\((\d+), (\d+), (\w+)\)\.", text, re.M)}
    return block, goals or None, codes, no_move


@pytest.mark.parametrize("path", sorted(WORLDS.glob("*.crl")), ids=lambda p: p.stem)
def test_shipped_worlds_match_an_independent_joint_search(path):
    block, goals, codes, no_move = _reference_inputs(path.read_text())
    _agreed(plan_agents(crl.load(path)), solve(block, goals, codes, (), no_move))


def test_the_relay_needs_the_message_and_says_where_the_code_came_from():
    plan = plan_agents(crl.load(WORLDS / "relay.crl"))
    tells = [s for s in plan.timelines[1] if s.action.startswith("tell")]
    assert [s.action for s in tells] == ["tell 2 c"]
    read = next(s.time for s in plan.timelines[1] if "reads code c" in s.reason)
    assert read < tells[0].time
    door = next(s for s in plan.timelines[2] if s.to == (5, 4))
    assert door.time > tells[0].time
    assert f"received from agent 1 at t={tells[0].time}" in door.reason


def test_a_team_proof_is_a_proof_in_the_team_program_of_its_world():
    program = crl.load(WORLDS / "handover.crl")
    plan = plan_agents(program)
    data = plan.proof.to_json()
    assert crl.check(data, plan.program).valid
    assert crl.check(data, program).valid  # checked against the world's rules with the team dynamics
    assert not crl.check(data, crl.load(WORLDS / "corridor.crl")).valid
    assert not crl.check(data, crl.load(Path(__file__).resolve().parents[1] / "worlds" / "paper.crl")).valid


def test_the_unsolvable_world_explains_that_the_code_never_reaches_agent_2():
    plan = plan_agents(crl.load(WORLDS / "unsolvable.crl"))
    assert not plan.solvable
    assert "agent 2 never knows code c" in plan.explanation


# Forged proofs: a planner whose rules leave one condition out finds a plan that breaks it; its
# proof, pointed at the real rules, must be rejected, and the simulator reports the breach.

def _forge(program, old: str, new: str):
    """A proof found with the joint rules where `old` was replaced by `new`, pointed at the real rules.

    The forger records honest values for the real rules' comparisons, so that the only thing
    wrong is that one of them does not hold.
    """
    n = len(program.world.agents)
    text = joint_rules(n, True)
    assert old in text
    items = list(program.items) + list(agents_items()) + list(parse_text(text.replace(old, new), "forged").items)
    forged = build(items, program.source)
    forged.add_facts("cost_bound", [(n * 20,)])
    goals = agent_goals(crl.evaluate(forged, goals=["agent_goal"]), n)
    pruning = pruning_facts(program.world, goals, 20)
    for pred, rows in pruning.items():
        forged.add_facts(pred, sorted(rows))
    model = crl.evaluate(forged, goals=["team_goal"], stop_when="team_goal")
    data = extract(model, "team_goal", min(model.facts("team_goal"))).to_json()
    real = team_program(program, True, n * 20, pruning)
    changed = {rule.id for rule, fake in zip(real.rules, forged.rules) if rule.text != fake.text}
    for node in data["nodes"]:
        if node.get("rule") in changed:
            premises = [tuple(data["nodes"][p]["fact"]["args"]) for p in node["premises"]]
            subst, checks = instantiate(real.rules[node["rule"]], premises)
            node["subst"] = subst
            node["checks"] = [{"op": op, "left": left, "right": right} for op, left, right in checks]
    data["program"] = program_json(real)
    data["program_sha256"] = digest(data["program"])
    return data


def _fails(message: str, comparison: str) -> bool:
    """Whether the checker's message says that `comparison` (parenthesised as it likes) does not hold."""
    bare = message.replace("(", "").replace(")", "")
    return f"{comparison.replace('(', '').replace(')', '')} does not hold" in bare


def _actions(data, n: int) -> dict[int, list[str]]:
    """Each agent's actions along the chain of joint states of a proof in JSON, tells included."""
    nodes, rules = data["nodes"], data["program"]["rules"]
    chain = [nodes[-1]["premises"][0]]
    while nodes[chain[-1]].get("premises") and nodes[nodes[chain[-1]]["premises"][0]]["fact"]["pred"] == "js":
        chain.append(nodes[chain[-1]]["premises"][0])
    chain.reverse()
    names = {(0, -1): "up", (0, 1): "down", (-1, 0): "left", (1, 0): "right", (0, 0): "wait"}
    actions: dict[int, list[str]] = {a: [] for a in range(1, n + 1)}
    for before, after in zip(chain, chain[1:]):
        s, b = nodes[before]["fact"]["args"], nodes[after]["fact"]["args"]
        tell = re.search(r"in_range\(X(\d), Y\d, X(\d)", rules[nodes[after]["rule"]]["text"])
        for a in range(1, n + 1):
            if tell and int(tell.group(1)) == a:
                code = next(nodes[p]["fact"]["args"][0] for p in nodes[after]["premises"]
                            if nodes[p]["fact"]["pred"] == "code_bit")
                actions[a].append(f"tell {tell.group(2)} {code}")
            else:
                actions[a].append(names[(b[5 * a - 5] - s[5 * a - 5], b[5 * a - 4] - s[5 * a - 4])])
    return actions


def test_a_message_told_before_the_sender_knew_it_is_rejected():
    program = crl.load(WORLDS / "relay.crl")
    data = _forge(program, "K1 band B = B", "K1 band 0 = 0")
    assert data["goal"]["args"][0] < plan_agents(program).sum_of_costs    # the forger's plan is cheaper...
    result = crl.check(data)
    assert not result.valid and _fails(result.message, "K1 band B = B")   # ...and rejected at the tell
    replay = TeamSimulator(program.world, codes={"c"}, goals={1: {(4, 1)}, 2: {(8, 4)}}).replay(_actions(data, 2))
    assert [(sender, receiver, code) for _, sender, receiver, code in replay.unknown_messages] == [(1, 2, "c")]


@pytest.mark.parametrize("kind, old", [
    ("vertex", "(X1n - X2n) bor (Y1n - Y2n) != 0"),
    ("swap", "(X1n - X2) bor (Y1n - Y2) bor (X2n - X1) bor (Y2n - Y1) != 0"),
])
def test_a_vertex_or_swap_conflict_is_rejected(kind, old):
    program = crl.load(WORLDS / "corridor.crl")
    data = _forge(program, old, old.replace("!= 0", "!= 99"))
    assert data["goal"]["args"][0] < plan_agents(program).sum_of_costs
    result = crl.check(data)
    assert not result.valid and _fails(result.message, old)
    replay = TeamSimulator(program.world, goals={1: {(5, 1)}, 2: {(1, 1)}}).replay(_actions(data, 2))
    assert [c[1] for c in replay.collisions] == [kind]


def test_an_agent_passing_a_door_with_another_agents_key_is_rejected():
    text = "grid {\n#####\n#1a.#\n#####\n#2A.#\n#####\n}\ngoal_of(1, 1, 1).\ngoal_of(2, 3, 3).\n"
    program = crl.parse(text, "keys.crl")
    assert not plan_agents(program).solvable   # a key is its holder's: agent 2 cannot pass
    data = _forge(program, "(M2 bor O) band D2 = D2", "(H bor O) band D2 = D2")
    result = crl.check(data)
    assert not result.valid and _fails(result.message, "(M2 bor O) band D2 = D2")
    replay = TeamSimulator(program.world, goals={1: {(1, 1)}, 2: {(3, 3)}}).replay(_actions(data, 2))
    assert any(reason == "locked" for _, agent, _, reason in replay.invalid)


def test_every_single_mutation_of_a_joint_step_is_rejected():
    data = plan_agents(crl.load(WORLDS / "corridor.crl")).proof.to_json()
    step = next(i for i, node in enumerate(data["nodes"]) if node["fact"]["pred"] == "js" and node.get("rule") is not None
                and node["premises"] and data["nodes"][node["premises"][0]]["fact"]["pred"] == "js")
    for position in range(len(data["nodes"][step]["fact"]["args"])):
        forged = _copy(data)
        forged["nodes"][step]["fact"]["args"][position] += 1
        assert not crl.check(forged).valid, position


def _copy(data):
    import copy

    return copy.deepcopy(data)


# The team simulator on its own.

def _team(map_text: str):
    from crl.errors import Source, Span
    from crl.grid import decode

    return decode(map_text, Span(Source("w.crl", ""), 1, 1, 1, 2))


def test_the_simulator_reports_vertex_and_swap_collisions():
    w = _team("#####\n#1.2#\n#####")
    assert TeamSimulator(w).replay({1: ["right"], 2: ["left"]}).collisions == [(1, "vertex", (1, 2), (2, 1))]
    w = _team("####\n#12#\n####")
    assert TeamSimulator(w).replay({1: ["right"], 2: ["left"]}).collisions == [(1, "swap", (1, 2), (2, 1))]
    assert TeamSimulator(w).replay({1: ["wait"], 2: ["left"]}).collisions == [(1, "vertex", (1, 2), (1, 1))]


def test_the_simulator_keeps_keys_doors_and_codes_apart():
    w = _team("######\n#1aA.#\n#2.C.#\n#c####\n######")
    sim = TeamSimulator(w, codes={"c"})
    replay = sim.replay({1: ["right", "right"], 2: ["up"]})
    assert replay.invalid == [] and replay.paths[1][-1] == (3, 1)             # 1's key opens A
    replay = sim.replay({1: ["right"], 2: ["wait", "right", "right"]})
    assert replay.invalid == [(3, 2, "right", "locked")]                       # 2 does not know c
    replay = sim.replay({1: ["right"], 2: ["down", "up", "right", "right"]})
    assert replay.invalid == [] and replay.paths[2][-1] == (3, 2)             # 2 read c on the terminal
    replay = sim.replay({1: ["tell 2 c"]})
    assert replay.unknown_messages == [(1, 1, 2, "c")]
    replay = sim.replay({1: ["wait", "tell 2 c"], 2: ["down"]})
    assert replay.invalid == [(2, 1, "tell 2 c", "out_of_range")]


def test_a_told_code_is_usable_from_the_next_step_only():
    w = _team("######\n#1c..#\n#.2C.#\n######")
    sim = TeamSimulator(w, codes={"c"}, goals={1: {(3, 1)}, 2: {(4, 2)}})
    early = sim.replay({1: ["right", "tell 2 c", "right"], 2: ["wait", "right", "right"]})
    assert early.invalid == [(2, 2, "right", "locked")]
    late = sim.replay({1: ["right", "tell 2 c", "right"], 2: ["wait", "wait", "right", "right"]})
    assert late.invalid == [] and late.at_goals


# Maps with agents.

def test_digits_are_agents_and_a_world_has_either_s_or_agents():
    w = _team("#####\n#1G2#\n#####")
    assert w.agents == {1: (1, 1), 2: (3, 1)} and w.start == (1, 1)
    assert facts(w, ["agent", "start"]) == [("agent", (1, 1, 1), w.spans[(1, 1)]),
                                                                   ("agent", (2, 3, 1), w.spans[(3, 1)])]
    with pytest.raises(WorldError, match="both a start `S` and agents"):
        _team("S.1")
    with pytest.raises(WorldError, match="two starts of agent 1"):
        _team("1.1")


def test_an_agent_without_a_goal_is_named():
    plan = plan_agents(crl.parse("grid {\n######\n#1.2.#\n######\n}\ngoal_of(2, 4, 1).\n", "w.crl"))
    assert not plan.solvable and plan.explanation == "no joint plan: agent 1 has no goal (no G in the map, " \
        "no goal_of(1, X, Y))"


@pytest.mark.parametrize("text, message", [
    ("grid {\n#1.3#\n}\n", "agent 2 is missing"),
    ("grid {\n#1a.a2#\n}\n", "key a appears twice"),
])
def test_team_world_errors(text, message):
    with pytest.raises(WorldError, match=message):
        plan_agents(crl.parse(text, "w.crl"))


def test_the_agents_document_examples(monkeypatch):
    import doctest

    root = WORLDS.parents[1]
    monkeypatch.chdir(root)
    result = doctest.testfile(str(root / "docs" / "agents.md"), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 8


def test_a_code_relayed_over_two_hops_names_both():
    plan = plan_agents(crl.load(WORLDS / "relay3.crl"))
    assert [s.action for s in plan.timelines[1] if s.action.startswith("tell")] == ["tell 2 c"]
    assert [s.action for s in plan.timelines[2] if s.action.startswith("tell")] == ["tell 3 c"]
    door = next(s for s in plan.timelines[3] if s.to == (4, 3))
    assert re.search(r"received from agent 2 at t=\d+ \(who received it from agent 1 at t=\d+ "
                     r"\(who read it at t=\d+\)\)", door.reason)


@pytest.mark.parametrize("seed, size, agents, keys", [(1, 7, 2, 1), (2, 8, 2, 2), (3, 5, 3, 1)])
def test_larger_rooms_with_slack_match_the_independent_search(seed, size, agents, keys):
    """Rooms where agents have slack: the pruned searches (goal distances, the least makespan,
    a bound from a quick prioritised plan) keep the optimum."""
    from agentgen import crowd

    w = crowd(seed, size, agents, keys, codes=1)
    _agreed(plan_agents(crl.parse(w.text, "crowd.crl")), solve(w.map, w.goals, w.codes, (), w.no_move))
