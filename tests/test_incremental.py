"""Re-planning after edits repairs only what the edit changes, and equals planning from scratch.

Every re-plan is compared with `crl.plan` on a program built again from the edited map's text: same
solvability and length, a replay with no invalid action, and a proof that checks against the rebuilt
program (so the facts the replanner patched in are the facts the map yields).
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import crl
from crl.planning.incremental import Replanner

sys.path.insert(0, str(Path(__file__).parent))
import gridgen  # noqa: E402

LAVA_RULES = 'legend "~" lava.\nblocked(X, Y) :- lava(X, Y).\n'


def random_edit(world, rng: random.Random) -> dict:
    """A one-cell edit anywhere but the start (walls, floor, lava, keys, doors, goals), or a moved start."""
    if rng.random() < 0.1:
        while True:
            x, y = rng.randrange(world.width), rng.randrange(world.height)
            if world.drawing[y][x] in "#.":
                return {world.start: ".", (x, y): "S"}
    while True:
        x, y = rng.randrange(world.width), rng.randrange(world.height)
        if (x, y) != world.start:
            return {(x, y): rng.choice("#.#.#.~aAbBG")}


def from_scratch(world, rules: str):
    program = crl.parse(gridgen.to_crl("\n".join(world.drawing)) + rules, "scratch.crl")
    return program, crl.plan(program)


def test_replanning_after_random_edits_equals_planning_from_scratch():
    rng = random.Random(11)
    edits = 0
    for seed in range(60):
        rules = LAVA_RULES if seed % 3 == 0 else 'legend "~" lava.\n'
        program = crl.parse(gridgen.to_crl(gridgen.small_map(seed, lava=0.15 if seed % 3 == 0 else 0.0)) + rules)
        replanner = Replanner(program)
        for _ in range(4):
            edit = random_edit(replanner.world, rng)
            incremental = replanner.edit(edit)
            rebuilt, scratch = from_scratch(replanner.world, rules)
            edits += 1
            assert incremental.solvable == scratch.solvable, (seed, edit)
            if scratch.solvable:
                assert incremental.length == scratch.length, (seed, edit)
                assert incremental.replay.invalid == [] and incremental.replay.reached_goal
                assert crl.check(incremental.proof.to_json(), program=rebuilt).valid, (seed, edit)
            else:
                assert incremental.explanation == scratch.explanation
    assert edits == 240


def test_an_edit_the_search_never_reached_repairs_no_state():
    text = "grid {\n#########\n#S.G....#\n#.......#\n#########\n}\n"
    replanner = Replanner(crl.parse(text))
    before = replanner.plan
    after = replanner.edit({(7, 2): "#"})
    assert after.length == before.length == 2 and after.path == before.path
    assert replanner.repaired == 1  # the cell's own effect fact; no state is touched


def test_an_edit_on_the_path_repairs_the_states_behind_it():
    text = "grid {\n#########\n#S.....G#\n#.......#\n#########\n}\n"
    replanner = Replanner(crl.parse(text))
    assert replanner.plan.length == 6
    assert replanner.edit({(4, 1): "#"}).length == 8
    assert 0 < replanner.repaired < replanner.plan.states + 10
    assert replanner.edit({(4, 1): "."}).length == 6


def test_new_key_letters_and_a_moved_start():
    text = "grid {\n#######\n#S...G#\n#.....#\n#######\n}\n"
    replanner = Replanner(crl.parse(text))
    plan = replanner.edit({(2, 1): "a"})
    assert plan.length == 4 and plan.keys == ["a"]
    plan = replanner.edit({(4, 1): "A", (4, 2): "#"})
    assert plan.length == 4 and plan.keys == ["a"]
    plan = replanner.edit({(1, 1): ".", (3, 1): "S"})  # the key is now behind the start
    assert plan.length == 4 and plan.moves[0] == "left" and plan.keys == ["a"]
    plan = replanner.edit({(3, 1): ".", (1, 1): "S"})
    assert plan.length == 4 and plan.keys == ["a"]
    plan = replanner.edit({(2, 1): "."})  # the only key gone: door A now closes the way
    assert not plan.solvable and "door A" in plan.explanation


def test_two_starts_is_a_clear_error():
    import pytest

    replanner = Replanner(crl.parse("grid {\n#S..G#\n}\n"))
    with pytest.raises(crl.CrlError, match="two starts"):
        replanner.edit({(2, 0): "S"})
    assert replanner.edit({(3, 0): "#"}).solvable is False
