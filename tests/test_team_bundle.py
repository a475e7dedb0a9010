"""A team plan's bundle (`"kind": "team"`, docs/proof-format.md, Team plans): the independent checker checks each
agent's proof and then whether they fit together. Honest bundles from the planners check; bundles whose proofs
check one by one but do not fit (a proof planned alone, a reservation moved in time, a vertex or swap conflict)
are rejected. The checker's reading of each timeline is compared with the planner's own, and its collision
verdict with a plain reference written here. Against its world (`crl check --program`), an honest bundle checks,
and one planned with other rules (moves over blocked cells), checked against another world or short of an agent
is rejected."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

import crl
from crl.api import team_proof_json
from crl.checker import check_team
from crl.checker.schema import read
from crl.checker.team import _Timeline
from crl.planning.cbs import _Search, plan_cbs
from crl.planning.prioritised import _read, plan_prioritised

from agentgen import world

WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "agents"
KEY = "grid {\n#######\n#1.a..#\n#2...A#\n#######\n}\ngoal_of(1, 5, 1).\ngoal_of(2, 5, 2).\n"
SWAP = "grid {\n####\n#12#\n####\n}\ngoal_of(1, 2, 1).\ngoal_of(2, 1, 1).\n"


def _reference_meets(bundle: dict) -> list:
    """Plainly: each agent's cells by time from its at_t facts on the goal's chain, kept on the last cell
    after; every pair of agents compared at every time and step."""
    lines = []
    for proof in bundle["proofs"]:
        nodes = proof["nodes"]
        node = next(n for n in nodes if n["fact"] == proof["goal"])
        cells = []
        while True:
            before = [nodes[p] for p in node.get("premises", []) if nodes[p]["fact"]["pred"] == "at_t"]
            if not before:
                break
            node = before[0]
            cells.append(tuple(node["fact"]["args"][1:3]))
        lines.append(cells[::-1])
    last = max(len(c) for c in lines)
    at = [lambda t, c=c: c[min(t, len(c) - 1)] for c in lines]
    meets = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            for t in range(last):
                if at[i](t) == at[j](t) or (t and at[i](t) == at[j](t - 1) and at[j](t) == at[i](t - 1)
                                            and at[i](t) != at[i](t - 1)):
                    meets.append((i, j, t))
    return meets


def _team(bundle: dict):
    return check_team(bundle["proofs"], bundle.get("order"))


def _program(name: str):
    return crl.load(WORLDS / f"{name}.crl")


@pytest.fixture(scope="module")
def corridor():
    program = _program("corridor")
    return program, plan_cbs(program)


def test_the_team_bundle_of_the_corridor_checks_and_crl_check_says_so(corridor, tmp_path, capsys):
    from crl import cli

    program, plan = corridor
    bundle = team_proof_json(plan)
    assert bundle["kind"] == "team" and "order" not in bundle and len(bundle["proofs"]) == 2
    result = _team(bundle)
    assert result.valid, result.message
    assert _reference_meets(bundle) == []
    path = tmp_path / "team.json"
    path.write_text(json.dumps(bundle))
    assert cli.main(["check", str(path)]) == 0
    assert "proof 3 of 3: valid: team of 2 agents" in capsys.readouterr().out
    forged = copy.deepcopy(bundle)
    forged["proofs"][0] = _alone(program, 1)
    path.write_text(json.dumps(forged))
    assert cli.main(["check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "proof 1 of 3: valid" in out and "proof 2 of 3: valid" in out and "proof 3 of 3: invalid: team" in out


def _alone(program, agent: int) -> dict:
    """The agent's proof planned as if it were alone in the world: it checks by itself."""
    proof = _Search(program).plan(agent, frozenset(), {}).proof.to_json()
    assert crl.check(proof).valid
    return proof


@pytest.mark.parametrize("planner", ["cbs", "prioritised"])
@pytest.mark.parametrize("source", ["corridor", "three", "glass", "key", "gen0", "gen2", "gen3", "gen6"])
def test_bundles_from_the_planners_check_and_their_timelines_are_the_planners(planner, source):
    text = KEY if source == "key" else world(int(source[3:])).text if source.startswith("gen") else None
    program = crl.parse(text, f"{source}.crl") if text else _program(source)
    plan = plan_cbs(program) if planner == "cbs" else plan_prioritised(program, fallback=0)
    if not plan.solvable or plan.proof is not None:
        pytest.skip(f"{planner} gives no per-agent plan of {source}")
    bundle = team_proof_json(plan)
    assert ("order" in bundle) == (plan.planner == "prioritised")
    result = _team(bundle)
    assert result.valid, result.message
    assert _reference_meets(bundle) == [] and plan.replay.collisions == []
    for i, agent in enumerate(sorted(plan.proofs), 1):  # the checker reads what the planner reads
        timeline = _Timeline(i, read(bundle["proofs"][i - 1]))
        assert timeline.agent == agent and timeline.cells == _read(plan.proofs[agent])[0]


@pytest.mark.parametrize("agent", [1, 2])
def test_the_library_check_of_one_agents_proof_against_its_world_runs_the_team_check(corridor, agent):
    """`crl.check(proof, world)` on one agent's proof: it assumes what the others do, so alone it is not a
    team plan, as `crl check --program` says of the same proof in a file; the bundle's proofs check together."""
    program, plan = corridor
    bundle = team_proof_json(plan)
    alone = bundle["proofs"][agent - 1]
    assert crl.check(alone).valid  # a proof by itself
    result = crl.check(alone, program)
    assert not result.valid and result.message.startswith("invalid: team:"), result.message
    assert crl.check(json.dumps(alone), program).message == result.message
    assert _team(bundle).valid


@pytest.mark.parametrize("agent", [1, 2])
def test_a_proof_planned_alone_is_rejected_though_it_checks_by_itself(corridor, agent):
    program, plan = corridor
    bundle = team_proof_json(plan)
    bundle["proofs"][agent - 1] = _alone(program, agent)
    result = _team(bundle)
    assert not result.valid and result.message.startswith("invalid: team:")
    assert _reference_meets(bundle)  # the reference sees the collision too


def test_a_swap_is_rejected():
    program = crl.parse(SWAP, "swap.crl")
    bundle = {"format": "crl-proof-bundle", "version": 1, "kind": "team",
              "proofs": [_alone(program, 1), _alone(program, 2)]}
    assert _reference_meets(bundle) == [(0, 1, 1)]  # no vertex conflict: only the swap in step 1
    result = _team(bundle | {"order": [1, 2]})
    assert not result.valid and "swap (1, 1) and (2, 1) in step 1" in result.message


def test_a_vertex_conflict_is_rejected_and_named():
    program = _program("corridor")
    bundle = {"format": "crl-proof-bundle", "version": 1, "kind": "team",
              "proofs": [_alone(program, 1), _alone(program, 2)], "order": [1, 2]}
    assert _reference_meets(bundle)
    result = _team(bundle)
    assert not result.valid and "are both on" in result.message


def test_an_edited_timeline_is_rejected(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][0]
    step = next(n["fact"] for n in proof["nodes"] if n["fact"]["pred"] == "at_t" and n["fact"]["args"][0] == 2)
    step["args"][1] += 1  # agent 1 onto (3, 1) at t=2, where agent 2 is
    assert _reference_meets(bundle)
    result = _team(bundle)
    assert not result.valid and "proof 1 does not check" in result.message


def _replace_fact(proof: dict, pred: str, old: list, new: list) -> None:
    """The fact `pred(old)` made `pred(new)` everywhere the proof states it."""
    for fact in proof["axioms"] + [n["fact"] for n in proof["nodes"]]:
        if fact["pred"] == pred and fact["args"] == old:
            fact["args"] = list(new)
    if pred in proof["extensions"]:
        proof["extensions"][pred] = [list(new) if row == old else row for row in proof["extensions"][pred]]


def test_a_settle_moved_earlier_is_rejected(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][0]
    settle = next(a["args"] for a in proof["axioms"] if a["pred"] == "settle")
    assert settle == [5, 1, 1]  # agent 2 starts on agent 1's goal and leaves it in step 1
    _replace_fact(proof, "settle", settle, [5, 1, 0])
    goal = next(n for n in proof["nodes"] if n["fact"] == proof["goal"])
    goal["subst"]["L"] = 0
    goal["checks"][0]["right"] = 0
    assert crl.check(proof).valid  # the proof alone still checks
    result = _team(bundle)
    assert not result.valid and "assumes settle(5, 1, 0), but agent 2 is there at time 0" in result.message


def test_a_busy_row_moved_in_time_or_removed_is_rejected(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][0]
    own = {tuple(n["fact"]["args"][:3]) for n in proof["nodes"] if n["fact"]["pred"] == "at_t"}
    rows = [tuple(r) for r in proof["extensions"]["busy"]]
    t, x, y = rows[0]
    later = next(s for s in range(1, 8) if (s, x, y) not in rows and (s, x, y) not in own)
    moved = copy.deepcopy(bundle)
    _replace_fact(moved["proofs"][0], "busy", [t, x, y], [later, x, y])
    assert crl.check(moved["proofs"][0]).valid
    result = _team(moved)
    assert not result.valid and f"assumes busy{(later, x, y)}, which no other agent's timeline has" \
        in result.message
    removed = copy.deepcopy(bundle)
    removed["proofs"][0]["extensions"]["busy"].remove([t, x, y])
    assert crl.check(removed["proofs"][0]).valid
    result = _team(removed)
    assert not result.valid and f"leaves out busy{(t, x, y)}" in result.message


def test_a_used_reservation_removed_fails_the_proof_and_so_the_team(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][0]
    proof["axioms"] = [a for a in proof["axioms"] if a["pred"] != "settle"]
    assert not crl.check(proof).valid
    assert "proof 1 does not check" in _team(bundle).message


def test_two_proofs_of_one_agent_or_a_wrong_order_are_rejected(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    twice = bundle | {"proofs": [bundle["proofs"][0]] * 2}
    assert "two proofs are of one agent" in _team(twice).message
    assert "does not name each agent" in _team(bundle | {"order": [1]}).message
    assert "does not name each agent" in _team(bundle | {"order": [1, 1]}).message


DOOR = "grid {\n########\n#1a.A..#\n###.####\n###2####\n########\n}\ngoal_of(1, 6, 1).\ngoal_of(2, 5, 1).\n"


def test_a_door_another_agent_opened_checks_and_one_claimed_open_too_early_is_rejected():
    plan = plan_prioritised(crl.parse(DOOR, "door.crl"), fallback=0)
    assert plan.planner == "prioritised" and plan.order == [1, 2]
    bundle = team_proof_json(plan)
    assert bundle["order"] == [1, 2]
    assert _team(bundle).valid, _team(bundle).message
    proof = bundle["proofs"][1]  # agent 2 passes door A at t=4, which agent 1 opened at t=3
    assert {"pred": "open_mask", "args": [4, 1]} in proof["axioms"]
    _replace_fact(proof, "open_mask", [3, 0], [3, 1])
    step = next(n for n in proof["nodes"] if n["fact"]["pred"] == "at_t" and n["fact"]["args"][0] == 3)
    step["subst"]["O"] = 1
    assert crl.check(proof).valid
    result = _team(bundle)
    assert not result.valid and "no other agent opens the door of bit 1 before time 3" in result.message


TELL = ("grid {\n########\n#1c....#\n###.####\n#2..C.G#\n########\n}\ncode(c).\ngoal_of(1, 3, 2).\ngoal_of(2, 6, 3).\n"
        "no_move(3, 2, down).\nno_move(3, 3, up).\n")


def test_a_tell_checks_and_a_receiver_planned_around_a_sender_that_is_not_there_is_rejected():
    from crl.engine import evaluate
    from crl.planning.agents import team_world
    from crl.planning.prioritised import _Reservations, timed_program
    from crl.proof import extract

    program = crl.parse(TELL, "tell.crl")
    plan = plan_prioritised(program, fallback=0, cbs=False)
    bundle = team_proof_json(plan)
    assert bundle["order"] == [1, 2]
    assert any(n["fact"]["pred"] == "hear" for n in bundle["proofs"][1]["nodes"])  # agent 2 is told the code
    assert _team(bundle).valid, _team(bundle).message
    # Agent 2 planned around an agent 1 that stands at the window knowing the code from the start.
    cells, masks, known, _ = _read(plan.proofs[1])
    fake = _Reservations(team_world(program, limit=None))
    fake.add_read(1, [cells[-1]] * len(cells), masks, [known[-1]] * len(cells), [])
    timed = timed_program(program)
    given = fake.facts(2, fake.horizon())
    model = evaluate(timed.with_facts({p: (rows, timed.facts.get(p, set())) for p, rows in given.items()}),
                     goals=["timed_goal"], stop_when="timed_goal")
    forged = extract(model, "timed_goal", min(model.facts("timed_goal"))).to_json()
    assert crl.check(forged).valid
    bundle["proofs"][1] = forged
    result = _team(bundle)
    assert not result.valid and "agent 2 (proof 2) assumes" in result.message


@pytest.mark.parametrize("seed", [0, 3, 6, 9, 15])
def test_on_generated_worlds_a_proof_planned_alone_is_rejected_whenever_the_reference_sees_a_collision(seed):
    program = crl.parse(world(seed).text, f"gen{seed}.crl")
    plan = plan_prioritised(program, fallback=0)
    assert plan.solvable and plan.proof is None
    bundle = team_proof_json(plan)
    assert _team(bundle).valid and _reference_meets(bundle) == []
    for i, agent in enumerate(sorted(plan.proofs)):
        forged = copy.deepcopy(bundle)
        forged["proofs"][i] = _alone(program, agent)
        if _reference_meets(forged):
            assert not _team(forged).valid
        elif forged["proofs"][i] == bundle["proofs"][i]:
            assert _team(forged).valid


def test_a_tell_moved_before_the_sender_knew_the_code_is_rejected(monkeypatch):
    from test_prioritised import forged_hear

    from crl.planning import prioritised

    honest = team_proof_json(plan_prioritised(_program("glass"), fallback=0, cbs=False))
    assert _team(honest).valid
    monkeypatch.setattr(prioritised._Reservations, "_hear", forged_hear)
    forged = team_proof_json(plan_prioritised(_program("glass"), fallback=0, cbs=False))
    monkeypatch.undo()
    assert all(crl.check(proof).valid for proof in forged["proofs"])
    result = _team(forged)
    assert not result.valid and "assumes hear(" in result.message and "knowing code bit 1" in result.message


def test_a_huge_horizon_or_a_malformed_order_is_answered_at_once_without_a_crash(corridor, tmp_path):
    import subprocess
    import sys
    import time

    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][0]
    (horizon,) = next(a["args"] for a in proof["axioms"] if a["pred"] == "horizon")
    _replace_fact(proof, "horizon", [horizon], [10**15])
    for node in proof["nodes"]:
        if node.get("subst", {}).get("H") == horizon:
            node["subst"]["H"] = 10**15
            for check in node["checks"]:
                if check["op"] == "<=" and check["right"] == horizon:
                    check["right"] = 10**15
    assert crl.check(proof).valid
    started = time.perf_counter()
    result = _team(bundle)
    assert time.perf_counter() - started < 2 and not result.valid and "leaves out" in result.message
    for order in ("12", [1, "2"], [[1], [2]], [1, 2, 3]):
        path = tmp_path / "team.json"
        path.write_text(json.dumps(team_proof_json(plan) | {"order": order}))
        run = subprocess.run([sys.executable, "-m", "crl.checker", str(path)], capture_output=True, text=True)
        assert run.returncode == 1 and "invalid: team: the order" in run.stdout and "Traceback" not in run.stderr


def test_a_start_or_a_goal_given_as_an_axiom_is_rejected(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][0]
    start = next(n for n in proof["nodes"] if n["fact"]["pred"] == "at_t" and n["fact"]["args"][0] == 0)
    for key in ("rule", "subst", "premises", "checks"):
        del start[key]
    start["axiom"] = True
    proof["axioms"].append(start["fact"])
    assert crl.check(proof).valid  # alone, a start assumed is a valid proof
    assert "the state at time 0, at_t(0,1,1,0,0), is an axiom" in _team(bundle).message
    goal = team_proof_json(plan)
    proof = goal["proofs"][0]
    me = {"pred": "me", "args": [1]}
    proof["nodes"] = [{"id": 0, "fact": me, "axiom": True}, {"id": 1, "fact": proof["goal"], "axiom": True}]
    proof["axioms"] = [me, proof["goal"]]
    assert crl.check(proof).valid
    assert "is not a derived timed_goal" in _team(goal).message


# `crl check BUNDLE --program WORLD`: each agent's proof against the world's timed program, recomputed.

LAVA = ("grid {\n#######\n#1...G#\n#.....#\n#2...G#\n#######\n}\nlava(3, 1).\nlava(3, 2).\n"
        "blocked(X, Y) :- lava(X, Y).\ngoal_of(1, 5, 1).\ngoal_of(2, 5, 3).\n")


def _check_cli(capsys, tmp_path, bundle: dict, world_text: str | None, world: str = "world") -> tuple[int, str]:
    from crl import cli

    path = tmp_path / "team.json"
    path.write_text(json.dumps(bundle))
    args = ["check", str(path)]
    if world_text is not None:
        (tmp_path / f"{world}.crl").write_text(world_text)
        args += ["--program", str(tmp_path / f"{world}.crl")]
    code = cli.main(args)
    return code, capsys.readouterr().out


@pytest.mark.parametrize("planner,source", [("cbs", "corridor"), ("prioritised", "glass"), ("prioritised", "three"),
                                            ("cbs", "lava"), ("prioritised", "gen3")])
def test_an_honest_bundle_checks_against_its_world(planner, source, tmp_path, capsys):
    text = LAVA if source == "lava" else world(int(source[3:])).text if source.startswith("gen") else \
        (WORLDS / f"{source}.crl").read_text()
    program = crl.parse(text, f"{source}.crl")
    plan = plan_cbs(program) if planner == "cbs" else plan_prioritised(program, fallback=0)
    assert plan.solvable and plan.proof is None
    code, out = _check_cli(capsys, tmp_path, team_proof_json(plan), text)
    assert code == 0, out
    assert out.count(": valid: timed_goal(") == len(plan.proofs) and f"valid: team of {len(plan.proofs)} agents" in out


def _through_lava(monkeypatch) -> dict:
    """A bundle planned with per-agent rules whose moves ignore `blocked`: agent 1 walks over the lava."""
    from crl.errors import Source
    from crl.planning import prioritised
    from crl.syntax.parse import parse_text

    honest = (Path(crl.__file__).parent / "grid" / "agents.crl").read_text()
    text = honest.replace(", not blocked(X, Y2)", "").replace(", not blocked(X2, Y)", "")
    assert text.count("not blocked") == 1  # the wait keeps it
    items = parse_text(text, Source("crl/grid/agents.crl", text)).items
    monkeypatch.setattr(prioritised, "agents_items", lambda: items)
    plan = plan_prioritised(crl.parse(LAVA, "lava.crl"), fallback=0, cbs=False)
    monkeypatch.undo()
    assert plan.solvable and (3, 1) in _read(plan.proofs[1])[0]  # over the lava
    return team_proof_json(plan)


def test_a_bundle_planned_with_rules_that_walk_over_blocked_cells_is_rejected_against_the_world(
        monkeypatch, tmp_path, capsys):
    forged = _through_lava(monkeypatch)
    code, out = _check_cli(capsys, tmp_path, forged, None)
    assert code == 0, out  # alone, the proofs check and fit together: they share their (forged) rules
    code, out = _check_cli(capsys, tmp_path, forged, LAVA)
    assert code == 1
    assert "proof 1 of 3: invalid: the proof's rule 'step_to(X, Y, X, Y2, up) :- cell(X, Y), Y2 = Y - 1, cell(X, " \
           "Y2), not no_move(X, Y, up).' is not in the given program" in out


def test_a_bundle_checked_against_another_world_or_missing_an_agent_is_rejected(corridor, tmp_path, capsys):
    program, plan = corridor
    bundle = team_proof_json(plan)
    text = (WORLDS / "corridor.crl").read_text()
    code, out = _check_cli(capsys, tmp_path, bundle, text + "blocked(3, 2).\n")
    assert code == 1 and "invalid: the proof's extension of blocked is not the given program's facts of blocked" in out
    code, out = _check_cli(capsys, tmp_path, bundle, text.replace("goal_of(2, 1, 1)", "goal_of(2, 2, 1)"))
    assert code == 1 and "is not in the given program" not in out and "invalid:" in out
    alone = bundle | {"proofs": [_alone(program, 1)]}
    code, out = _check_cli(capsys, tmp_path, alone, None)
    assert code == 0, out  # without the world, a bundle of one agent of two is not known to be short
    code, out = _check_cli(capsys, tmp_path, alone, text)
    assert code == 1 and "invalid: team: the world has agents 1, 2, the bundle proofs of agents 1: agent 2 has no " \
                         "proof" in out


def test_proofs_that_disagree_on_a_world_extension_are_rejected_without_the_world(corridor):
    _, plan = corridor
    bundle = team_proof_json(plan)
    proof = bundle["proofs"][1]
    shared = sorted(set(bundle["proofs"][0]["extensions"]) & set(proof["extensions"]) - {"busy", "crossing"})
    assert "no_move" in shared
    proof["extensions"]["no_move"].append([0, 0, "up"])  # a wall cell: no step of the proof is affected
    assert crl.check(proof).valid
    result = _team(bundle)
    assert not result.valid and "proofs 1 and 2 give different extensions of the world's no_move" in result.message


def test_a_malformed_bundle_against_a_world_exits_2(corridor, tmp_path, capsys):
    from crl import cli

    _, plan = corridor
    bundle = team_proof_json(plan)
    del bundle["proofs"][0]["nodes"]
    path = tmp_path / "team.json"
    path.write_text(json.dumps(bundle))
    assert cli.main(["check", str(path), "--program", str(WORLDS / "corridor.crl")]) == 2
    assert 'missing field "nodes"' in capsys.readouterr().err


def _forged_bundle(text: str, order: list, edit: dict, rules=None) -> dict:
    """A team bundle planned in `order` by the timed rules themselves, each agent around the agents before it, with
    `edit[agent](given)` replacing some of the facts its search is given: each proof checks by itself, and embeds
    the world's own program (so `crl check --program` compares equal), or, with `rules` (a filter of the timed
    rules), a program with rules left out."""
    from crl.engine import evaluate
    from crl.planning.prioritised import _Reservations, kept, timed_program
    from crl.proof import extract

    program = crl.parse(text)
    timed = timed_program(program)
    if rules is not None:
        from crl.program import build
        from crl.planning.agents import agents_items
        from crl.planning.prioritised import timed_items

        timed = build(list(program.items) + list(agents_items()) + [r for r in timed_items() if rules(r)],
                      program.source)
        timed.world = program.world
    plans = _Reservations(program.world)
    proofs = {}
    for agent in order:
        given = plans.facts(agent, 30)
        given.update(edit.get(agent, lambda g: {})(given))
        searched = timed.with_facts({p: (rows, timed.facts.get(p, set())) for p, rows in given.items()})
        model = evaluate(searched, goals=["timed_goal"], stop_when="timed_goal")
        proof = kept(extract(model, "timed_goal", min(model.facts("timed_goal"))))
        plans.add(agent, proof)
        proofs[agent] = proof.to_json()
    return {"format": "crl-proof-bundle", "version": 1, "kind": "team", "order": list(order),
            "proofs": [proofs[a] for a in sorted(proofs)]}


def _check_bundle(bundle: dict, text: str, tmp_path) -> list:
    """The verdicts of `crl check` on the bundle, without the world and with it."""
    path, world = tmp_path / "team.json", tmp_path / "world.crl"
    path.write_text(json.dumps(bundle))
    world.write_text(text)
    return [[r for r in crl.api.check_file(path, program) if not r.valid] for program in (None, crl.load(world))]


TWO_CODES = ("grid {\n##########\n#c..1###d#\n####.#####\n####.#####\n#2...C.DG#\n##########\n}\ncode(c).\ncode(d).\n"
             "goal_of(1, 4, 1).\ngoal_of(2, 8, 4).\nno_move(4, 3, down).\nno_move(4, 4, up).\n")


def test_a_tell_of_two_code_bits_from_a_sender_that_knows_one_is_rejected(tmp_path):
    """Code d's terminal is walled in: nobody can know d (the relaxation certifies the world unsolvable). Agent 1
    reads c and waits at the window (an errand); agent 2's proof hears bit 3, c and d at once, from agent 1."""
    assert not crl.api.plan_agents(crl.parse(TWO_CODES), "prioritised").solvable
    errand = {"errand": {(4, 3, 9, 0, 1, 4)}, "errands_required": {(4,)}}
    forged = {1: lambda g: errand,
              2: lambda g: {"hear": {(t, x, y, 3, s) for t, x, y, b, s in g["hear"] if b == 1}}}
    for bad in _check_bundle(_forged_bundle(TWO_CODES, [1, 2], forged), TWO_CODES, tmp_path):
        assert bad and "hear(9, 4, 4, 3, 1)" in bad[-1].message


WALKOVER = ("grid {\n########\n#1..2a.#\n#......#\n######A#\n########\n#3.....#\n########\n}\n"
            "goal_of(1, 6, 3).\ngoal_of(2, 6, 1).\ngoal_of(3, 6, 5).\n")


def test_an_agent_that_walks_over_a_key_another_picks_up_later_is_rejected(tmp_path):
    """Agent 1 picks up key a at (5, 1) at time 4 to open door A, its goal. Agent 2, planned after it (and before
    agent 3, so its reservations need only be true, not complete), leaves out the busy rows that keep the key's
    cell for agent 1 and steps on it at time 1: under the world's rules it would take the key."""
    honest = _forged_bundle(WALKOVER, [1, 2, 3], {})
    assert _check_bundle(honest, WALKOVER, tmp_path) == [[], []]
    forged = _forged_bundle(WALKOVER, [1, 2, 3], {2: lambda g: {
        "busy": {row for row in g["busy"] if not (row[1:] == (5, 1) and row[0] < 4)}}})
    assert _Timeline(2, read(forged["proofs"][1])).cells[1] == (5, 1)
    for bad in _check_bundle(forged, WALKOVER, tmp_path):
        assert bad and "where the key of bit 1 lies until agent 1 picks it up at time 4" in bad[-1].message


MAGIC = "grid {\n#######\n#1..ZG#\n#######\n}\ngoal_of(1, 5, 1).\nenter(X, Y, 0, 0, 64, 0) :- door(z, X, Y).\n"


def test_an_errand_whose_bit_is_a_code_of_the_worlds_own_enter_rule_is_rejected_against_the_world(tmp_path):
    """The world's own enter rule makes door Z a code door of bit 64, which is no key's and which no terminal
    gives: no plan exists. An errand of bit 64 (above every key bit) would give agent 1 that code; the timed rules
    refuse an errand bit at or below an enter mask, so the forger leaves those rules out: the proof then checks
    by itself, and is rejected against the world."""
    assert not crl.api.plan_agents(crl.parse(MAGIC), "prioritised").solvable
    errand = {1: lambda g: {"errand": {(1, 1, 1, 0, 0, 64)}, "errands_required": {(64,)}}}
    forged = _forged_bundle(MAGIC, [1], errand, rules=lambda r: not (r.text.startswith("low_errand")
                                                                      and "enter(" in r.text))
    alone, against = _check_bundle(forged, MAGIC, tmp_path)
    assert not alone
    assert against and "low_errand" in against[0].message


def test_agents_proofs_outside_a_team_bundle_are_checked_as_a_team_against_the_world(tmp_path):
    """An agent's proof assumes what the others do: with `kind` dropped from a bundle, or one proof alone, the
    proofs check one by one, and against a world with agents the team check still runs."""
    forged = _forged_bundle(WALKOVER, [1, 2, 3], {2: lambda g: {
        "busy": {row for row in g["busy"] if not (row[1:] == (5, 1) and row[0] < 4)}}})
    world = tmp_path / "world.crl"
    world.write_text(WALKOVER)
    for name, data in [("nokind", {k: v for k, v in forged.items() if k != "kind"}),
                       ("alone", forged["proofs"][2])]:
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(data))
        assert all(r.valid for r in crl.api.check_file(path))  # each proof checks by itself
        verdicts = crl.api.check_file(path, crl.load(world))
        assert not verdicts[-1].valid and "team" in verdicts[-1].message
