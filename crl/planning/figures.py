"""Pictures of the experiment: learning curves, and the map beside Q-learning's early wandering.

Owns: `learning_curve`, `map_and_heatmap` and `write_figures` (both, into a folder), and
`learner_curves` (the safe learner of docs/learning.md against Q-learning and full knowledge).
Does not own: any number drawn (they come from `experiment.Comparison` and `QResult`), nor
the text and SVG pictures of a world (`crl.grid.render`).

Invariant: matplotlib is optional. It is imported only inside these functions, drawing goes
through the Agg canvas on a fresh `Figure` (never pyplot, so no global backend or figure
state is touched), and a missing matplotlib is a UsageError that says what to install. Files are
written with `crl.output.write`, like every other output.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from crl.errors import UsageError
from crl.grid import events
from crl.output import write

_WALL, _FLOOR, _BLOCKED, _PLAN = "#3b3b3b", "#ffffff", "#c0504d", "#1f5fbf"
_KEY, _DOOR, _GOAL, _START, _LEARNER = "#d4a017", "#8b5a2b", "#2e8b57", "#1f5fbf", "#d9541e"


def _matplotlib():
    """(Figure, FigureCanvasAgg, colors), or a UsageError naming the extra to install."""
    try:
        from matplotlib import colors
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as error:
        raise UsageError("drawing figures needs matplotlib, which is not installed",
                         hint="pip install 'crl[plot]'", code="missing_matplotlib") from error
    return Figure, FigureCanvasAgg, colors


def require_matplotlib() -> None:
    """Raise the UsageError that names the extra to install, before any work that ends in a figure."""
    _matplotlib()


def _save(figure, canvas_class, path) -> Path:
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UsageError(f"cannot write {path}: {err.strerror or err}") from None
    canvas_class(figure)
    picture = io.BytesIO()
    figure.savefig(picture, dpi=150, format=path.suffix.lstrip(".") or "png")
    write(path, picture.getvalue())
    return path


def learning_curve(comparison, path) -> Path:
    """Moves per episode and cumulative invalid actions against episodes, both agents.

    Q-learning is the mean over seeds with a min-max band; the planner is a constant line
    (its plan length, and zero invalid actions, from the first episode). The dotted
    vertical lines are the seeds' stable episodes. Returns the path written.
    """
    Figure, Canvas, _colors = _matplotlib()
    runs = comparison.runs
    episodes = comparison.config.episodes
    x = list(range(1, episodes + 1))
    steps = [_band([run.steps[i] for run in runs]) for i in range(episodes)]
    cumulative = [_cumulative(run.invalid) for run in runs]
    invalid = [_band([totals[i] for totals in cumulative]) for i in range(episodes)]
    planner = comparison.planner
    label = f"Q-learning, mean of {len(runs)} seed{'s' * (len(runs) != 1)} (band: min-max)"

    figure = Figure(figsize=(12, 4.6), layout="constrained")
    left, right = figure.subplots(1, 2)
    for axes, series, title in ((left, steps, "moves per episode"),
                                (right, invalid, "cumulative invalid actions")):
        axes.fill_between(x, [s[1] for s in series], [s[2] for s in series], color=_LEARNER, alpha=0.25,
                          linewidth=0)
        axes.plot(x, [s[0] for s in series], color=_LEARNER, linewidth=1.2, label=label)
        for run in runs:
            if run.stable_episode is not None:
                axes.axvline(run.stable_episode, color=_LEARNER, linestyle=":", linewidth=0.9)
        axes.set_xscale("log")
        axes.set_xlim(1, episodes)
        axes.set_xlabel("episode (log scale)")
        axes.set_title(title)
        axes.grid(True, which="major", alpha=0.3)
    left.axhline(planner.length, color=_PLAN, linewidth=2,
                 label=f"constructive planner: {planner.length} move{'s' * (planner.length != 1)} from episode 1")
    left.set_yscale("log")
    left.set_ylabel("moves (log scale)")
    right.axhline(planner.invalid, color=_PLAN, linewidth=2,
                  label=f"constructive planner: {planner.invalid} invalid actions")
    right.set_ylabel("invalid actions so far")
    stable = [run.stable_episode for run in runs if run.stable_episode is not None]
    if stable:
        left.plot([], [], color=_LEARNER, linestyle=":", linewidth=0.9,
                  label=f"Q-learning stable episode per seed ({min(stable)}-{max(stable)})")
    # Where the curves are not: learning happens at the left, both curves settle at the right.
    left.legend(loc="center right", fontsize=8)
    right.legend(loc="lower right", bbox_to_anchor=(1.0, 0.1), fontsize=8)
    name = f" on {comparison.label}" if comparison.label else ""
    figure.suptitle(f"Constructive planner vs Q-learning{name} (optimum {comparison.optimum} move{'s' * (comparison.optimum != 1)})")
    return _save(figure, Canvas, path)


def _band(values: Sequence[float]) -> tuple[float, float, float]:
    return sum(values) / len(values), min(values), max(values)


def _cumulative(values: Sequence[int]) -> list[int]:
    total, out = 0, []
    for value in values:
        total += value
        out.append(total)
    return out


def map_and_heatmap(world, plan_path: Sequence[tuple[int, int]], visits: Mapping[tuple[int, int], int], path,
                    *, bumps: Mapping[tuple[int, int], int] | None = None, episodes: int | None = None) -> Path:
    """The map with the planner's path, beside a heat map of Q-learning's visits.

    Left: walls, keys, doors, start and goals, the plan drawn through cell centres, with
    each key pickup and door opening marked. Right: how often the learner stood on each
    cell (log colour scale) during its first `episodes` episodes, with red dots sized by
    the invalid moves it tried from that cell (`bumps`). Returns the path written.
    """
    Figure, Canvas, colors = _matplotlib()
    scale = max(4.0, min(8.0, 0.32 * max(world.width, world.height)))
    figure = Figure(figsize=(2 * scale * world.width / world.height + 1.6, scale + 0.9), layout="constrained")
    left, right = figure.subplots(1, 2)

    _draw_cells(left, world)
    _draw_items(left, world)
    if plan_path:
        xs = [x for x, _ in plan_path]
        ys = [y for _, y in plan_path]
        left.plot(xs, ys, color=_PLAN, linewidth=2.2, alpha=0.85, solid_capstyle="round", zorder=3)
        pickups, openings = events(world, plan_path)
        for cell in pickups:
            left.scatter(*cell, marker="*", s=260, color=_KEY, edgecolors="black", linewidths=0.8, zorder=5)
            left.annotate(f"pick up {world.keys[cell]}", cell, xytext=(8, 8), textcoords="offset points",
                          fontsize=8, weight="bold", zorder=6,
                          bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": _KEY, "alpha": 0.9})
        for cell in openings:
            left.annotate(f"open {world.doors[cell].upper()}", cell, xytext=(8, -12), textcoords="offset points",
                          fontsize=8, weight="bold", zorder=6,
                          bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": _DOOR, "alpha": 0.9})
    moves = max(len(plan_path) - 1, 0)
    left.set_title(f"constructive planner: {moves} move{'s' * (moves != 1)}, planned before acting")

    heat = [[math.nan if (x, y) in world.walls else visits.get((x, y), 0) for x in range(world.width)]
            for y in range(world.height)]
    positive = [value for row in heat for value in row if value == value and value > 0]
    norm = colors.LogNorm(vmin=1, vmax=max(positive)) if positive else None
    cmap = _colormap(colors)
    shown = [[math.nan if value != value else (value if value > 0 else math.nan) for value in row] for row in heat]
    right.set_facecolor("#f2f2f2")
    image = right.imshow(shown, cmap=cmap, norm=norm, interpolation="nearest", origin="upper",
                         extent=(-0.5, world.width - 0.5, world.height - 0.5, -0.5))
    _draw_cells(right, world, floor=False)
    _draw_items(right, world, faint=True)
    if bumps:
        most = max(bumps.values())
        cells = sorted(bumps)
        # In the cell's lower right corner, so that the letters of keys and doors stay readable.
        right.scatter([x + 0.27 for x, _ in cells], [y + 0.27 for _, y in cells],
                      s=[6 + 40 * math.log1p(bumps[c]) / math.log1p(most) for c in cells],
                      color="#e41a1c", edgecolors="white", linewidths=0.5, alpha=0.9, zorder=4)
    span = f"first {episodes} episodes" if episodes else "early episodes"
    total_bumps = sum(bumps.values()) if bumps else 0
    right.set_title(f"Q-learning, {span}: {sum(visits.values())} visits, {total_bumps} invalid moves")
    if norm is not None:
        bar = figure.colorbar(image, ax=right, shrink=0.8)
        bar.set_label("visits (log scale); red dots: invalid moves tried there")
    for axes in (left, right):
        axes.set_xlim(-0.5, world.width - 0.5)
        axes.set_ylim(world.height - 0.5, -0.5)
        axes.set_aspect("equal")
        axes.set_xticks([])
        axes.set_yticks([])
    return _save(figure, Canvas, path)


def _colormap(colors):
    from matplotlib import colormaps

    return colormaps["YlGnBu"].with_extremes(bad="#f2f2f2")


def _draw_cells(axes, world, floor: bool = True) -> None:
    """Walls as dark squares (and floor as white ones when `floor`); blocked cells hatched."""
    from matplotlib.patches import Rectangle

    for y in range(world.height):
        for x in range(world.width):
            cell = (x, y)
            if cell in world.walls:
                axes.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, color=_WALL, zorder=2))
            elif cell in world.blocked:
                axes.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor="none", edgecolor=_BLOCKED,
                                         hatch="///", linewidth=0, zorder=2))
            elif floor:
                axes.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor=_FLOOR, edgecolor="#e0e0e0",
                                         linewidth=0.5, zorder=1))


def _draw_items(axes, world, faint: bool = False) -> None:
    """Start, goals, keys (lowercase) and doors (uppercase) as letters in their cells."""
    from matplotlib.patches import Rectangle
    from matplotlib.patheffects import withStroke

    outline = [withStroke(linewidth=2.5, foreground="white")]
    alpha = 0.55 if faint else 1.0
    size = 9 if max(world.width, world.height) > 18 else 11
    for (x, y), letter in sorted(world.doors.items()):
        axes.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, color=_DOOR, alpha=0.8 * alpha, zorder=2))
        axes.text(x, y, letter.upper(), ha="center", va="center", color="white", fontsize=size, weight="bold",
                  zorder=7)
    for (x, y), letter in sorted(world.keys.items()):
        axes.text(x, y, letter, ha="center", va="center", color=_KEY, fontsize=size + 1, weight="bold", zorder=7,
                  path_effects=outline)
    for x, y in sorted(world.goals):
        axes.text(x, y, "G", ha="center", va="center", color=_GOAL, fontsize=size, weight="bold", zorder=7,
                  path_effects=outline)
    x, y = world.start
    axes.text(x, y, "S", ha="center", va="center", color=_START, fontsize=size, weight="bold", zorder=7,
              path_effects=outline)


def write_figures(comparison, world, folder) -> list[Path]:
    """Both figures for `comparison` on `world` into `folder`; the heat map uses the first seed."""
    folder = Path(folder)
    first = comparison.runs[0]
    return [
        learning_curve(comparison, folder / "learning_curve.png"),
        map_and_heatmap(world, comparison.planner.path, first.visits, folder / "map_heatmap.png",
                        bumps=first.bumps, episodes=min(first.config.visit_episodes, first.config.episodes)),
    ]


def learner_curves(comparison, path) -> Path:
    """Cumulative invalid and fatal actions against episodes for the safe learner, Q-learning and the
    planner with full knowledge, on one hidden world (`learn.LearnerComparison`).

    Q-learning is the mean over seeds with a min-max band. The safe learner's curve is solid over the
    episodes it ran and dashed after: its run ended there, and from then on it executes its final
    plan, which makes no try. Returns the path written.
    """
    Figure, Canvas, _colors = _matplotlib()
    data = comparison.per_episode()
    runs = data["qlearning"]
    episodes = max([comparison.episodes, len(data["learner"]["invalid"]), 1])
    x = list(range(1, episodes + 1))
    figure = Figure(figsize=(12, 4.6), layout="constrained")
    panels = figure.subplots(1, 2)
    for axes, kind, title in zip(panels, ("invalid", "fatal"), ("cumulative invalid actions (failed tries)",
                                                                 "cumulative fatal actions")):
        series = [_band([totals[i] for totals in (_cumulative(run[kind]) for run in runs)]) for i in
                  range(comparison.episodes)] if runs else []
        if series:
            qx = x[:len(series)]
            axes.fill_between(qx, [s[1] for s in series], [s[2] for s in series], color=_LEARNER, alpha=0.25,
                              linewidth=0)
            axes.plot(qx, [s[0] for s in series], color=_LEARNER, linewidth=1.2,
                      label=f"Q-learning, mean of {len(runs)} seed{'s' * (len(runs) != 1)} (band: min-max)")
        own = _cumulative(data["learner"][kind])
        axes.plot(x[:len(own)], own, color=_GOAL, linewidth=2, marker="o", markersize=3,
                  label=f"safe learner: {own[-1] if own else 0} over {len(own)} episode{'s' * (len(own) != 1)}")
        if len(own) < episodes:
            axes.plot([len(own), episodes], [own[-1] if own else 0] * 2, color=_GOAL, linewidth=1.5,
                      linestyle="--", label="safe learner after its run: no more tries (its final plan, if any)")
        axes.plot([1, episodes], [0, 0], color=_PLAN, linewidth=2, linestyle=":",
                  label="planner with full knowledge: 0")
        axes.set_xscale("log")
        axes.set_yscale("symlog", linthresh=1)  # zero is drawn, and Q-learning's thousands beside it
        axes.set_xlim(1, episodes)
        axes.set_ylim(0, max(axes.get_ylim()[1], 10))  # a world where no agent fails still has a scale
        axes.set_xlabel("episode (log scale)")
        axes.set_ylabel(f"{kind} actions so far (symmetric log scale)")
        axes.set_title(title)
        axes.grid(True, which="major", alpha=0.3)
        axes.legend(loc="upper left", fontsize=8)
    name = f" on {comparison.label}" if comparison.label else ""
    figure.suptitle(f"Safe learner vs Q-learning vs full knowledge{name}")
    return _save(figure, Canvas, path)
