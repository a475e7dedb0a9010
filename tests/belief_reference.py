"""An independent conformant planner for tests: breadth-first search over belief states.

Reads a world's text itself (the map, `legend "c" one_of(...)` and `legend "c" one_cell(a, b)` entries
(exactly one c cell is a, the others b: one choice among the c cells, row by row), and `one_of { rock(X, Y); ... }`
blocks that the test worlds pair with `blocked(X, Y) :- rock(X, Y).`) and knows nothing of crl. The
possible worlds are enumerated in the order docs/worlds.md gives: `one_of` blocks first, then each
uncertain legend character's cells (entries in source order, each row by row), as a mixed-radix
number whose first choice varies fastest.

A world's agent that is on a goal is done and stays put; a move is allowed in a belief state only if it
is valid in every world not yet done (in bounds, not a wall or blocked cell, a door only with its key).
"""

from __future__ import annotations

import itertools
import re
from collections import deque

MOVES = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}


def read(text: str) -> tuple[list[str], list[tuple[str, tuple[str, ...]]], list[list[tuple[int, int]]]]:
    """The map rows, the uncertain legend entries (char, options, one_cell) and the one_of blocks of rock cells."""
    body = text[text.index("grid {") + len("grid {"):]
    rows = body[:body.index("}")].strip("\n").split("\n")
    legends = [(char, tuple(re.findall(r'"(.)"', options)), kind == "one_cell")
               for char, kind, options in re.findall(r'legend "(.)" (one_of|one_cell)\(([^)]*)\)', text)]
    blocks = [[(int(x), int(y)) for x, y in re.findall(r"rock\((\d+), *(\d+)\)", block)]
              for block in re.findall(r"one_of \{([^}]*)\}", text)]
    return rows, legends, blocks


def worlds(text: str) -> list[tuple[list[str], set]]:
    """Every possible world as (map rows, blocked cells), in the documented order."""
    rows, legends, blocks = read(text)
    choices: list[list] = [[("rock", cell) for cell in block] for block in blocks]
    for char, options, one_cell in legends:
        cells = [(x, y) for y, row in enumerate(rows) for x, c in enumerate(row) if c == char]
        if one_cell:  # one choice: which cell is the first character, every other cell being the second
            choices.append([("cells", [(x, y, options[0] if (x, y) == pick else options[1]) for x, y in cells])
                            for pick in cells])
            continue
        for x, y in cells:
            choices.append([("cell", (x, y, option)) for option in options])
    out = []
    for picks in itertools.product(*reversed(choices)):
        picks = list(reversed(picks))
        grid = [list(row) for row in rows]
        blocked = set()
        for kind, what in picks:
            if kind == "rock":
                blocked.add(what)
            else:
                for x, y, option in (what if kind == "cells" else [what]):
                    grid[y][x] = option
        out.append((["".join(row) for row in grid], blocked))
    return out


def _start(world) -> tuple:
    rows, _ = world
    pos = next((x, y) for y, row in enumerate(rows) for x, c in enumerate(row) if c == "S")
    return pos, frozenset(), False


def _step(world, state, move):
    """The state after `move`, or None if the move is invalid in this world."""
    rows, blocked = world
    pos, keys, done = state
    if done:
        return state
    x, y = pos[0] + MOVES[move][0], pos[1] + MOVES[move][1]
    if not (0 <= y < len(rows) and 0 <= x < len(rows[y])):
        return None
    c = rows[y][x]
    if c == "#" or (x, y) in blocked or (c.isupper() and c not in "SG" and c.lower() not in keys):
        return None
    if c.islower():
        keys = keys | {c}
    return (x, y), keys, c == "G"


def conformant_length(maps: list) -> int | None:
    """The length of a shortest move sequence valid in every world and ending on a goal in each; None if none."""
    start = tuple(_start(world) for world in maps)
    seen = {start}
    frontier = deque([(start, 0)])
    while frontier:
        belief, length = frontier.popleft()
        if all(done for _, _, done in belief):
            return length
        for move in MOVES:
            after = tuple(_step(world, state, move) for world, state in zip(maps, belief))
            if None not in after and after not in seen:
                seen.add(after)
                frontier.append((after, length + 1))
    return None
