"""Random worlds with hidden dynamics, and an independent reference of what a safe learner can reach.

`hidden_world(seed)` draws a small map as world-file text: walls, keys, doors whose letters may
name no key, `?` cells (legend `,` floor / `%` wall), `!` cells (`;` floor / `&` wall / `~` lava),
often around the goal,
and, in most worlds, the `warmth.` fact. `discoverable(text)` reads that text itself and decides,
over the truth and what the agent can learn of it, whether a goal is reachable without ever
risking lava: a monotone closure (moves are reversible and keys never used up), where a `!`
floor cell counts only once the agent could stand next to it on a cell with no lava beside.
It knows nothing of crl.
"""

from __future__ import annotations

import random

LEGEND = {",": "unknown_floor", "%": "unknown_wall", ";": "risky_floor", "&": "risky_wall", "~": "lava"}
STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def hidden_world(seed: int) -> str:
    rng = random.Random(seed)
    width, height = rng.randint(7, 9), rng.randint(6, 8)
    rows = [["#"] * width for _ in range(height)]
    inner = [(x, y) for y in range(1, height - 1) for x in range(1, width - 1)]
    for x, y in inner:
        rows[y][x] = "#" if rng.random() < 0.15 else "."
    cells = rng.sample(inner, len(inner))
    start, goal, *rest = cells
    rows[start[1]][start[0]] = "S"
    rows[goal[1]][goal[0]] = "G"
    keys = rng.sample("abc", rng.randint(0, 3))
    for letter in keys:
        x, y = rest.pop()
        rows[y][x] = letter
    for _ in range(rng.randint(0, 3)):
        x, y = rest.pop()
        rows[y][x] = rng.choice(keys + ["d"]).upper() if keys else "D"
    for _ in range(rng.randint(0, 6)):
        x, y = rest.pop()
        rows[y][x] = rng.choice(",,%;;&~~")
    if rng.random() < 0.7:  # wall the goal in with hidden cells and doors, so that they matter
        letters = [k.upper() for k in keys] + ["D"]
        for dx, dy in STEPS:
            x, y = goal[0] + dx, goal[1] + dy
            if 0 < x < width - 1 and 0 < y < height - 1 and rows[y][x] in ".#":
                rows[y][x] = rng.choice([*letters, ";", "&", "~", ",", "%", "#"])
    text = "grid {\n" + "\n".join("".join(row) for row in rows) + "\n}\n"
    text += "".join(f'legend "{char}" {pred}.\n' for char, pred in LEGEND.items())
    if rng.random() < 0.8:
        text += "warmth.\n"
    return text


def _map(text: str) -> list[str]:
    lines = text.split("\n")
    return lines[1:lines.index("}")]


def discoverable(text: str, known: bool = False) -> bool:
    """Whether a safe learner can reach a goal: the closure of what it can enter, from the truth.
    `known`: whether an agent that knows the truth can (it never needs to feel a `!` floor cell safe)."""
    at, reached = _closure(text, known)
    return any(at[cell] == "G" for cell in reached)


def shortest(text: str) -> int | None:
    """The fewest moves to a goal over the cells a safe learner can discover, by breadth-first search
    over (position, keys held) in the truth."""
    at, cells = _closure(text, False)
    start = next(cell for cell, c in at.items() if c == "S")
    frontier, seen, moves = [(start, frozenset())], {(start, frozenset())}, 0
    while frontier:
        if any(at[pos] == "G" for pos, _ in frontier):
            return moves
        following = []
        for pos, keys in frontier:
            for dx, dy in STEPS:
                nxt = (pos[0] + dx, pos[1] + dy)
                c = at.get(nxt, "#")
                if nxt not in cells or (c.isupper() and c not in "SG" and c.lower() not in keys):
                    continue
                state = (nxt, keys | {c} if c.islower() else keys)
                if state not in seen:
                    seen.add(state)
                    following.append(state)
        frontier, moves = following, moves + 1
    return None


def _closure(text: str, known: bool):
    rows = _map(text)
    warmth = "\nwarmth." in text
    at = {(x, y): c for y, row in enumerate(rows) for x, c in enumerate(row)}
    lava = {cell for cell, c in at.items() if c == "~"}

    def cool(cell) -> bool:
        return warmth and not any((cell[0] + dx, cell[1] + dy) in lava for dx, dy in STEPS)

    start = next(cell for cell, c in at.items() if c == "S")
    reached, keys = {start}, set()
    changed = True
    while changed:
        changed = False
        for cell in list(reached):
            for dx, dy in STEPS:
                nxt = (cell[0] + dx, cell[1] + dy)
                c = at.get(nxt, "#")
                if nxt in reached or c in "#%&~":
                    continue
                if c.isupper() and c not in "SG" and c.lower() not in keys:
                    continue
                if c == ";" and not known and not any((nxt[0] + ex, nxt[1] + ey) in reached and cool((nxt[0] + ex, nxt[1] + ey))
                                        for ex, ey in STEPS):
                    continue
                reached.add(nxt)
                if c.islower():
                    keys.add(c)
                changed = True
    return at, reached


def truth(text: str) -> dict:
    """What each hidden cell and door is, read off the text: for checking what a learner learned."""
    rows = _map(text)
    at = {(x, y): c for y, row in enumerate(rows) for x, c in enumerate(row)}
    return {"floor": {cell for cell, c in at.items() if c not in "#%&~"},
            "lava": {cell for cell, c in at.items() if c == "~"},
            "door_key": {cell: c.lower() for cell, c in at.items() if c.isupper() and c not in "SG"}}
