"""Worlds with hidden dynamics: the truth a learning agent does not know, and the environment that holds it.

Owns: `HiddenWorld` (read off a decoded map whose legend uses the reserved predicates of
`HIDDEN_LEGEND`: docs/learning.md), what the agent sees of it (`view`), and `Environment`, the
simulator of the truth: what a move does, including the fatal ones, and what the agent feels
where it stands. Like the simulator, it never consults rules or the planner.
Does not own: what the agent knows or how it learns (crl/planning/learn.py).

Invariant: the truth is the map as drawn; a hidden wall is a wall, lava is a floor cell that
ends the episode when entered, a one-way cell is floor that may be left only in its direction
(the agent stays in place otherwise, before anything happens at the cell it moved toward), and every door is opened by the key of its letter (if any).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from crl.grid.simulator import Simulator, State
from crl.grid.world import MOVES, Cell, World

HIDDEN_LEGEND = {
    "unknown_floor": ("?", "floor"),
    "unknown_wall": ("?", "wall"),
    "risky_floor": ("!", "floor"),
    "risky_wall": ("!", "wall"),
    "lava": ("!", "lava"),
    "oneway_up": ("*", "up"),
    "oneway_down": ("*", "down"),
    "oneway_left": ("*", "left"),
    "oneway_right": ("*", "right"),
}
"""The legend predicates of a hidden world: predicate -> (what the agent sees, what the cell is).
`?` cells are harmless to try (floor or wall); `!` cells may be lava; a `*` cell is floor that may
be left in one direction only, which the agent does not know (trying another leaves it in place)."""

OUTCOMES = ("moved", "wall", "locked", "oneway", "edge", "fatal")
"""What trying a move does: the agent moves, stays in place for one of four reasons, or dies."""


@dataclass(frozen=True)
class HiddenWorld:
    """A map with its truth, and what of it the agent does not know.

    `world` is the map as decoded (legend cells are floor there); `unknown` are the `?` cells,
    `risky` the `!` cells, `hidden_walls` and `lava` what some of them are in truth. `warmth`:
    the agent feels, on each cell it stands on, whether lava is next to it. `oneway` maps each
    `*` cell to the one move (up, down, left, right) that may leave it.
    """

    world: World
    unknown: frozenset[Cell]
    risky: frozenset[Cell]
    hidden_walls: frozenset[Cell]
    lava: frozenset[Cell]
    warmth: bool
    oneway: Mapping[Cell, str] = dataclasses.field(default_factory=dict)

    @classmethod
    def of(cls, world: World, warmth: bool) -> HiddenWorld:
        seen = {cell: HIDDEN_LEGEND[pred] for cell, pred in world.legend.items() if pred in HIDDEN_LEGEND}
        return cls(world,
                   unknown=frozenset(c for c, (shown, _) in seen.items() if shown == "?"),
                   risky=frozenset(c for c, (shown, _) in seen.items() if shown == "!"),
                   hidden_walls=frozenset(c for c, (_, truth) in seen.items() if truth == "wall"),
                   lava=frozenset(c for c, (_, truth) in seen.items() if truth == "lava"),
                   warmth=warmth,
                   oneway={c: truth for c, (shown, truth) in seen.items() if shown == "*"})

    def truth(self) -> World:
        """The world the environment moves the agent in: hidden walls are walls, and a one-way cell may
        be left only in its direction (every other move out of it is forbidden)."""
        forbidden = frozenset((*cell, move) for cell, way in self.oneway.items() for move in MOVES if move != way)
        return dataclasses.replace(self.world, walls=self.world.walls | self.hidden_walls, legend={}, symbols={},
                                   drawing=(), forbidden=self.world.forbidden | forbidden)

    def view(self) -> tuple[str, ...]:
        """The map as the agent sees it: `?` and `!` for what it does not know, `+` for a door (its letter
        would say which key opens it)."""
        rows = [list(row) for row in self.world.drawing]
        for x, y in self.world.doors:
            rows[y][x] = "+"
        for x, y in self.unknown:
            rows[y][x] = "?"
        for x, y in self.risky:
            rows[y][x] = "!"
        for x, y in self.oneway:
            rows[y][x] = "*"
        return tuple("".join(row) for row in rows)

    def door_key(self, cell: Cell) -> str:
        """The letter of the key that opens the door on `cell` (there may be no such key)."""
        return self.world.doors[cell]


class Environment:
    """The truth as an agent meets it: `reset`, `step` (which may be fatal) and `warm`."""

    def __init__(self, hidden: HiddenWorld):
        self.hidden = hidden
        self._sim = Simulator(hidden.truth())

    def reset(self) -> State:
        return self._sim.reset()

    def step(self, state: State, move: str) -> tuple[State, str]:
        """The state after trying `move`, and the outcome (see OUTCOMES). Entering lava is `fatal`; leaving
        a one-way cell against its direction is `oneway`, whatever the cell moved toward is."""
        dx, dy = MOVES[move]
        target = (state.pos[0] + dx, state.pos[1] + dy)
        if target in self.hidden.lava and (*state.pos, move) not in self._sim.world.forbidden:
            return State(target, state.keys), "fatal"
        after, valid, reason = self._sim.step(state, move)
        if valid:
            return after, "moved"
        return after, {"wall": "wall", "locked": "locked", "no_move": "oneway"}.get(reason, "edge")

    def warm(self, cell: Cell) -> bool | None:
        """Whether lava is next to `cell`; None when the world gives the agent no sense of warmth."""
        if not self.hidden.warmth:
            return None
        return any((cell[0] + dx, cell[1] + dy) in self.hidden.lava for dx, dy in MOVES.values())
