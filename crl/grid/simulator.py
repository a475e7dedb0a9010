"""A plain-Python simulator of a gridworld, independent of the rules.

Owns: what a move does to an agent (position and keys held), what makes a move invalid,
and replaying a list of moves. It is what plans are checked against, so it must never
consult the planner, the engine or `dynamics.crl`.
Does not own: deciding which cells a world's rules block or which moves they forbid; the
caller puts those in `World.blocked` and `World.forbidden`.

Invariant: an invalid move leaves the state unchanged; keys are picked up on entering
their cell and never used up; a door, once its key is held, stays passable.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from crl.errors import UsageError
from crl.grid.world import MOVES, Cell, World

REASONS = ("no_move", "edge", "wall", "blocked", "locked")
"""Why a move can be invalid, in the order they are checked."""


@dataclass(frozen=True)
class State:
    """Where the agent is and the letters of the keys it holds."""

    pos: Cell
    keys: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Replay:
    """The outcome of replaying moves from the start.

    `path` is the start position followed by the position after every move replayed
    (an invalid move repeats the position), so `path[i + 1]` is where move `i` left the
    agent. `invalid` lists `(index, move, reason)`; `moves_used` is how many moves were
    replayed before the first goal cell was reached (all of them if none was).
    """

    final_pos: Cell
    keys: frozenset[str]
    reached_goal: bool
    invalid: list[tuple[int, str, str]] = field(default_factory=list)
    path: list[Cell] = field(default_factory=list)
    moves_used: int = 0


class Simulator:
    """Moves an agent through `world`.

    >>> from crl.grid.world import World
    >>> w = World(4, 1, frozenset(), (0, 0), frozenset({(3, 0)}), keys={(1, 0): "a"}, doors={(2, 0): "a"})
    >>> sim = Simulator(w)
    >>> sim.step(sim.reset(), "left")
    (State(pos=(0, 0), keys=frozenset()), False, 'edge')
    >>> r = sim.replay(["right", "right", "right", "left"])
    >>> r.reached_goal, r.final_pos, sorted(r.keys), r.moves_used, r.invalid
    (True, (3, 0), ['a'], 3, [])
    """

    def __init__(self, world: World):
        if not isinstance(world, World):
            raise UsageError(f"Simulator() needs a World (e.g. crl.load(path).world), got {type(world).__name__}")
        self.world = world

    def reset(self) -> State:
        return State(self.world.start, frozenset())

    def step(self, state: State, move: str) -> tuple[State, bool, str | None]:
        """The state after trying `move`, whether it was valid, and if not why (see REASONS)."""
        pos, keys, reason = self._try(state.pos, state.keys, move)
        if reason is not None:
            return state, False, reason
        return State(pos, keys), True, None

    def _try(self, pos: Cell, keys: frozenset[str], move: str) -> tuple[Cell, frozenset[str], str | None]:
        """`step` on a bare position and keys: what a replay of thousands of moves runs, with no State each."""
        step = MOVES.get(move)
        if step is None:
            raise ValueError(f"unknown move {move!r}: the moves are {', '.join(MOVES)}")
        world = self.world
        x, y = pos
        if world.forbidden and (x, y, move) in world.forbidden:
            return pos, keys, "no_move"
        x += step[0]
        y += step[1]
        if not (0 <= x < world.width and 0 <= y < world.height):
            return pos, keys, "edge"
        target = (x, y)
        if target in world.walls:
            return pos, keys, "wall"
        if world.blocked and target in world.blocked:
            return pos, keys, "blocked"
        door = world.doors.get(target)
        if door is not None and door not in keys:
            return pos, keys, "locked"
        key = world.keys.get(target)
        if key is not None and key not in keys:
            keys = keys | {key}
        return target, keys, None

    def replay(self, moves) -> Replay:
        """Replay `moves` from the start, stopping at the first goal cell reached."""
        pos, keys = self.world.start, frozenset()
        goals, attempt = self.world.goals, self._try
        path = [pos]
        invalid: list[tuple[int, str, str]] = []
        used = 0
        reached = pos in goals
        for index, move in enumerate(moves):
            if reached:
                break
            pos, keys, reason = attempt(pos, keys, move)
            used += 1
            path.append(pos)
            if reason is not None:
                invalid.append((index, move, reason))
            reached = pos in goals
        return Replay(pos, keys, reached, invalid, path, used)
