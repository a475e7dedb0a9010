"""Random worlds with hidden dynamics, and an independent reference of what a safe learner can reach.

`hidden_world(seed)` draws a small map as world-file text: walls, keys, doors whose letters may
name no key, `?` cells (legend `,` floor / `%` wall), `!` cells (`;` floor / `&` wall / `~` lava),
often around the goal, in about half of them one-way cells `*` (`^` `=` `<` `>`: floor that may
be left only up, down, left or right), and, in most worlds, the `warmth.` fact.
`discoverable(text)` reads that text itself and decides, over the truth and what the agent can
learn of it, whether a goal is reachable without ever risking lava: a breadth-first search over
(position, keys held) from the start in the truth (one-way cells make moves irreversible; every
episode starts again from S, and keys are never used up), where a `!` floor cell counts only once
the agent could stand next to it, in a state that search reaches, on a cell with no lava beside;
the search is repeated until that set of cells stops growing. It knows nothing of crl.
"""

from __future__ import annotations

import random

LEGEND = {",": "unknown_floor", "%": "unknown_wall", ";": "risky_floor", "&": "risky_wall", "~": "lava",
          "^": "oneway_up", "=": "oneway_down", "<": "oneway_left", ">": "oneway_right"}
STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))
ONEWAY = {"^": (0, -1), "=": (0, 1), "<": (-1, 0), ">": (1, 0)}
NAMES = {(0, -1): "up", (0, 1): "down", (-1, 0): "left", (1, 0): "right"}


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
    ways = random.Random(seed + 100_000)  # its own draws, so that the rest of each world stays as it was
    if ways.random() < 0.5:
        plain = [(x, y) for x, y in inner if rows[y][x] == "."]
        beside = [c for c in plain if any((c[0] + dx, c[1] + dy) in (start, goal) for dx, dy in STEPS)]
        chosen = ways.sample(plain, min(len(plain), ways.randint(1, 3)))
        if beside and ways.random() < 0.5:
            chosen.append(ways.choice(beside))
        for x, y in chosen:
            rows[y][x] = ways.choice("^=<>")
    text = "grid {\n" + "\n".join("".join(row) for row in rows) + "\n}\n"
    text += "".join(f'legend "{char}" {pred}.\n' for char, pred in LEGEND.items())
    if rng.random() < 0.8:
        text += "warmth.\n"
    return text


def _map(text: str) -> list[str]:
    lines = text.split("\n")
    return lines[lines.index("grid {") + 1:lines.index("}")]


def discoverable(text: str, known: bool = False) -> bool:
    """Whether a safe learner can reach a goal in the truth, learning what it can safely learn.
    `known`: whether an agent that knows the truth can (it never needs to feel a `!` floor cell safe)."""
    return shortest(text, known) is not None


def shortest(text: str, known: bool = False) -> int | None:
    """The fewest moves to a goal over what a safe learner can discover, or None."""
    at, distance = _closure(text, known)
    found = [moves for (pos, _keys), moves in distance.items() if at[pos] == "G"]
    return min(found) if found else None


def _closure(text: str, known: bool):
    """The map, and the distance from the start of every state (position, keys held) a safe learner can
    reach: breadth-first search with the `!` floor cells proved safe so far, until no more are."""
    rows = _map(text)
    warmth = "\nwarmth." in text
    at = {(x, y): c for y, row in enumerate(rows) for x, c in enumerate(row)}
    lava = {cell for cell, c in at.items() if c == "~"}
    start = next(cell for cell, c in at.items() if c == "S")

    def cool(cell) -> bool:
        return warmth and not any((cell[0] + dx, cell[1] + dy) in lava for dx, dy in STEPS)

    safe: set = set()
    while True:
        distance = _search(at, start, safe, known)
        felt = {(x + dx, y + dy) for (x, y), _keys in distance if cool((x, y)) for dx, dy in STEPS}
        if felt <= safe:
            return at, distance
        safe |= felt


def _search(at: dict, start, safe: set, known: bool) -> dict:
    distance = {(start, frozenset()): 0}
    frontier = [(start, frozenset())]
    while frontier:
        following = []
        for pos, keys in frontier:
            c = at[pos]
            for dx, dy in [ONEWAY[c]] if c in ONEWAY else STEPS:
                nxt = (pos[0] + dx, pos[1] + dy)
                d = at.get(nxt, "#")
                if d in "#%&~" or (d.isupper() and d not in "SG" and d.lower() not in keys):
                    continue
                if d == ";" and not known and nxt not in safe:
                    continue
                state = (nxt, keys | {d} if d.islower() else keys)
                if state not in distance:
                    distance[state] = distance[(pos, keys)] + 1
                    following.append(state)
        frontier = following
    return distance


def truth(text: str) -> dict:
    """What each hidden cell and door is, read off the text: for checking what a learner learned."""
    rows = _map(text)
    at = {(x, y): c for y, row in enumerate(rows) for x, c in enumerate(row)}
    return {"floor": {cell for cell, c in at.items() if c not in "#%&~"},
            "lava": {cell for cell, c in at.items() if c == "~"},
            "door_key": {cell: c.lower() for cell, c in at.items() if c.isupper() and c not in "SG"},
            "oneway": {cell: NAMES[ONEWAY[c]] for cell, c in at.items() if c in ONEWAY}}
