"""The experiment of the paper: the constructive planner against Q-learning, measured.

Owns: `compare` (run a planner once and Q-learning over several seeds on one world),
`Comparison` (everything both did), `to_json` (its numbers) and `render_table` (the same
numbers as the paper's table, side by side), `shortest_length` (the optimum, found by a
breadth-first search in the simulator).
Does not own: the planner (the caller passes it in), the learner (`qlearning`), pictures
(`figures`), progress on a terminal (`progress`), or loading a world from a file.

Invariant: nothing about either agent is assumed. The planner's moves are replayed in
`crl.grid.Simulator` to count its invalid actions and to see that it reaches a goal; the
optimum both are judged against comes from a breadth-first search in that same simulator,
not from the planner; and `render_table` prints only numbers taken from `to_json`.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from crl.errors import UsageError, WorldError, plural
from crl.grid import MOVES, Simulator
from crl.planning.qlearning import QConfig, QResult, train


class PlannerResult(Protocol):
    """What `compare` needs from a planner's answer (the planner's own result type fits).

    `justified` may be left out: a plan without it counts as justified when it carries a
    `proof` and one entry of `steps` (a move with its reason) per move.
    """

    moves: Sequence[str]
    length: int
    seconds: float


Planner = Callable[[object], PlannerResult]
"""A planner: world -> PlannerResult."""


@dataclass(frozen=True)
class PlannerRun:
    """The planner's plan as the simulator saw it.

    `length` is the number of moves the simulator replayed (up to the first goal reached);
    `claimed_length` is what the planner said. `seconds` is the wall time of the planner call
    measured here; `reported_seconds` is the planner's own figure. `path` is the start and
    the cell after every move.
    """

    moves: tuple[str, ...]
    length: int
    claimed_length: int
    invalid: int
    invalid_reasons: dict[str, int]
    reached_goal: bool
    path: tuple[tuple[int, int], ...]
    seconds: float
    reported_seconds: float
    justified: bool


@dataclass(frozen=True)
class Comparison:
    """One world, one planner run and one Q-learning run per seed."""

    label: str
    optimum: int
    planner: PlannerRun
    config: QConfig
    seeds: tuple[int, ...]
    runs: tuple[QResult, ...]


def shortest_length(world) -> int | None:
    """The fewest moves from the start to a goal in the simulator, or None if none is reachable.

    A breadth-first search over simulator states (position, keys held), independent of the
    planner and of the rules.

    >>> from crl.grid import World
    >>> shortest_length(World(4, 2, frozenset({(1, 0)}), (0, 0), frozenset({(2, 0)})))
    4
    """
    simulator = Simulator(world)
    start = simulator.reset()
    if start.pos in world.goals:
        return 0
    depth = {start: 0}
    frontier = deque([start])
    while frontier:
        state = frontier.popleft()
        for move in MOVES:
            following, valid, _reason = simulator.step(state, move)
            if not valid or following in depth:
                continue
            if following.pos in world.goals:
                return depth[state] + 1
            depth[following] = depth[state] + 1
            frontier.append(following)
    return None


def run_planner(world, planner: Planner) -> PlannerRun:
    """Call `planner` on `world`, time it, and replay its moves in the simulator."""
    began = time.perf_counter()
    plan = planner(world)
    seconds = time.perf_counter() - began
    moves = tuple(plan.moves)
    replay = Simulator(world).replay(moves)
    used = len(replay.path) - 1
    reasons: dict[str, int] = {}
    for _index, _move, reason in replay.invalid:
        reasons[reason] = reasons.get(reason, 0) + 1
    return PlannerRun(
        moves=moves,
        length=used,
        claimed_length=plan.length,
        invalid=len(replay.invalid),
        invalid_reasons=dict(sorted(reasons.items())),
        reached_goal=replay.reached_goal,
        path=tuple(replay.path),
        seconds=seconds,
        reported_seconds=float(plan.seconds),
        justified=_justified(plan, moves),
    )


def _justified(plan, moves: tuple[str, ...]) -> bool:
    """Whether the plan says it is justified, or else carries a proof and a step per move."""
    said = getattr(plan, "justified", None)
    if said is not None:
        return bool(said)
    return getattr(plan, "proof", None) is not None and len(getattr(plan, "steps", ())) == len(moves)


def compare(world, planner: Planner, config: QConfig = QConfig(), seeds: Sequence[int] = (0, 1, 2, 3, 4),
            *, label: str = "", progress: Callable[[int, int], None] | None = None) -> Comparison:
    """Run `planner` once and Q-learning once per seed (`config` with that seed) on `world`.

    Q-learning is judged against the breadth-first optimum. `progress(done, total)` counts
    episodes over all seeds. Raises WorldError if no goal is reachable: there is nothing to
    compare then.

    >>> from types import SimpleNamespace
    >>> from crl.grid import World
    >>> world = World(3, 1, frozenset(), (0, 0), frozenset({(2, 0)}))
    >>> planner = lambda w: SimpleNamespace(moves=["right", "right"], length=2, seconds=0.0, justified=True)
    >>> result = compare(world, planner, QConfig(episodes=20), seeds=(0, 1))
    >>> result.optimum, result.planner.invalid, [run.final_length for run in result.runs]
    (2, 0, [2, 2])
    """
    optimum = shortest_length(world)
    if optimum is None:
        raise WorldError("no goal is reachable from the start, so there is no plan to compare",
                         hint="check the map: every door's key must be reachable before the door",
                         code="unreachable_goal")
    planned = run_planner(world, planner)
    seeds = tuple(seeds)
    if not seeds:
        raise UsageError("compare needs at least one seed", code="bad_config")
    runs = []
    for index, seed in enumerate(seeds):
        tick = None
        if progress is not None:
            def tick(done, total, _before=index * config.episodes):
                progress(_before + done, len(seeds) * total)
        runs.append(train(world, dataclasses.replace(config, seed=seed), optimal_length=optimum, progress=tick))
    return Comparison(label=label, optimum=optimum, planner=planned, config=config, seeds=seeds, runs=tuple(runs))


def _spread(values: Sequence[float], digits: int = 1) -> dict:
    """mean, stdev (sample; None below two values), min, max; all None when empty.

    >>> _spread([3, 4, 8])
    {'mean': 5.0, 'stdev': 2.6, 'min': 3, 'max': 8}
    """
    if not values:
        return {"mean": None, "stdev": None, "min": None, "max": None}

    def rounded(value):
        return round(value, digits) if isinstance(value, float) else value

    return {
        "mean": round(statistics.fmean(values), digits),
        "stdev": round(statistics.stdev(values), digits) if len(values) > 1 else None,
        "min": rounded(min(values)),
        "max": rounded(max(values)),
    }


def to_json(comparison: Comparison) -> dict:
    """The comparison's numbers, as plain JSON values (what `render_table` prints).

    Wall times are in seconds, rounded to 4 decimals; means and standard deviations over
    seeds are rounded to 1 decimal. The planner's "episodes until stable policy" is 0: it
    needs no episode of experience, its first episode is already optimal (the paper writes
    this as "1 episode", counting the episode it runs).
    """
    planner, runs = comparison.planner, comparison.runs
    stable = [run.stable_episode for run in runs if run.stable_episode is not None]
    finals = [run.final_length for run in runs if run.final_length is not None]
    config = dataclasses.asdict(comparison.config)
    del config["seed"]
    return {
        "world": comparison.label,
        "optimum": comparison.optimum,
        "seeds": list(comparison.seeds),
        "config": config,
        "planner": {
            "invalid_actions": planner.invalid,
            "locked_door_attempts": planner.invalid_reasons.get("locked", 0),
            "invalid_by_reason": planner.invalid_reasons,
            "reached_goal": planner.reached_goal,
            "episodes_until_stable": 0,
            "plan_length": planner.length,
            "claimed_length": planner.claimed_length,
            "optimal": planner.reached_goal and planner.length == comparison.optimum,
            "moves_made": planner.length,
            "seconds": round(planner.seconds, 4),
            "justified": planner.justified,
        },
        "qlearning": {
            "episodes": comparison.config.episodes,
            "invalid_actions": _spread([run.total_invalid for run in runs]),
            "locked_door_attempts": _spread([run.invalid_reasons.get("locked", 0) for run in runs]),
            "invalid_by_reason": {reason: round(statistics.fmean(run.invalid_reasons.get(reason, 0) for run in runs), 1)
                                  for reason in sorted({r for run in runs for r in run.invalid_reasons})},
            "episodes_until_stable": {**_spread(stable), "never": len(runs) - len(stable)},
            "final_plan_length": {**_spread(finals), "optimal_seeds": finals.count(comparison.optimum),
                                  "failed_seeds": len(runs) - len(finals)},
            "moves_made": _spread([run.total_steps for run in runs]),
            "seconds": _spread([run.seconds for run in runs], 4),
            "justified": False,
            "per_seed": [
                {"seed": seed, "invalid_actions": run.total_invalid, "invalid_by_reason": run.invalid_reasons,
                 "episodes_until_stable": run.stable_episode,
                 "first_goal_episode": run.first_goal_episode, "final_plan_length": run.final_length,
                 "moves_made": run.total_steps, "seconds": round(run.seconds, 4)}
                for seed, run in zip(comparison.seeds, runs)
            ],
        },
    }


def _number(value) -> str:
    if value is None:
        return "n/a"
    return str(value)


def _cell(spread: dict) -> str:
    """`mean ± stdev (min .. max)`, or `n/a` for a spread of nothing."""
    if spread["mean"] is None:
        return "n/a"
    text = _number(spread["mean"])
    if spread["stdev"] is not None:
        text += f" ± {_number(spread['stdev'])}"
    return text + f" (min {_number(spread['min'])}, max {_number(spread['max'])})"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def table_rows(data: dict) -> list[tuple[str, str, str]]:
    """The table's rows (measure, planner, Q-learning), built from `to_json` output only."""
    plan, learn, optimum = data["planner"], data["qlearning"], data["optimum"]
    runs = len(data["seeds"])
    stable, final = learn["episodes_until_stable"], learn["final_plan_length"]
    planner_length = f"{plan['plan_length']} / {optimum}"
    if not plan["reached_goal"]:
        planner_length += " (goal not reached)"
    learned_length = f"{_cell(final)} / {optimum}; optimal in {final['optimal_seeds']} of {plural(runs, 'seed')}"
    if final["failed_seeds"]:
        learned_length += f", no goal in {final['failed_seeds']}"
    return [
        ("invalid actions", _number(plan["invalid_actions"]), _cell(learn["invalid_actions"])),
        ("  of which into locked doors", _number(plan["locked_door_attempts"]), _cell(learn["locked_door_attempts"])),
        ("episodes until stable policy", _number(plan["episodes_until_stable"]),
         f"{_cell(stable)}; never stable in {stable['never']} of {plural(runs, 'seed')}"),
        ("final plan length / optimum", planner_length, learned_length),
        ("moves made in the world", _number(plan["moves_made"]), _cell(learn["moves_made"])),
        ("wall time (s)", _number(plan["seconds"]), _cell(learn["seconds"])),
        ("each action justified?", _yes(plan["justified"]), _yes(learn["justified"])),
    ]


def render_table(comparison: Comparison) -> str:
    """The paper's comparison as a Markdown table, every number taken from `to_json`."""
    data = to_json(comparison)
    runs = len(data["seeds"])
    header = ("measure", "constructive planner",
              f"Q-learning ({plural(runs, 'seed')} x {plural(data['qlearning']['episodes'], 'episode')})")
    rows = [header] + table_rows(data)
    widths = [max(len(row[i]) for row in rows) for i in range(3)]

    def line(cells):
        return "| " + " | ".join(cell.ljust(width) for cell, width in zip(cells, widths)) + " |"

    title = f"world {data['world'] or '(unnamed)'}: optimum {plural(data['optimum'], 'move')} (breadth-first search)"
    rule = "|" + "|".join("-" * (width + 2) for width in widths) + "|"
    return "\n".join([title, "", line(header), rule] + [line(row) for row in rows[1:]]) + "\n"
