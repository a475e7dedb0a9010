"""An independent contingent planner for tests: value iteration over an AND-OR graph of belief states.

Reads a world's text with tests/belief_reference.py (the maps of every possible world, and its plain
single-world moves) and knows nothing of crl. What the agent observes in a cell is docs/worlds.md's
default: for each direction, what the cell next to it is, `(direction, "floor", "none")`, `(direction,
"key", letter)` or `(direction, "door", letter)`, nothing for a wall, the edge or a blocked cell; and whether
it stands on a goal, which ends the episode. A belief state is the set of (world, state) pairs still
consistent with what was observed; a move is allowed if it is valid in every one of them, and the worlds
then split by what they observe. Values are found by repeating Bellman updates until none changes.
"""

from __future__ import annotations

from collections import defaultdict, deque

from belief_reference import MOVES, _start, _step


def sees(world, pos) -> tuple:
    """What the agent observes at `pos` in `world`: a sorted tuple of (direction, kind, letter)."""
    rows, blocked = world
    out = []
    for move, (dx, dy) in MOVES.items():
        x, y = pos[0] + dx, pos[1] + dy
        if not (0 <= y < len(rows) and 0 <= x < len(rows[y])) or rows[y][x] == "#" or (x, y) in blocked:
            continue
        c = rows[y][x]
        if c.islower():
            out.append((move, "key", c))
        elif c.isupper() and c not in "SG":
            out.append((move, "door", c.lower()))
        else:
            out.append((move, "floor", "none"))
    return tuple(sorted(out))


def _split(maps, pairs, seen: dict) -> dict:
    groups = defaultdict(list)
    for w, state in pairs:
        if (w, state[0]) not in seen:  # what a world observes in a cell, worked out once
            seen[(w, state[0])] = sees(maps[w], state[0])
        groups[(seen[(w, state[0])], state[2])].append((w, state))
    return {label: frozenset(group) for label, group in groups.items()}


def contingent_depth(maps: list) -> int | None:
    """The fewest moves a policy needs, in the worst world, to reach a goal in every world; None if none can."""
    seen: dict = {}
    roots = _split(maps, [(w, _start(world)) for w, world in enumerate(maps)], seen)
    children: dict = {}
    queue = deque(roots.values())
    while queue:
        belief = queue.popleft()
        if belief in children:
            continue
        children[belief] = {}
        if next(iter(belief))[1][2]:
            continue
        for move in MOVES:
            after = [(w, _step(maps[w], state, move)) for w, state in belief]
            if all(state is not None for _, state in after):
                children[belief][move] = list(_split(maps, after, seen).values())
                queue.extend(children[belief][move])
    inf = float("inf")
    value = {b: 0 if next(iter(b))[1][2] else inf for b in children}
    changed = True
    while changed:
        changed = False
        for belief, out in children.items():
            for branches in out.values():
                v = 1 + max(value[c] for c in branches)
                if v < value[belief]:
                    value[belief], changed = v, True
    worst = max(value[b] for b in roots.values())
    return None if worst == inf else worst


def run(maps: list, w: int, tree: list) -> tuple[int, int, bool]:
    """A policy tree in the bundle's JSON run in world `w` by this module's own moves and observations:
    (moves made, invalid moves, whether it ended on a goal)."""
    state = _start(maps[w])

    def branch(nodes):
        label = [[list(row) for row in sees(maps[w], state[0])], state[2]]
        return next((n for n in nodes if [sorted(n["sees"]), n["goal"]] == [sorted(label[0]), label[1]]), None)

    node, made, invalid = branch(tree), 0, 0
    while node is not None and not node["goal"]:
        made += 1
        after = _step(maps[w], state, node["move"])
        if after is None:
            return made, invalid + 1, False
        state = after
        node = branch(node["then"])
    return made, invalid, node is not None and state[2]
