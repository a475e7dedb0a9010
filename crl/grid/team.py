"""A plain-Python simulator of a team of agents, independent of the rules.

Owns: what a joint step does (every agent moves, waits or tells another agent a code), what
makes an action invalid, the collisions of a joint step, and replaying joint plans. Plans
are checked against it, so it must never consult the planner, the engine or the `.crl`
dynamics (docs/agents.md says what it implements).
Does not own: which cells a world's rules block or which moves they forbid (`World.blocked`,
`World.forbidden`), which letters are codes, or which goals each agent has: the caller says.

Invariants: an invalid action leaves the agent in place; a key is one object, picked up by
the first agent to enter its cell; a door opened by an agent holding its key stays open for
everyone; a code door lets through only agents knowing its code before the step; a code is
read on its terminal cell or received from a tell, usable from the next step on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from crl.grid.world import MOVES, Cell, World

TEAM_REASONS = ("no_move", "edge", "wall", "blocked", "locked", "unknown_agent", "out_of_range", "unknown_code")
"""Why an action can be invalid: a move's reasons, in the order checked, then a tell's."""


@dataclass(frozen=True)
class TeamState:
    """Where every agent is (in agent order), the keys each holds and the codes each knows, the
    doors opened, and the key cells whose key still lies there."""

    positions: tuple[Cell, ...]
    keys: tuple[frozenset[str], ...]
    known: tuple[frozenset[str], ...]
    opened: frozenset[str]
    floor: frozenset[Cell]


@dataclass(frozen=True)
class TeamReplay:
    """The outcome of replaying a joint plan.

    `paths[a][t]` is agent a's cell at time t (t = 0 the start). `invalid` lists
    `(time, agent, action, reason)`, with time the step's end; `collisions` lists
    `(time, kind, agents, cell)` with kind `vertex` or `swap`; `unknown_messages` the tells
    whose code the sender did not know, as `(time, sender, receiver, code)`.
    """

    paths: dict[int, list[Cell]]
    invalid: list[tuple[int, int, str, str]] = field(default_factory=list)
    collisions: list[tuple[int, str, tuple[int, ...], Cell]] = field(default_factory=list)
    unknown_messages: list[tuple[int, int, int, str]] = field(default_factory=list)
    at_goals: bool = False
    costs: dict[int, int] = field(default_factory=dict)

    @property
    def makespan(self) -> int:
        return max(len(p) for p in self.paths.values()) - 1

    @property
    def sum_of_costs(self) -> int:
        return sum(self.costs.values())


class TeamSimulator:
    """Replays joint plans on a world with agents (`World.agents`).

    >>> from crl.errors import Source, Span
    >>> from crl.grid import decode
    >>> w = decode("1.G\\n.2.", Span(Source("w.crl", ""), 1, 1, 1, 2))
    >>> sim = TeamSimulator(w, goals={1: {(2, 0)}, 2: {(1, 0)}})
    >>> r = sim.replay({1: ["right", "right"], 2: ["wait", "up"]})
    >>> r.paths[1], r.collisions, r.at_goals, r.costs
    ([(0, 0), (1, 0), (2, 0)], [], True, {1: 2, 2: 2})
    >>> sim.replay({1: ["right"], 2: ["up"]}).collisions
    [(1, 'vertex', (1, 2), (1, 0))]
    """

    def __init__(self, world: World, codes=(), goals: dict[int, set[Cell]] | None = None):
        self.world = world
        self.codes = frozenset(codes)
        self.goals = {a: frozenset(goals[a]) if goals else frozenset(world.goals) for a in world.agents}

    def reset(self) -> TeamState:
        """The state at time 0: every agent on its start, holding and knowing nothing."""
        world = self.world
        agents = sorted(world.agents)
        return TeamState(tuple(world.agents[a] for a in agents), (frozenset(),) * len(agents),
                         (frozenset(),) * len(agents), frozenset(),
                         frozenset(cell for cell, letter in world.keys.items() if letter not in self.codes))

    def step(self, state: TeamState, actions: dict[int, str], resolve: bool = False):
        """One joint step: `(next state, invalid, collisions, unknown messages)`, each list as in `TeamReplay`
        without the time. Agents missing from `actions` wait.

        With `resolve`, colliding agents stay where they were (for learners that must live with
        collisions); without, every valid move is made as planned and the collisions only reported.
        """
        world = self.world
        agents = sorted(world.agents)
        index = {a: i for i, a in enumerate(agents)}
        pos = dict(zip(agents, state.positions))
        keys = dict(zip(agents, state.keys))
        known = dict(zip(agents, state.known))
        new = dict(pos)
        invalid: list = []
        unknown: list = []
        received: list[tuple[int, str]] = []
        for a in agents:
            action = actions.get(a, "wait")
            if action == "wait":
                continue
            if action.startswith("tell "):
                reason = self._tell(a, action, pos, known)
                _, to, code = action.split()
                if reason is None:
                    received.append((int(to), code))
                else:
                    invalid.append((a, action, reason))
                    if reason == "unknown_code":
                        unknown.append((a, int(to), code))
                continue
            if action not in MOVES:
                raise ValueError(f"unknown action {action!r}: the actions are {', '.join(MOVES)}, wait, tell N c")
            target, reason = self._move(pos[a], action, keys[a], known[a], state.opened)
            if reason is None:
                new[a] = target
            else:
                invalid.append((a, action, reason))
        collisions = self._collisions(agents, pos, new)
        while resolve and collisions:
            for _, _, pair, _ in collisions:
                for a in pair:
                    new[a] = pos[a]
            collisions_now = self._collisions(agents, pos, new)
            if not collisions_now:
                break
            collisions = collisions + collisions_now
        floor, opened = set(state.floor), set(state.opened)
        keys = {a: set(k) for a, k in keys.items()}
        known = {a: set(k) for a, k in known.items()}
        for a in agents:
            cell = new[a]
            if cell in floor:
                floor.discard(cell)
                keys[a].add(world.keys[cell])
            if world.keys.get(cell) in self.codes:
                known[a].add(world.keys[cell])
            door = world.doors.get(cell)
            if door is not None and door not in self.codes and door in keys[a]:
                opened.add(door)
        for to, code in received:
            if to in index:
                known[to].add(code)
        after = TeamState(tuple(new[a] for a in agents), tuple(frozenset(keys[a]) for a in agents),
                          tuple(frozenset(known[a]) for a in agents), frozenset(opened), frozenset(floor))
        return after, invalid, collisions, unknown

    @staticmethod
    def _collisions(agents: list[int], pos: dict[int, Cell], new: dict[int, Cell]) -> list:
        found = []
        for i, a in enumerate(agents):
            for b in agents[i + 1:]:
                if new[a] == new[b]:
                    found.append(("vertex", (a, b), new[a]))
                elif new[a] == pos[b] and new[b] == pos[a] and pos[a] != pos[b]:
                    found.append(("swap", (a, b), new[a]))
        return [(None, kind, pair, cell) for kind, pair, cell in found]

    def at_goals(self, state: TeamState) -> bool:
        """Whether every agent stands on one of its goals (on distinct cells)."""
        agents = sorted(self.world.agents)
        return all(cell in self.goals[a] for a, cell in zip(agents, state.positions)) \
            and len(set(state.positions)) == len(agents)

    def replay(self, actions: dict[int, list[str]]) -> TeamReplay:
        agents = sorted(self.world.agents)
        state = self.reset()
        paths = {a: [cell] for a, cell in zip(agents, state.positions)}
        invalid: list = []
        collisions: list = []
        unknown: list = []
        last_busy = {a: 0 for a in agents}
        steps = max((len(actions.get(a, [])) for a in agents), default=0)
        for t in range(1, steps + 1):
            now = {a: actions[a][t - 1] if t - 1 < len(actions.get(a, [])) else "wait" for a in agents}
            for a, action in now.items():
                if action != "wait":
                    last_busy[a] = t
            state, bad, crashed, told = self.step(state, now)
            invalid += [(t, *entry) for entry in bad]
            collisions += [(t, *entry[1:]) for entry in crashed]
            unknown += [(t, *entry) for entry in told]
            for a, cell in zip(agents, state.positions):
                paths[a].append(cell)
        costs = {}
        for a in agents:
            path = paths[a]
            settled = len(path) - 1
            while settled > 0 and path[settled - 1] in self.goals[a]:
                settled -= 1
            costs[a] = max(settled, last_busy[a])
        return TeamReplay(paths, invalid, collisions, unknown, self.at_goals(state), costs)

    def _tell(self, a: int, action: str, pos: dict[int, Cell], known: dict[int, set[str]]) -> str | None:
        parts = action.split()
        if len(parts) != 3 or not parts[1].isdigit():
            raise ValueError(f"a tell is written 'tell N c' (agent N, code c), got {action!r}")
        to, code = int(parts[1]), parts[2]
        if to not in pos or to == a:
            return "unknown_agent"
        (x, y), (x2, y2) = pos[a], pos[to]
        if abs(x - x2) + abs(y - y2) != 1:
            return "out_of_range"
        if code not in known[a]:
            return "unknown_code"
        return None

    def _move(self, at: Cell, move: str, keys: set[str], known: set[str], opened: set[str]):
        world = self.world
        if (at[0], at[1], move) in world.forbidden:
            return at, "no_move"
        dx, dy = MOVES[move]
        target = (at[0] + dx, at[1] + dy)
        if not (0 <= target[0] < world.width and 0 <= target[1] < world.height):
            return at, "edge"
        if target in world.walls:
            return at, "wall"
        if target in world.blocked:
            return at, "blocked"
        door = world.doors.get(target)
        if door is not None:
            if door in self.codes:
                if door not in known:
                    return at, "locked"
            elif door not in keys and door not in opened:
                return at, "locked"
        return target, None
