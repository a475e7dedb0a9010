"""crl.grid.Simulator, and the test helpers it is checked with (bfs_reference, gridgen).

The simulator is what plans are replayed in, so it is checked against the reference
BFS's own stepping function, which shares no code with it.
"""

from __future__ import annotations

import dataclasses
import random
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bfs_reference as bfs
import gridgen
from crl.errors import Source, Span
from crl.grid import MOVES, REASONS, Simulator, State, decode

TESTS = Path(__file__).resolve().parent


def world_of(text: str, legend: dict[str, str] | None = None):
    return decode(text, Span(Source("w.crl", ""), 1, 1, 1, 2), legend)


def sim_of(text: str, **hooks) -> Simulator:
    return Simulator(dataclasses.replace(world_of(text), **hooks))


def test_reset_puts_the_agent_on_the_start_with_no_keys():
    assert sim_of("#S.G").reset() == State((1, 0), frozenset())


@pytest.mark.parametrize("text, move, reason", [
    ("S.G", "left", "edge"), ("S.G", "up", "edge"), ("S#G", "right", "wall"), ("SAaG", "right", "locked"),
    ("S\n#\nG", "down", "wall"), ("S.\n.G", "right", None),
])
def test_a_step_reports_why_a_move_is_invalid(text, move, reason):
    sim = sim_of(text)
    state, valid, why = sim.step(sim.reset(), move)
    assert (valid, why) == (reason is None, reason)
    assert (state == sim.reset()) == (reason is not None)
    assert why is None or why in REASONS


def test_blocked_cells_and_forbidden_moves_are_invalid():
    sim = sim_of("S.G", blocked=frozenset({(1, 0)}))
    assert sim.step(sim.reset(), "right") == (sim.reset(), False, "blocked")
    sim = sim_of("S.G", forbidden=frozenset({(0, 0, "right")}))
    assert sim.step(sim.reset(), "right") == (sim.reset(), False, "no_move")
    assert sim.step(State((1, 0)), "right")[1]


def test_keys_are_picked_up_on_entering_and_doors_stay_open_and_keys_are_not_used_up():
    sim = sim_of("SaAbBG")
    replay = sim.replay(["right", "left", "right", "right", "left", "right", "right", "right", "right"])
    assert replay.invalid == [] and replay.keys == {"a", "b"} and replay.reached_goal
    assert replay.path == [(0, 0), (1, 0), (0, 0), (1, 0), (2, 0), (1, 0), (2, 0), (3, 0), (4, 0), (5, 0)]
    replay = sim_of("SaAcBG").replay(["right", "right", "right", "right", "right"])
    assert replay.invalid == [(3, "right", "locked"), (4, "right", "locked")] and replay.final_pos == (3, 0)
    assert replay.keys == {"a", "c"} and not replay.reached_goal


def test_invalid_moves_are_counted_and_leave_the_agent_in_place():
    replay = sim_of("S.\n#G").replay(["left", "down", "right", "down"])
    assert replay.invalid == [(0, "left", "edge"), (1, "down", "wall")]
    assert replay.path == [(0, 0), (0, 0), (0, 0), (1, 0), (1, 1)]
    assert replay.reached_goal and replay.final_pos == (1, 1) and replay.moves_used == 4


def test_a_replay_stops_at_the_first_goal_reached():
    replay = sim_of("SG.G").replay(["right", "right", "right", "left"])
    assert replay.reached_goal and replay.final_pos == (1, 0)
    assert replay.moves_used == 1 and replay.path == [(0, 0), (1, 0)]


def test_a_replay_that_misses_the_goal_says_so():
    replay = sim_of("S.aG").replay(["right", "right"])
    assert not replay.reached_goal and replay.final_pos == (2, 0) and replay.keys == {"a"}
    assert replay.moves_used == 2


def test_an_unknown_move_is_a_programming_error():
    sim = sim_of("S.G")
    with pytest.raises(ValueError, match="unknown move"):
        sim.step(sim.reset(), "north")


def _lava_world(text: str, seed: int):
    """The world of a generated map whose lava cells are, at random, blocked or with forbidden moves."""
    rng = random.Random(seed)
    lava = {(x, y) for y, row in enumerate(bfs.read_map(text).rows) for x, c in enumerate(row) if c == "~"}
    blocked = frozenset(c for c in lava if rng.random() < 0.5)
    forbidden = frozenset((x, y, m) for x, y in lava - blocked for m in MOVES if rng.random() < 0.5)
    return dataclasses.replace(world_of(text, {"~": "lava"}), blocked=blocked, forbidden=forbidden)


@settings(max_examples=60, deadline=None)
@given(gridgen.maps(lava=True), st.lists(st.sampled_from(sorted(MOVES)), max_size=40), st.integers(0, 2**16))
def test_the_simulator_steps_like_the_reference(text, moves, seed):
    world = _lava_world(text, seed)
    blocked, forbidden = world.blocked, world.forbidden
    sim = Simulator(world)
    grid = bfs.read_map(text)
    start, _goals, keys, doors = bfs.read_cells(grid, {"~"})
    state, mine = sim.reset(), (start, frozenset())
    for move in moves:
        dx, dy = MOVES[move]
        theirs = bfs.enter(grid, mine[0], mine[1], move, dx, dy, keys, doors, blocked, forbidden)
        state, valid, _reason = sim.step(state, move)
        assert valid == (theirs is not None)
        mine = theirs or mine
        assert (state.pos, state.keys) == mine


@settings(max_examples=60, deadline=None)
@given(gridgen.maps())
def test_reference_plans_replay_without_invalid_moves(text):
    result = bfs.solve(text)
    if result.solvable:
        replay = Simulator(world_of(text)).replay(result.moves)
        assert replay.reached_goal and not replay.invalid and replay.moves_used == result.length


# --- the reference BFS --------------------------------------------------------------------------

@pytest.mark.parametrize("text, length", [
    ("SG", 1), ("S#G", None), ("SAaG", None), ("aSAG", 4), ("S.\n.G", 2), ("S\n\nG", None),
    ("bS.aA\n#B###\n#G", 4), ("SG.G", 1), ("S..\n.#.\n..G", 4),
])
def test_reference_bfs_on_hand_made_maps(text, length):
    result = bfs.solve(text)
    assert result.solvable == (length is not None) and result.length == length


def test_reference_bfs_hooks():
    assert bfs.solve("S~G", legend={"~"}).length == 2
    assert not bfs.solve("S~G", blocked=frozenset({(1, 0)}), legend={"~"}).solvable
    assert bfs.solve("S.\n.G", no_move=frozenset({(0, 0, "right")})).moves == ("down", "right")


def test_reference_reachable_states_carry_key_bits_in_letter_order():
    assert bfs.reachable_states("SbaA") == {(0, 0, 0), (1, 0, 2), (0, 0, 2), (2, 0, 3), (3, 0, 3), (1, 0, 3),
                                            (0, 0, 3)}


def test_reference_monotone_closure_opens_doors_once_their_key_is_reached():
    cells, keys = bfs.monotone_closure("SA.a\n.#B#\n..b.")
    assert keys == {"a", "b"} and {(2, 1), (1, 0)} <= cells
    cells, keys = bfs.monotone_closure("SA.a\n.#C#\n..b.")
    assert keys == {"b"} and (2, 1) not in cells and (1, 0) not in cells


# --- the world generators -----------------------------------------------------------------------

def test_small_maps_are_deterministic_bounded_and_mixed():
    maps = [gridgen.small_map(seed) for seed in range(150)]
    assert maps == [gridgen.small_map(seed) for seed in range(150)]
    for text in maps:
        rows = text.split("\n")
        assert 3 <= len(rows) <= 12 and max(map(len, rows)) <= 12 and text.count("S") == 1
    solvable = sum(bfs.solve(text).solvable for text in maps)
    assert 30 < solvable < 140
    assert any(any(c.isupper() and c not in "SG" for c in text) for text in maps)


@pytest.mark.parametrize("kind", ["maze", "open"])
@pytest.mark.parametrize("size, keys", [(31, 0), (50, 2), (64, 4)])
def test_big_worlds_are_solvable_and_need_every_key(kind, size, keys):
    make = gridgen.maze_map if kind == "maze" else gridgen.open_map
    text = make(size, keys, seed=size)
    assert text == make(size, keys, seed=size)
    rows = text.split("\n")
    assert len(rows) == size and {len(r) for r in rows} == {size}
    assert bfs.solve(text).solvable
    for letter in gridgen.LETTERS[:keys]:
        assert text.count(letter) == 1 and text.count(letter.upper()) == 1
        assert not bfs.solve(text.replace(letter, ".")).solvable


def test_the_generator_command_line_writes_a_world_the_decoder_reads():
    out = subprocess.run([sys.executable, str(TESTS / "gridgen.py"), "--kind", "maze", "--size", "41",
                          "--keys", "3", "--seed", "1", "--solve"], capture_output=True, text=True, check=True)
    text = out.stdout
    assert text.startswith("% generated: python tests/gridgen.py --kind maze --size 41 --keys 3 --seed 1")
    grid, _legend = bfs.grid_block(text)
    length = int(text.split("expected optimal plan length: ")[1].split()[0])
    assert bfs.solve(grid).length == length
    assert world_of(grid).width == 41
    bad = subprocess.run([sys.executable, str(TESTS / "gridgen.py"), "--kind", "open", "--size", "9", "--keys", "4"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "size of at least" in bad.stderr


@settings(max_examples=60, deadline=None)
@given(gridgen.maps(lava=True), st.lists(st.sampled_from(sorted(MOVES)), max_size=40), st.integers(0, 2**16))
def test_a_replay_is_the_reference_stepped_move_by_move(text, moves, seed):
    world = _lava_world(text, seed)
    blocked, forbidden = world.blocked, world.forbidden
    replay = Simulator(world).replay(moves)
    grid = bfs.read_map(text)
    start, goals, keys, doors = bfs.read_cells(grid, {"~"})
    pos, held, path, invalid = start, frozenset(), [start], []
    for index, move in enumerate(moves):
        if pos in goals:
            break
        dx, dy = MOVES[move]
        theirs = bfs.enter(grid, pos, held, move, dx, dy, keys, doors, blocked, forbidden)
        if theirs is None:
            invalid.append(index)
        else:
            pos, held = theirs
        path.append(pos)
    assert (replay.final_pos, replay.keys, replay.reached_goal) == (pos, held, pos in goals)
    assert replay.path == path and [i for i, _move, _reason in replay.invalid] == invalid
    assert replay.moves_used == len(path) - 1
