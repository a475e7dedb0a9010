"""crl.grid: decoding maps, the fact vocabulary, pictures, and the shipped dynamics.

The dynamics are checked differentially: evaluating dynamics.crl on a world's facts must
agree with tests/bfs_reference.py (which shares no code with crl) on hundreds of worlds.
"""

from __future__ import annotations

import dataclasses
import re
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bfs_reference as bfs
import crl
import gridgen
from crl.errors import Source, Span, WorldError
from crl.grid import (
    VOCABULARY, Simulator, World, decode, dynamics_source, events, facts, moves_of, relations, render_svg,
    render_text,
)

WORLDS = Path(__file__).resolve().parents[1] / "worlds"
needs_engine = pytest.mark.skipif(not hasattr(crl, "parse") or not hasattr(crl, "evaluate"),
                                  reason="the engine is not there yet")


def origin(line: int = 2, col: int = 1, name: str = "w.crl") -> Span:
    return Span(Source(name, ""), line, col, line, col + 1)


def world_of(text: str, legend: dict[str, str] | None = None) -> World:
    return decode(text, origin(), legend)


def error_of(text: str, legend: dict[str, str] | None = None) -> WorldError:
    with pytest.raises(WorldError) as info:
        decode(text, origin(), legend)
    assert info.value.code == "world_error"
    return info.value


# --- decode ---------------------------------------------------------------------------------

def test_every_character_means_what_the_contract_says():
    w = world_of("#.SGaA~\n#zZbG..", {"~": "lava"})
    assert (w.width, w.height) == (7, 2)
    assert w.walls == {(0, 0), (0, 1)}
    assert w.start == (2, 0)
    assert w.goals == {(3, 0), (4, 1)}
    assert w.keys == {(4, 0): "a", (1, 1): "z", (3, 1): "b"}
    assert w.doors == {(5, 0): "a", (2, 1): "z"}
    assert w.legend == {(6, 0): "lava"}
    assert w.symbols == {"~": "lava"}
    assert w.drawing == ("#.SGaA~", "#zZbG..")


def test_x_is_the_column_and_y_the_row_from_the_top_left():
    w = world_of("....\n...G\n.S..")
    assert w.start == (1, 2) and w.goals == {(3, 1)}


def test_short_rows_are_padded_with_walls_on_the_right():
    w = world_of("S....\n.G\n\n...")
    assert (w.width, w.height) == (5, 4)
    assert {(2, 1), (3, 1), (4, 1)} <= w.walls
    assert {(x, 2) for x in range(5)} <= w.walls
    assert w.drawing == ("S....", ".G###", "#####", "...##")


def test_blank_lines_around_the_map_and_trailing_whitespace_are_dropped():
    w = decode("\n  \n#S.G#   \n#####\t\n\n", origin(line=3))
    assert (w.width, w.height) == (5, 2)
    assert w.start == (1, 0)
    assert (w.spans[w.start].line, w.spans[w.start].col) == (5, 2)


def test_spans_of_special_cells_are_their_characters():
    w = decode("S..\n.aG", origin(line=4, col=7))
    start, key, goal = w.spans[(0, 0)], w.spans[(1, 1)], w.spans[(2, 1)]
    assert (start.line, start.col, start.end_col) == (4, 7, 8)  # the first line starts at the origin
    assert (key.line, key.col) == (5, 2)  # later lines start at column 1
    assert (goal.line, goal.col) == (5, 3)
    assert (w.rows[1].line, w.rows[1].col, w.rows[1].end_col) == (5, 1, 4)


def test_empty_grid_is_an_error_at_the_block():
    err = error_of("\n   \n")
    assert "empty" in err.message and (err.span.line, err.span.col) == (2, 1)


def test_no_start_is_an_error():
    err = error_of("#.G#")
    assert "no start" in err.message and "S" in err.hint


def test_two_starts_point_at_the_second_and_mention_the_first():
    err = error_of("S..\n..S")
    assert "two starts" in err.message
    assert (err.span.line, err.span.col) == (3, 3)
    ((text, first),) = err.notes
    assert "first" in text and (first.line, first.col) == (2, 1)


def test_a_character_with_no_meaning_says_which_and_where_and_suggests_a_legend():
    err = error_of("S..\n.%G")
    assert "'%'" in err.message
    assert (err.span.line, err.span.col) == (3, 2)
    assert 'legend "%" pred.' in err.hint


def test_leading_spaces_are_an_error_at_the_space():
    err = error_of("S.G\n  #")
    assert "' '" in err.message and (err.span.line, err.span.col) == (3, 1)


def test_a_tab_is_an_error():
    err = error_of("S.\tG")
    assert "'\\t'" in err.message and (err.span.line, err.span.col) == (2, 3)


@pytest.mark.parametrize("legend, words", [
    ({"#": "stone"}, "already means"), ({"a": "stone"}, "already means"), ({"Q": "stone"}, "already means"),
    ({"~": "Lava X"}, "not a predicate name"), ({"~": "wall"}, "already emits"), ({"~~": "lava"}, "one visible"),
    ({" ": "lava"}, "one visible"),
])
def test_bad_legend_entries_are_errors(legend, words):
    assert words in error_of("S~G", legend).message


@needs_engine
def test_world_errors_render_with_file_line_col_through_the_loader():
    text = "% a world\ngrid {\n#####\n#S.%#\n#####\n}\n"
    with pytest.raises(WorldError) as info:
        crl.parse(text, source="w.crl")
    shown = str(info.value)
    assert shown.startswith("w.crl:4:4: error[world_error]: character '%' has no meaning")
    assert "#S.%#" in shown and 'legend "%" pred.' in shown


def test_decoding_and_dynamics_facts_of_a_million_cells_take_well_under_two_seconds():
    text = gridgen.open_map(1000, keys=4, seed=3)
    began = time.process_time()  # CPU time: the test machine may be busy with other work
    w = world_of(text)
    rows = facts(w, ["floor", "door", "key", "key_bit", "start", "goal"])
    elapsed = time.process_time() - began
    assert (w.width, w.height) == (1000, 1000) and len(rows) > 700_000
    assert elapsed < 2.0, f"{elapsed:.2f}s"


# --- facts ------------------------------------------------------------------------------------

def test_the_fact_vocabulary_of_a_small_map():
    w = world_of("S#b\naBG\n~", {"~": "lava"})
    got = {(pred, args) for pred, args, _ in facts(w)}
    cells = {(0, 0), (2, 0), (0, 1), (1, 1), (2, 1), (0, 2)}
    expected = {("size", (3, 3))}
    expected |= {("cell", c) for c in cells} | {("floor", c) for c in cells - {(1, 1)}}
    expected |= {("wall", c) for c in {(1, 0), (1, 2), (2, 2)}}
    expected |= {("start", (0, 0)), ("goal", (2, 1)), ("key", ("b", 2, 0)), ("key", ("a", 0, 1)),
                 ("door", ("b", 1, 1)), ("key_bit", ("a", 1)), ("key_bit", ("b", 2)), ("lava", (0, 2))}
    assert got == expected
    assert len(facts(w)) == len(expected)
    assert {pred for pred, _, _ in facts(w)} == set(VOCABULARY) - {"agent"} | {"lava"}


def test_key_bits_follow_the_alphabetical_order_of_key_and_door_letters():
    w = world_of("SdQ.b")
    assert relations(w, ["key_bit"]) == {"key_bit": [("b", 1), ("d", 2), ("q", 4)]}


def test_fact_spans_are_the_character_for_special_cells_and_the_row_otherwise():
    w = decode("S.\n.G", origin(line=10))
    spans = {(pred, args): span for pred, args, span in facts(w)}
    assert (spans[("start", (0, 0))].line, spans[("start", (0, 0))].col) == (10, 1)
    assert (spans[("goal", (1, 1))].line, spans[("goal", (1, 1))].col) == (11, 2)
    assert spans[("floor", (0, 1))] == w.rows[1]
    assert spans[("size", (2, 2))] == w.rows[0]


def test_facts_can_be_limited_to_the_predicates_a_program_needs():
    w = world_of("S.aA.G")
    assert {pred for pred, _, _ in facts(w, ["floor", "key"])} == {"floor", "key"}
    assert relations(w, ["door"]) == {"door": [("a", 3, 0)]}


@given(gridgen.maps(lava=True), st.sets(st.sampled_from([*VOCABULARY, "lava"])) | st.none())
def test_relations_are_the_facts_without_their_spans(text, preds):
    # relations() builds the per-cell rows on a path of its own (no triple per fact): the same
    # predicates, in the same order, with the same rows in the same order as facts() gives.
    w = world_of(text, {"~": "lava"})
    expected: dict[str, list] = {}
    for pred, args, _span in facts(w, preds):
        expected.setdefault(pred, []).append(args)
    got = relations(w, preds)
    assert list(got) == list(expected) and got == expected


def test_a_world_built_by_hand_draws_itself():
    w = World(3, 2, frozenset({(1, 1)}), (0, 0), frozenset({(2, 1)}), keys={(1, 0): "a"},
              doors={(0, 1): "a"}, legend={(2, 0): "lava"}, symbols={"~": "lava"})
    assert w.drawing == ("Sa~", "A#G")
    assert {pred for pred, _, _ in facts(w)} == set(VOCABULARY) - {"agent"} | {"lava"}


# --- pictures ---------------------------------------------------------------------------------

def test_text_picture_draws_arrows_and_keeps_special_cells():
    w = world_of("S.a\n#.A\n..G")
    path = [(0, 0), (1, 0), (2, 0), (1, 0), (1, 1), (1, 2), (2, 2)]
    assert render_text(w, path) == "S+a\n#↓A\n.→G"
    assert render_text(w) == "S.a\n#.A\n..G"


def test_path_positions_must_be_adjacent():
    with pytest.raises(ValueError, match="jumps"):
        moves_of([(0, 0), (2, 0)])


def test_events_are_first_pickups_and_first_door_passages():
    w = world_of("SaAa.\n....G")
    path = [(0, 0), (1, 0), (2, 0), (3, 0), (2, 0), (3, 0), (4, 0), (4, 1)]
    assert events(w, path) == ([(1, 0)], [(2, 0)])


SVG = "{http://www.w3.org/2000/svg}"


def test_svg_is_a_standalone_svg_document_with_path_markers_and_legend():
    w = dataclasses.replace(world_of("S.a~\n#.A.\n..G.", {"~": "lava"}), blocked=frozenset({(3, 0)}))
    path = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]
    pickups, openings = events(w, path)
    svg = render_svg(w, path, pickups, openings)
    assert svg.startswith('<?xml version="1.0"')
    root = ET.fromstring(svg.encode("utf-8"))
    assert root.tag == f"{SVG}svg" and root.get("version") == "1.1"
    (polyline,) = root.iter(f"{SVG}polyline")
    assert len(polyline.get("points").split()) == len(path)
    labels = [t.text for t in root.iter(f"{SVG}text")]
    for label in ("wall", "floor", "start S", "goal G", "key (a-z)", 'lava "~"', "path", "key picked up",
                  "door passed", "blocked by the world's rules"):
        assert label in labels
    assert {"S", "G", "a", "A"} <= set(labels)


def test_svg_without_a_path_and_of_a_big_world_parse():
    assert "<polyline" not in render_svg(world_of("S.G"))
    big = world_of(gridgen.maze_map(201, keys=2, seed=4))
    root = ET.fromstring(render_svg(big).encode("utf-8"))
    assert int(root.get("width")) < 1000


# --- the shipped dynamics ----------------------------------------------------------------------

def test_dynamics_parts_split_the_file_and_keep_line_numbers():
    whole = dynamics_source()
    reach, plan = dynamics_source(("reach",)), dynamics_source(("plan",))
    assert whole.count("\n") == reach.count("\n") == plan.count("\n")
    assert "reached(X, Y2)" in reach and "at(X" not in reach
    assert "plan_goal" in plan and "reached(" not in plan.split("% Part plan")[1]
    with pytest.raises(ValueError):
        dynamics_source(("walk",))


def test_every_dynamics_rule_has_a_comment_saying_what_it_means():
    lines = dynamics_source().split("\n")
    for i, line in enumerate(lines):
        if ":-" in line and not line.startswith("%"):
            assert lines[i - 1].startswith("% "), f"rule on line {i + 1} has no comment: {line}"


def program_of(map_text: str, rules: str = "", legend: str = ""):
    return crl.parse(f"grid {{\n{map_text}\n}}\n{legend}\n{rules}\n", source="world.crl")


def plan_of(model) -> list[tuple[int, int]] | None:
    """The positions of the shortest plan the model proves, read off plan_goal proofs."""
    best = None
    for fact in sorted(model.facts("plan_goal")):
        nodes = model.proof("plan_goal(%d, %d, %d)" % fact).to_json()["nodes"]
        node, positions = nodes[-1], []
        while True:
            if node["fact"]["pred"] == "at":
                positions.append(tuple(node["fact"]["args"][:2]))
            ats = [nodes[i] for i in node.get("premises", []) if nodes[i]["fact"]["pred"] == "at"]
            if not ats:
                break
            node = ats[0]
        positions.reverse()
        if best is None or len(positions) < len(best):
            best = positions
    return best


def hooks(map_text: str, char: str) -> set[tuple[int, int]]:
    return {(x, y) for y, row in enumerate(bfs.read_map(map_text).rows) for x, c in enumerate(row) if c == char}


SHIPPED = sorted(WORLDS.glob("*.crl"))


@needs_engine
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_worlds_have_the_plan_length_their_comment_states(path):
    text = path.read_text(encoding="utf-8")
    stated = re.search(r"^% Expected optimal plan length: (\d+|none)", text, flags=re.M).group(1)
    grid, legend = bfs.grid_block(text)
    blocked, no_move = bfs.hooks_of(text, grid)
    reference = bfs.solve(grid, blocked, no_move, legend)
    program = crl.load(path)
    model = crl.evaluate(program)
    plan = plan_of(model)
    if stated == "none":
        assert not reference.solvable and plan is None and not model.facts("goal_reached")
        return
    assert reference.length == int(stated)
    assert bool(model.facts("goal_reached"))
    assert len(plan) - 1 == reference.length
    assert model.facts("blocked") == blocked and model.facts("no_move") == no_move
    world = dataclasses.replace(program.world, blocked=frozenset(model.facts("blocked")),
                                forbidden=frozenset(model.facts("no_move")))
    replay = Simulator(world).replay(moves_of(plan))
    assert replay.reached_goal and not replay.invalid and replay.moves_used == reference.length


@needs_engine
def test_the_world_rules_change_the_plan():
    lava = (WORLDS / "lava.crl").read_text(encoding="utf-8")
    assert len(plan_of(crl.evaluate(crl.parse(lava)))) - 1 == 14
    without = lava.replace("blocked(X, Y) :- lava(X, Y).", "")
    assert len(plan_of(crl.evaluate(crl.parse(without)))) - 1 == 8
    oneway = (WORLDS / "oneway.crl").read_text(encoding="utf-8")
    without = re.sub(r"^no_move.*$", "", oneway, flags=re.M)
    assert len(plan_of(crl.evaluate(crl.parse(without)))) - 1 == 8


def evaluate_part(part: str, text: str):
    """Evaluate one part of the shipped dynamics on a map's facts, added through the API."""
    program = crl.parse(dynamics_source((part,)), source="dynamics.crl")
    for pred, rows in relations(world_of(text)).items():
        program.add_facts(pred, rows)
    return crl.evaluate(program, proofs=False)


@needs_engine
def test_goal_reached_exactly_when_the_reference_bfs_solves_on_240_worlds():
    disagreements = [seed for seed in range(240)
                     if bool(evaluate_part("reach", gridgen.small_map(seed)).facts("goal_reached"))
                     != bfs.solve(gridgen.small_map(seed)).solvable]
    assert disagreements == []


@needs_engine
def test_plan_goal_exactly_when_the_reference_bfs_solves_on_80_worlds():
    disagreements = [seed for seed in range(1000, 1080)
                     if bool(evaluate_part("plan", gridgen.small_map(seed)).facts("plan_goal"))
                     != bfs.solve(gridgen.small_map(seed)).solvable]
    assert disagreements == []


@needs_engine
@settings(max_examples=30, deadline=None)
@given(gridgen.maps())
def test_states_and_reached_cells_equal_the_reference(text):
    model = crl.evaluate(program_of(text), proofs=False)
    assert model.facts("at") == bfs.reachable_states(text)
    cells, keys = bfs.monotone_closure(text)
    assert model.facts("reached") == cells
    assert model.facts("has_key") == {(k,) for k in keys}


@needs_engine
@settings(max_examples=30, deadline=None)
@given(gridgen.maps())
def test_plans_are_shortest_and_replay_in_the_simulator(text):
    model = crl.evaluate(program_of(text))
    reference = bfs.solve(text)
    plan = plan_of(model)
    assert (plan is not None) == reference.solvable
    if plan is not None:
        assert len(plan) - 1 == reference.length
        replay = Simulator(world_of(text)).replay(moves_of(plan))
        assert replay.reached_goal and not replay.invalid and replay.path == plan


@needs_engine
@settings(max_examples=25, deadline=None)
@given(gridgen.maps(lava=True))
def test_blocked_cells_from_world_rules_match_the_reference(text):
    model = crl.evaluate(program_of(text, "blocked(X, Y) :- lava(X, Y).", 'legend "~" lava.'), proofs=False)
    blocked = frozenset(hooks(text, "~"))
    assert model.facts("at") == bfs.reachable_states(text, blocked=blocked, legend={"~"})
    assert bool(model.facts("goal_reached")) == bfs.solve(text, blocked=blocked, legend={"~"}).solvable


ONE_WAY = """
no_move(X, Y, up) :- east(X, Y).
no_move(X, Y, down) :- east(X, Y).
no_move(X, Y, left) :- east(X, Y).
"""


@needs_engine
@settings(max_examples=25, deadline=None)
@given(gridgen.maps(lava=True))
def test_one_way_cells_match_the_reference_and_gamma_over_approximates(text):
    text = text.replace("~", ">")
    model = crl.evaluate(program_of(text, ONE_WAY, 'legend ">" east.'), proofs=False)
    no_move = frozenset((x, y, d) for x, y in hooks(text, ">") for d in ("up", "down", "left"))
    assert model.facts("at") == bfs.reachable_states(text, no_move=no_move, legend={">"})
    solvable = bfs.solve(text, no_move=no_move, legend={">"}).solvable
    assert bool(model.facts("plan_goal")) == solvable
    # Gamma forgets where keys were picked up, so one-way cells make it an over-approximation.
    assert not solvable or model.facts("goal_reached")


@needs_engine
def test_dynamics_with_added_facts_equal_the_loader():
    text = gridgen.small_map(11, keys=2)
    by_loader = crl.evaluate(program_of(text), proofs=False).relations()
    program = crl.parse(dynamics_source(), source="dynamics.crl")
    for pred, rows in relations(world_of(text)).items():
        program.add_facts(pred, rows)
    by_hand = crl.evaluate(program, proofs=False).relations()
    for pred in ("reached", "has_key", "goal_reached", "at", "plan_goal"):
        assert by_hand.get(pred, set()) == by_loader.get(pred, set()), pred


@needs_engine
def test_plan_proofs_are_valid_and_constructive():
    model = crl.evaluate(crl.load(WORLDS / "paper.crl"))
    (goal,) = model.facts("plan_goal")
    result = crl.check(model.proof("plan_goal(%d, %d, %d)" % goal).to_json())
    assert result.valid and result.constructive


@settings(max_examples=60, deadline=None)
@given(st.lists(st.text("#.Sa~é", min_size=0, max_size=7), min_size=1, max_size=6),
       st.lists(st.one_of(st.tuples(st.integers(-1, 8), st.integers(-1, 7)),
                          st.tuples(st.floats(-1, 8).map(round).map(float), st.integers(-1, 7)),
                          st.tuples(st.booleans(), st.booleans())), max_size=40))
def test_walls_read_from_a_drawing_are_the_set_of_its_wall_cells(rows, asked):
    # A naive reference: every `#`, as a frozenset. `Walls` answers from the drawing, then (after a
    # quarter of the map's cells in questions) from the frozenset it builds: the same answers either way.
    from crl.grid.world import Walls

    reference = frozenset((x, y) for y, row in enumerate(rows) for x, c in enumerate(row) if c == "#")
    walls = Walls(tuple(rows))
    assert len(walls) == len(reference)
    for cell in asked + asked:
        assert (cell in walls) == (cell in reference), cell
    assert "not a cell" not in walls and (1,) not in walls
    with pytest.raises(TypeError):  # unhashable, as the frozenset says
        [0, 0] in walls  # noqa: B015
    assert walls == reference and reference == walls and hash(walls) == hash(reference)
    other = {(0, 0), (9, 9)}
    for method in ("union", "intersection", "difference", "symmetric_difference", "issubset", "issuperset"):
        assert getattr(walls, method)(other) == getattr(reference, method)(other), method
    assert walls.copy() == reference
    assert sorted(walls) == sorted(reference) and (walls | {(9, 9)}) == reference | {(9, 9)}
