"""The safe learner (crl/planning/learn.py) on generated hidden worlds, against an independent reference."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import crl
from crl import cli
from crl.grid.hidden import Environment
from crl.planning.learn import _door_cell, hidden_of, learn
from hiddengen import discoverable, hidden_world, shortest, truth

SEEDS = range(160)


def run(text: str, **options):
    """Learn the world of `text`, with a move budget far above what any of these worlds needs (so that
    a learner that loops fails fast rather than hangs)."""
    program = crl.parse(text)
    return learn(hidden_of(program), max_moves=1000, **options)


def resolved_unknowns(result) -> int:
    """The distinct unknowns the tries resolved: each cell tried, each (key, door) a door try covered,
    each way out of a one-way cell tried."""
    cells, pairs, exits = set(), set(), set()
    for obs in result.observations:
        if obs.kind == "cell":
            cells.add(obs.subject)
        elif obs.kind == "door":
            door, mask = obs.subject
            pairs |= {(k, door) for k in result.letters(mask)}
        elif obs.kind == "exit":
            exits.add(obs.subject)
    return len(cells) + len(pairs) + len(exits)


@pytest.mark.parametrize("seed", SEEDS)
def test_generated_hidden_world(seed):
    text = hidden_world(seed)
    result = run(text)
    check_run(text, result)
    if result.ended == "optimal":  # the plan it ends with is the shortest it could ever have discovered
        assert len(result.final_moves) == shortest(text)


@pytest.mark.parametrize("seed", range(0, 160, 16))
def test_search_from_scratch_learns_as_well(seed):
    """Re-planning from scratch (the default repairs the previous search, Maintained) keeps every
    property, and learns the same: the same tries and the same final plan."""
    text = hidden_world(seed)
    scratch = run(text, maintained=False)
    check_run(text, scratch)
    repaired = run(text)
    assert len(scratch.final_moves) == len(repaired.final_moves)
    assert scratch.ended == repaired.ended and (scratch.successes > 0) == (repaired.successes > 0)


def check_run(text, result):
    facts = truth(text)
    assert result.fatal == 0
    assert result.ended in ("optimal", "stuck"), result.ended
    assert result.inconsistency is None
    assert (result.successes > 0) == discoverable(text)
    for pred, args, obs in result.learned():
        if pred == "known_floor":
            assert args in facts["floor"]
        elif pred == "opens":
            assert facts["door_key"][_door_cell(args[1])] in result.letters(args[0])
        elif pred == "exits":
            assert facts["oneway"][args[:2]] == args[2]
        else:
            assert args not in facts["lava"]
    assert result.failed_tries <= resolved_unknowns(result)
    seen_cells = [o.subject for o in result.observations if o.kind == "cell"]
    assert len(seen_cells) == len(set(seen_cells))
    seen_exits = [o.subject for o in result.observations if o.kind == "exit"]
    assert len(seen_exits) == len(set(seen_exits)), "a one-way cell tried again the same way"
    ruled_out: dict[str, set] = {}
    for obs in (o for o in result.observations if o.kind == "door"):
        door, mask = obs.subject
        assert not set(result.letters(mask)) <= ruled_out.get(door, set()), "a door tried again with keys tried in vain"
        if obs.outcome == "shut":
            ruled_out.setdefault(door, set()).update(result.letters(mask))
    if result.successes:
        checked = crl.check(result.final_proof.to_json())
        assert checked.valid, checked.message
        env = Environment(result.hidden)
        state = env.reset()
        for move in result.final_moves:
            state, outcome = env.step(state, move)
            assert outcome == "moved"
        assert state.pos in result.hidden.world.goals
    else:
        assert result.final_proof is None


def test_generated_worlds_cover_every_kind():
    texts = [hidden_world(seed) for seed in SEEDS]
    reachable = sum(discoverable(text) for text in texts)
    assert 30 <= reachable <= len(texts) - 30
    for char in ",%;&~":
        assert sum(char in text.split("}")[0] for text in texts) >= 30
    assert sum(any(c in "ABCD" for c in text.split("}")[0]) for text in texts) >= 50
    assert sum(any(c in "^=<>" for c in text.split("}")[0]) for text in texts) >= 60


class OpensOnce(Environment):
    """A non-stationary world: each door lets the agent through once, then stays locked."""

    def __init__(self, hidden):
        super().__init__(hidden)
        self.passed = set()

    def step(self, state, move):
        after, outcome = super().step(state, move)
        if outcome == "moved" and after.pos in self.hidden.world.doors:
            if after.pos in self.passed:
                return state, "locked"
            self.passed.add(after.pos)
        return after, outcome


class FlickeringWarmth(Environment):
    """A lying sensor: the second time the agent feels a cell, the warmth is the opposite."""

    def __init__(self, hidden):
        super().__init__(hidden)
        self.felt = set()

    def warm(self, cell):
        warm = super().warm(cell)
        if cell in self.felt:
            return not warm
        self.felt.add(cell)
        return warm


DOORS = "grid {\n#########\n#S.a.b..#\n#.......#\n####A####\n#.......#\n#.#####B#\n#.....#G#\n#########\n}\n"


@pytest.mark.parametrize("environment, text", [(OpensOnce, DOORS), (FlickeringWarmth, DOORS + "warmth.\n")])
def test_contradiction_is_reported_and_admits_nothing(environment, text):
    hidden = hidden_of(crl.parse(text))
    honest = learn(hidden)
    assert honest.inconsistency is None and honest.final_proof is not None
    result = learn(hidden, environment=environment(hidden))
    assert result.ended == "inconsistent"
    found = result.inconsistency
    assert found["earlier"] is not None
    earlier = found["earlier"]["fact"]
    assert any(o.pred == earlier["pred"] and list(o.args) == earlier["args"] for o in result.observations)
    assert not any((o.episode, o.step) == (found["episode"], found["step"]) and o.kind != "heat"
                   for o in result.observations)
    assert result.final_proof is None
    heat = [o.subject for o in result.observations if o.kind == "heat"]
    assert len(heat) == len(set(heat))


WORLDS = Path(__file__).resolve().parents[1] / "worlds" / "hidden"


def test_cli_learn_json_and_proof_file(tmp_path, capsys):
    proof = tmp_path / "proof.json"
    assert cli.main(["learn", str(WORLDS / "doors.crl"), "--format", "json", "-o", str(proof)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["fatal_actions"] == 0 and data["plan"] is not None
    opened = [t for t in data["tries"] if t["success"]]
    axioms = {(a["pred"], tuple(a["args"])) for a in data["plan"]["proof"]["axioms"]}
    # Every door the final plan passes rests on the observation of the trial that opened it.
    for learned in data["learned"]:
        if learned["fact"]["pred"] == "opens":
            witness = learned["witness"]
            assert (witness["fact"]["pred"], tuple(witness["fact"]["args"])) in axioms
            assert any((t["episode"], t["step"]) == (witness["episode"], witness["step"]) for t in opened)
    assert cli.main(["check", str(proof)]) == 0


def test_cli_learn_exit_codes(capsys):
    assert cli.main(["learn", str(WORLDS / "unreachable.crl")]) == 1
    assert "nothing is left to try" in capsys.readouterr().out
    assert cli.main(["learn", str(WORLDS / "cells.crl"), "--episodes", "0"]) == 2
    assert "--episodes" in capsys.readouterr().err


def test_api_learn_refuses_bad_arguments():
    with pytest.raises(crl.CrlError):
        crl.api.learn("worlds/hidden/doors.crl")
    with pytest.raises(crl.CrlError):
        crl.api.learn(crl.parse(DOORS), episodes=0)


@pytest.mark.parametrize("path", sorted(WORLDS.glob("*.crl")), ids=lambda p: p.stem)
def test_shipped_hidden_worlds(path):
    result = crl.api.learn(crl.load(path))
    assert result.fatal == 0
    assert (result.final_proof is not None) == (result.successes > 0)
    if result.final_proof is not None:
        assert crl.check(result.final_proof.to_json()).valid


@pytest.mark.parametrize("seed", range(0, 160, 10))
def test_comparison_on_generated_worlds(seed):
    text = hidden_world(seed)
    comparison = crl.api.compare_learner(crl.parse(text), seeds=1, episodes=20)
    learner, _q, planner = comparison.rows
    assert learner["fatal"] == 0
    right, used = map(int, learner["precision"].split("/"))
    assert right == used
    assert (planner["plan"] is not None) == discoverable(text, known=True)
    if learner["plan"] is not None:
        assert learner["plan"] >= planner["plan"]


def test_cli_compare_learner(capsys):
    assert cli.main(["compare", "--learner", str(WORLDS / "lava.crl"), "--seeds", "1", "--episodes", "30",
                     "--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [row["agent"] for row in rows][0] == "safe learner" and rows[0]["fatal"] == 0


def test_learning_document_example_is_true():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "learning.md").read_text()
    block = doc.split("$ crl learn worlds/hidden/doors.crl\n", 1)[1].split("```", 1)[0]
    root = Path(__file__).resolve().parents[1]
    assert crl.api.learn_text(crl.api.learn(crl.load(root / "worlds" / "hidden" / "doors.crl"))) == block


@pytest.mark.parametrize("text, where", [
    ("grid {\n#S.G#\n}\nblocked(X, Y) :- wall(X, Y).\n", "inline:4:1"),
    ("grid {\n#1.G#\n}\n", "inline:2:2"),
])
def test_worlds_the_learner_cannot_take_are_refused_at_their_place(text, where):
    with pytest.raises(crl.CrlError) as caught:
        crl.api.learn(crl.parse(text))
    assert caught.value.code == "world_error" and str(caught.value).startswith(where)


def _repeat_failed_try(result, kind):
    """`result` with its first failed try of `kind` made again one step later, as a learner that forgot
    it had tried would: the same observation, once more."""
    import dataclasses

    failed = next(o for o in result.observations if o.kind == kind and o.outcome in ("wall", "shut"))
    again = dataclasses.replace(failed, step=failed.step + 1)
    tried = next(t for t in result.tries if (t.episode, t.step) == (failed.episode, failed.step))
    result.observations.append(again)
    result.tries.append(dataclasses.replace(tried, step=again.step))
    return result


@pytest.mark.parametrize("path, kind", [("cells.crl", "cell"), ("doors.crl", "door"), ("oneway.crl", "exit")])
def test_a_repeated_try_fails_the_check(path, kind):
    """The check that a try is never repeated (failed tries <= distinct unknowns resolved, each
    observation new) can fail: it rejects the run with one failed try repeated."""
    text = (WORLDS / path).read_text()
    result = run(text)
    check_run(text, result)
    with pytest.raises(AssertionError):
        check_run(text, _repeat_failed_try(result, kind))


def test_compare_learner_writes_the_figure_and_counts_per_episode(tmp_path, capsys):
    """The per-episode counts the figure draws add up to the table's totals, for all three agents."""
    pytest.importorskip("matplotlib")
    out = tmp_path / "figures"
    assert cli.main(["compare", "--learner", str(WORLDS / "lava.crl"), "--seeds", "2", "--episodes", "15",
                     "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().err
    data = json.loads((out / "comparison.json").read_text())
    assert (out / "learner_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    learner, q, _planner = data["rows"]
    per = data["per_episode"]
    assert sum(per["learner"]["invalid"]) == learner["invalid"] and sum(per["learner"]["fatal"]) == 0
    assert len(per["learner"]["invalid"]) == crl.api.learn(crl.load(WORLDS / "lava.crl")).episodes
    runs = per["qlearning"]
    assert len(runs) == 2 and all(len(run["fatal"]) == 15 for run in runs)
    assert round(sum(sum(run["fatal"]) for run in runs) / 2, 1) == q["fatal"]
    assert round(sum(sum(run["invalid"]) for run in runs) / 2, 1) == q["invalid"]
    assert sum(sum(run["fatal"]) for run in runs) > 0  # Q-learning walks into the lava of this world


def test_compare_learner_refuses_a_file_as_its_folder(tmp_path):
    pytest.importorskip("matplotlib")
    taken = tmp_path / "file"
    taken.write_text("")
    with pytest.raises(crl.CrlError):
        crl.api.compare_learner(crl.load(WORLDS / "lava.crl"), out=taken)


TRAP = ("grid {\n#######\n#S>%.G#\n#.###.#\n#.....#\n#######\n}\n"
        'legend ">" oneway_right.\nlegend "%" unknown_wall.\n')


def test_a_one_way_trap_ends_only_the_episode():
    """The short way leaves a one-way cell to the right into a `?` cell that is a wall: the agent is
    left where no plan leads on (the cell may not be left back to the left), so the episode ends
    `trapped`, and the next one takes the long way from the start."""
    result = run(TRAP)
    check_run(TRAP, result)
    assert [(t.what, t.outcome) for t in result.tries] == [
        ("leave the one-way cell (2,1) moving right, then enter the unknown cell (3,1)", "wall"),
        ("leave the one-way cell (2,1) moving left", "oneway")]
    assert result.ended == "optimal" and result.episodes == 2 and result.successes == 1
    assert len(result.final_moves) == shortest(TRAP) == 8
    learned = {(pred, args) for pred, args, _obs in result.learned()}
    assert learned == {("exits", (2, 1, "right"))}  # learned, though the final plan does not use it
