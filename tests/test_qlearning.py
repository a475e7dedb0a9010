"""The Q-learning baseline and the experiment harness, checked against the simulator.

The planner used here is a plain breadth-first search written in this file, so these tests
depend on neither the engine nor the lead's planner; `compare` must not trust it either.
"""

from __future__ import annotations

import dataclasses
import io
import json
import re
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

import pytest

from crl.errors import UsageError, WorldError
from crl.grid import MOVES, Simulator, World
from crl.planning.experiment import compare, render_table, shortest_length, table_rows, to_json
from crl.planning.progress import ProgressBar
from crl.planning.qlearning import QConfig, stable_episode, train

ROOT = Path(__file__).resolve().parent.parent


def world_of(drawing: str, **extra) -> World:
    """A World from a map drawn with the contract's characters (walls pad short rows)."""
    lines = drawing.strip("\n").split("\n")
    height, width = len(lines), max(len(line) for line in lines)
    walls, goals, keys, doors, start = set(), set(), {}, {}, None
    for y, line in enumerate(lines):
        for x in range(width):
            char = line[x] if x < len(line) else "#"
            if char == "#":
                walls.add((x, y))
            elif char == "S":
                start = (x, y)
            elif char == "G":
                goals.add((x, y))
            elif char.islower():
                keys[(x, y)] = char
            elif char.isupper():
                doors[(x, y)] = char.lower()
    return World(width, height, frozenset(walls), start, frozenset(goals), keys=keys, doors=doors, **extra)


TINY = world_of("""
######
#S..G#
#.##.#
#....#
######
""")

# The only way to the goal is door A; its key lies behind the start, so an agent that heads
# for the goal first walks into the locked door.
FETCH = world_of("""
#########
#a..S.AG#
#########
""")

# Both keys are needed, in order: a opens A, behind which lies b, which opens B.
CHAIN = world_of("""
##########
#S..#..b.#
#.a.A....#
#...#....#
#######B##
#........#
#......G.#
##########
""")


@dataclasses.dataclass
class Plan:
    moves: list[str]
    length: int
    seconds: float
    justified: bool = False


def bfs_planner(world) -> Plan:
    """A shortest plan by breadth-first search over simulator states."""
    began = time.perf_counter()
    simulator = Simulator(world)
    start = simulator.reset()
    came = {start: None}
    frontier = deque([start])
    while frontier:
        state = frontier.popleft()
        if state.pos in world.goals:
            moves = []
            while came[state] is not None:
                state, move = came[state]
                moves.append(move)
            moves.reverse()
            return Plan(moves, len(moves), time.perf_counter() - began)
        for move in MOVES:
            following, valid, _ = simulator.step(state, move)
            if valid and following not in came:
                came[following] = (state, move)
                frontier.append(following)
    raise AssertionError("no plan")


def test_shortest_length_is_the_bfs_optimum():
    assert shortest_length(TINY) == 3
    assert shortest_length(FETCH) == 3 + 6
    assert shortest_length(CHAIN) == len(bfs_planner(CHAIN).moves) == 13
    without_keys = dataclasses.replace(CHAIN, walls=CHAIN.walls | set(CHAIN.doors))
    assert shortest_length(without_keys) is None
    assert shortest_length(world_of("#S#A#G#\n#a#####")) is None


@pytest.mark.parametrize("world", [TINY, FETCH, CHAIN], ids=["tiny", "fetch", "chain"])
def test_default_agent_learns_the_optimal_plan(world):
    optimum = shortest_length(world)
    run = train(world, QConfig(), optimal_length=optimum)
    assert run.final_length == optimum
    assert run.stable_episode is not None and run.stable_episode < QConfig().episodes
    replay = Simulator(world).replay(run.final_moves)
    assert replay.reached_goal and not replay.invalid and len(replay.path) - 1 == optimum
    assert all(run.greedy_optimal[run.stable_episode - 1:])


def test_same_seed_same_run_and_different_seeds_differ():
    config = QConfig(episodes=300, seed=7)
    first = train(CHAIN, config, optimal_length=shortest_length(CHAIN))
    again = train(CHAIN, config, optimal_length=shortest_length(CHAIN))
    other = train(CHAIN, dataclasses.replace(config, seed=8), optimal_length=shortest_length(CHAIN))
    assert first == again
    assert first.steps == again.steps and first.visits == again.visits
    assert first.steps != other.steps


def test_run_does_not_touch_global_random_state():
    import random

    random.seed(1)
    expected = random.random()
    random.seed(1)
    train(TINY, QConfig(episodes=50), optimal_length=3)
    assert random.random() == expected


def test_runs_are_identical_across_processes_and_hash_seeds():
    program = (
        "import json, sys\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "from tests.test_qlearning import CHAIN\n"
        "from crl.planning.qlearning import QConfig, train\n"
        "run = train(CHAIN, QConfig(episodes=200, seed=3), optimal_length=13)\n"
        "print(json.dumps([run.steps, run.invalid, run.stable_episode, run.final_moves,\n"
        "                  sorted(run.visits.items()), run.invalid_reasons]))\n"
    )
    outputs = set()
    for hash_seed in ("1", "2"):
        done = subprocess.run([sys.executable, "-c", program, str(ROOT)], capture_output=True, text=True,
                              check=True, env={"PYTHONHASHSEED": hash_seed, "PATH": ""}, cwd=ROOT)
        outputs.add(done.stdout)
    assert len(outputs) == 1


def test_invalid_actions_are_counted_including_locked_doors():
    config = QConfig(episodes=200, visit_episodes=200)
    run = train(FETCH, config, optimal_length=shortest_length(FETCH))
    assert run.total_invalid == sum(run.invalid) == sum(run.invalid_reasons.values()) > 0
    assert run.invalid_reasons.get("locked", 0) > 0
    # Every invalid move was tried from some cell; over the watched episodes they add up.
    assert sum(run.bumps.values()) == run.total_invalid
    # The locked-door bumps are tried from the cell left of the door.
    door = next(iter(FETCH.doors))
    assert run.bumps.get((door[0] - 1, door[1]), 0) >= run.invalid_reasons["locked"]
    # One visit for the start of each episode, one per move.
    assert sum(run.visits.values()) == run.total_steps + config.episodes


def test_an_invalid_move_costs_a_step_and_leaves_the_agent_in_place():
    corridor = world_of("#S.G#")  # one row: up and down leave the map, left of S is a wall
    run = train(corridor, QConfig(episodes=1, epsilon_start=1.0, epsilon_end=1.0, max_steps=500, seed=2),
                optimal_length=2)
    assert run.reached == (True,)
    assert set(run.invalid_reasons) <= {"edge", "wall"} and run.total_invalid > 0
    # Valid moves go one cell left or right; the goal is two cells right of the start. Had an
    # invalid move displaced the agent, this parity would break.
    valid = run.steps[0] - run.total_invalid
    assert valid >= 2 and (valid - 2) % 2 == 0


def test_stable_episode_is_the_start_of_the_final_run_of_successes():
    assert stable_episode([False, True, None, False, True, None, True]) == 5
    assert stable_episode([True, True]) == 1
    assert stable_episode([True, False]) is None
    assert stable_episode([None, None]) is None


def test_evaluating_every_k_episodes_bounds_the_stable_episode():
    optimum = shortest_length(CHAIN)
    every = train(CHAIN, QConfig(episodes=400), optimal_length=optimum)
    sparse = train(CHAIN, QConfig(episodes=400, eval_every=10), optimal_length=optimum)
    assert every.steps == sparse.steps  # evaluation does not change training
    assert sparse.greedy_optimal.count(None) == 400 - 40
    assert every.stable_episode <= sparse.stable_episode < every.stable_episode + 10


def test_bad_configuration_is_a_usage_error():
    with pytest.raises(UsageError) as caught:
        QConfig(alpha=0.0, episodes=0)
    assert caught.value.code == "bad_config"
    assert "alpha" in str(caught.value) and "episodes" in str(caught.value)


def test_compare_measures_the_planner_instead_of_trusting_it():
    comparison = compare(FETCH, bfs_planner, QConfig(episodes=100), seeds=(0, 1))
    assert comparison.planner.invalid == 0 and comparison.planner.reached_goal
    assert comparison.planner.length == comparison.optimum

    def clumsy(world):
        plan = bfs_planner(world)
        return Plan(["up"] + plan.moves, plan.length, plan.seconds, justified=True)

    measured = compare(FETCH, clumsy, QConfig(episodes=20), seeds=(0,))
    data = to_json(measured)
    assert data["planner"]["invalid_actions"] == 1
    assert data["planner"]["invalid_by_reason"] == {"wall": 1}
    assert data["planner"]["claimed_length"] == comparison.optimum
    assert data["planner"]["plan_length"] == comparison.optimum + 1
    assert data["planner"]["optimal"] is False


def test_compare_refuses_a_world_without_a_reachable_goal():
    with pytest.raises(WorldError) as caught:
        compare(world_of("#S#G#"), bfs_planner, QConfig(episodes=5), seeds=(0,))
    assert caught.value.code == "unreachable_goal"


NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def _numbers(text: str) -> list[float]:
    return [float(n) for n in NUMBER.findall(text)]


def _spread_numbers(spread: dict) -> list[float]:
    return [spread[k] for k in ("mean", "stdev", "min", "max") if spread[k] is not None]


def test_table_shows_exactly_the_json_numbers():
    comparison = compare(CHAIN, bfs_planner, QConfig(episodes=300), seeds=(0, 1, 2), label="chain")
    data = to_json(comparison)
    json.dumps(data)  # plain JSON values only
    table = render_table(comparison)
    body = {line.split("|")[1].strip(): line for line in table.splitlines()[4:]}
    plan, learn, optimum, runs = data["planner"], data["qlearning"], data["optimum"], len(data["seeds"])

    def cells(measure):
        _, _, planner, learner, _ = body[measure].split("|")
        return _numbers(planner), _numbers(learner)

    assert cells("invalid actions") == ([plan["invalid_actions"]], _spread_numbers(learn["invalid_actions"]))
    assert cells("of which into locked doors") == ([plan["locked_door_attempts"]],
                                                   _spread_numbers(learn["locked_door_attempts"]))
    stable = learn["episodes_until_stable"]
    assert cells("episodes until stable policy") == ([0], _spread_numbers(stable) + [stable["never"], runs])
    final = learn["final_plan_length"]
    assert cells("final plan length / optimum") == (
        [plan["plan_length"], optimum], _spread_numbers(final) + [optimum, final["optimal_seeds"], runs])
    assert cells("moves made in the world") == ([plan["moves_made"]], _spread_numbers(learn["moves_made"]))
    assert cells("wall time (s)") == ([plan["seconds"]], _spread_numbers(learn["seconds"]))
    assert "| no " in body["each action justified?"]
    assert _numbers(table.splitlines()[0]) == [optimum]
    assert len(table_rows(data)) == len(body)


def test_progress_bar_draws_only_on_a_terminal():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    quiet, loud = io.StringIO(), Terminal()
    for stream in (quiet, loud):
        with ProgressBar(stream, "q-learning") as bar:
            compare(TINY, bfs_planner, QConfig(episodes=10), seeds=(0, 1), progress=bar)
    assert quiet.getvalue() == ""
    assert "100% 20/20" in loud.getvalue() and loud.getvalue().endswith("\n")


def test_paper_world_converges_with_the_defaults():
    text = (ROOT / "worlds" / "paper.crl").read_text(encoding="utf-8")
    drawing = re.search(r"grid \{\n(.*?)\n\}", text, re.S).group(1)
    expected = int(re.search(r"Expected optimal plan length: (\d+)", text).group(1))
    world = world_of(drawing)
    assert shortest_length(world) == expected
    run = train(world, QConfig(), optimal_length=expected)
    assert run.final_length == expected and run.stable_episode is not None


def test_figures_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    from crl.planning.figures import learning_curve, map_and_heatmap, write_figures

    comparison = compare(CHAIN, bfs_planner, QConfig(episodes=150, visit_episodes=30), seeds=(0, 1), label="chain")
    curve = learning_curve(comparison, tmp_path / "curve.png")
    run = comparison.runs[0]
    heat = map_and_heatmap(CHAIN, comparison.planner.path, run.visits, tmp_path / "sub" / "map.png",
                           bumps=run.bumps, episodes=30)
    written = write_figures(comparison, CHAIN, tmp_path / "all")
    for path in [curve, heat, *written]:
        data = Path(path).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 10_000


def test_missing_matplotlib_says_what_to_install(monkeypatch):
    import builtins

    from crl.planning import figures

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    comparison = compare(TINY, bfs_planner, QConfig(episodes=5), seeds=(0,))
    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    with pytest.raises(UsageError) as caught:
        figures.learning_curve(comparison, "unused.png")
    assert "pip install 'crl[plot]'" in str(caught.value)


def test_planning_modules_pass_their_doctests():
    import doctest

    from crl.planning import experiment, figures, qlearning

    for module in (qlearning, experiment, figures):
        failed, _attempted = doctest.testmod(module)
        assert failed == 0, module.__name__
    assert doctest.testmod(qlearning).attempted > 0 and doctest.testmod(experiment).attempted > 0
