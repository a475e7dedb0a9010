"""Random small worlds with a team of agents, for tests: rooms, corridors and relays.

Each world comes with what an independent solver needs besides the map (per-agent goals,
code letters, forbidden moves), so tests can compare crl against tests/agents_reference.py.
Kinds:
- `room`: a room with random walls, 2-3 agents, shared `G` goals or one `goal_of` per agent,
  maybe a key and its door, maybe a terminal and its code door;
- `corridor`: agents changing ends of a corridor one cell wide with pockets to wait in;
- `relay`: two regions that only a window joins (a tell reaches across, nobody steps across),
  the terminal on one side, the code door on the other; sometimes without the window (unsolvable).

    >>> w = world(3)
    >>> w.text.count("grid {"), 2 <= len(w.goals or {1: 0, 2: 0}) <= 3
    (1, True)
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

KINDS = ("room", "corridor", "relay")


@dataclass
class TeamWorld:
    kind: str
    map: str
    goals: dict[int, set] | None          # None: every agent ends on any G
    codes: set[str] = field(default_factory=set)
    no_move: set = field(default_factory=set)
    starts: dict[int, tuple] = field(default_factory=dict)  # agents beyond the digits: start_of facts

    @property
    def text(self) -> str:
        lines = [f"% generated: {self.kind}", "grid {", self.map, "}"]
        lines += [f"code({c})." for c in sorted(self.codes)]
        lines += [f"start_of({a}, {x}, {y})." for a, (x, y) in sorted(self.starts.items())]
        for a, cells in sorted((self.goals or {}).items()):
            lines += [f"goal_of({a}, {x}, {y})." for x, y in sorted(cells)]
        lines += [f"no_move({x}, {y}, {d})." for x, y, d in sorted(self.no_move)]
        return "\n".join(lines) + "\n"


def world(seed: int) -> TeamWorld:
    rng = random.Random(seed)
    kind = KINDS[seed % len(KINDS)]
    return {"room": _room, "corridor": _corridor, "relay": _relay}[kind](rng)


def _room(rng: random.Random) -> TeamWorld:
    n = rng.choice((2, 2, 3))
    width, height = rng.randint(3, 5 if n == 3 else 6), rng.randint(2, 3)
    grid = [["#"] * (width + 2) for _ in range(height + 2)]
    cells = [(x, y) for y in range(1, height + 1) for x in range(1, width + 1)]
    for x, y in cells:
        grid[y][x] = "#" if rng.random() < 0.15 else "."
    free = [c for c in cells if grid[c[1]][c[0]] == "."]
    rng.shuffle(free)
    needed = 2 * n + 4
    if len(free) < needed:
        return _room(rng)
    take = iter(free)
    starts = [next(take) for _ in range(n)]
    for a, (x, y) in enumerate(starts, start=1):
        grid[y][x] = str(a)
    codes: set[str] = set()
    if rng.random() < 0.5:
        (kx, ky), (dx, dy) = next(take), next(take)
        grid[ky][kx], grid[dy][dx] = "a", "A"
    if rng.random() < 0.4:
        (tx, ty), (cx, cy) = next(take), next(take)
        grid[ty][tx], grid[cy][cx] = "c", "C"
        codes.add("c")
    targets = [next(take) for _ in range(n)]
    goals: dict[int, set] | None
    if rng.random() < 0.5:
        for x, y in targets:
            grid[y][x] = "G"
        goals = None
    else:
        goals = {a: {cell} for a, cell in enumerate(targets, start=1)}
    return TeamWorld("room", _text(grid), goals, codes)


def _corridor(rng: random.Random) -> TeamWorld:
    length = rng.randint(4, 7)
    grid = [["#"] * (length + 2) for _ in range(4)]
    for x in range(1, length + 1):
        grid[1][x] = "."
    for _ in range(rng.randint(0, 2)):
        grid[2][rng.randint(1, length)] = "."
    grid[1][1], grid[1][length] = "1", "2"
    goals = {1: {(length, 1)}, 2: {(1, 1)}}
    if rng.random() < 0.4:
        x = rng.randint(2, length - 1)
        grid[1][x] = "A"
        pocket = [x for x in range(1, length + 1) if grid[2][x] == "."]
        if pocket:
            grid[2][rng.choice(pocket)] = "a"
    return TeamWorld("corridor", _text(grid), goals)


def _relay(rng: random.Random) -> TeamWorld:
    width = rng.randint(4, 6)
    grid = [["#"] * (width + 2) for _ in range(5)]
    for x in range(1, width + 1):
        grid[1][x] = "."
        grid[3][x] = "."
    window = rng.randint(1, width)
    no_move: set = set()
    if rng.random() < 0.8:
        grid[2][window] = "."
        no_move = {(window, 1, "down"), (window, 2, "up")}
    spots1 = [x for x in range(1, width + 1)]
    rng.shuffle(spots1)
    grid[1][spots1[0]], grid[1][spots1[1]] = "1", "c"
    spots2 = [x for x in range(1, width + 1)]
    rng.shuffle(spots2)
    grid[3][spots2[0]], grid[3][spots2[1]], grid[3][spots2[2]] = "2", "C", "G"
    goals = {1: {(spots1[0], 1)}, 2: {(spots2[2], 3)}}
    return TeamWorld("relay", _text(grid), goals, {"c"}, no_move)


def _text(grid: list[list[str]]) -> str:
    return "\n".join("".join(row) for row in grid)


def crowd(seed: int, size: int, agents: int, keys: int = 0, walls: float = 0.1, codes: int = 0) -> TeamWorld:
    """A square room of `size` x `size` floor cells with scattered walls, `agents` agents, each
    with its own goal, `keys` key-and-door pairs and `codes` terminal-and-code-door pairs dropped
    on free cells: for the scalable planner. Agents 1-9 are digits in the map, the others `start_of` facts.

    >>> w = crowd(1, 8, 5, keys=1)
    >>> sum(c.isdigit() for c in w.map), len(w.goals), w.map.count("a"), w.map.count("A")
    (5, 5, 1, 1)
    >>> w = crowd(1, 8, 12)
    >>> sum(c.isdigit() for c in w.map), sorted(w.starts), w.text.count("start_of(")
    (9, [10, 11, 12], 3)
    """
    rng = random.Random(seed)
    grid = [["#"] * (size + 2) for _ in range(size + 2)]
    cells = [(x, y) for y in range(1, size + 1) for x in range(1, size + 1)]
    for x, y in cells:
        grid[y][x] = "#" if rng.random() < walls else "."
    free = [c for c in cells if grid[c[1]][c[0]] == "."]
    if len(free) < 2 * agents + 2 * keys + 2 * codes:
        raise ValueError(f"a {size} x {size} room has too few free cells for {agents} agents and {keys} keys")
    rng.shuffle(free)
    take = iter(free)
    starts = {}
    for a in range(1, agents + 1):
        x, y = next(take)
        if a <= 9:
            grid[y][x] = str(a)
        else:
            starts[a] = (x, y)
    letters = "abcdefghijklmnopqrstuvwxyz"[:keys + codes]
    for letter in letters:
        (kx, ky), (dx, dy) = next(take), next(take)
        grid[ky][kx], grid[dy][dx] = letter, letter.upper()
    goals = {a: {next(take)} for a in range(1, agents + 1)}
    return TeamWorld("crowd", _text(grid), goals, set(letters[keys:]), starts=starts)
