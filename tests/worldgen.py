"""Random gridworlds with uncertain input, for the conformant planner's tests and benchmarks.

`uncertain_world(seed)` is a small map (a start on the left, a goal on the right, maybe a key and
its door) where some cells are uncertain, `?` a wall or floor and `!` key b, door B or floor, and
maybe a `one_of` block of rocks (blocked cells), and maybe an unknown start, `*` cells of which exactly
one is `S` (`one_cell`): between 2 and 64 possible worlds.
"""

from __future__ import annotations

import random

MAX_WORLDS = 64


def uncertain_world(seed: int) -> str:
    rng = random.Random(seed)
    width, height = rng.randint(4, 8), rng.randint(3, 5)
    grid = [["#"] * (width + 2) for _ in range(height + 2)]
    cells = [(x, y) for y in range(1, height + 1) for x in range(1, width + 1)]
    for x, y in cells:
        grid[y][x] = "#" if rng.random() < 0.2 else "."
    sx, sy = rng.randint(1, 2), rng.randint(1, height)
    gx, gy = rng.randint(width - 1, width), rng.randint(1, height)
    grid[sy][sx], grid[gy][gx] = "S", "G"
    free = [c for c in cells if c not in ((sx, sy), (gx, gy))]
    rng.shuffle(free)
    if rng.random() < 0.4:
        (kx, ky), (dx, dy) = free.pop(), free.pop()
        grid[ky][kx], grid[dy][dx] = "a", "A"
    count, rules = 1, ""
    if rng.random() < 0.3:
        rocks = [free.pop() for _ in range(rng.randint(2, 3))]
        count *= len(rocks)
        rules = ("one_of { " + "; ".join(f"rock({x}, {y})" for x, y in rocks) + " }\n"
                 "blocked(X, Y) :- rock(X, Y).\n")
    marks = set()
    target = rng.choice([2, 2, 4, 4, 8, 8, 16, 32, 64])
    while free and count * 2 <= min(target, MAX_WORLDS):
        mark = rng.choice("??!") if count * 3 <= MAX_WORLDS else "?"
        x, y = free.pop()
        grid[y][x] = mark
        marks.add(mark)
        count *= 2 if mark == "?" else 3
    if count == 1:
        x, y = free.pop()
        grid[y][x] = "?"
        marks.add("?")
    if rng.random() < 0.3:  # an unknown start: the agent is in one of 2-3 `*` cells, S's among them
        k = rng.choice([2, 3])
        if count * k <= MAX_WORLDS and len(free) >= k - 1:
            grid[sy][sx] = "*"
            for _ in range(k - 1):
                x, y = free.pop()
                grid[y][x] = "*"
            marks.add("*")
    text = "grid {\n" + "\n".join("".join(row) for row in grid) + "\n}\n"
    if "?" in marks:
        text += 'legend "?" one_of("#", ".").\n'
    if "!" in marks:
        text += 'legend "!" one_of("b", "B", ".").\n'
    if "*" in marks:
        text += 'legend "*" one_cell("S", ".").\n'
    return text + rules
