"""An independent search over joint states of a team, for checking crl's joint plans.

Shares no code with crl (it imports nothing from it): it reads the map text itself, with its
own reading of the team rules of docs/agents.md: digits are agents' starts, `G` goals (or the
per-agent goals given), `a`-`z` keys (one object each) or, for the letters in `codes`,
terminals where the code is read; `A`-`Z` doors that stay open once an agent holding the key
stepped on them, or code doors passable by agents who know the code. A joint step: every
agent moves or waits, except that at most one agent may instead tell a code it knows to an
agent on a neighbouring cell, which knows it from the next step. No two agents on one cell,
no two swapping cells. Blocked cells and forbidden moves are plain sets.

`solve` finds the least makespan by breadth-first search over joint states, then the least
sum of costs among plans of that makespan by a dynamic programme over the time-expanded
states with a done flag per agent (done: on its goal for good; each step costs one per agent
not done).

    >>> solve("#####\\n#1.G#\\n#####").makespan
    2
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

STEPS = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0), "wait": (0, 0)}


@dataclass(frozen=True)
class Answer:
    solvable: bool
    makespan: int | None
    sum_of_costs: int | None
    states: int


class Team:
    def __init__(self, text: str, goals: dict[int, set] | None, codes: set[str], blocked: set, no_move: set):
        rows = [line.rstrip() for line in text.split("\n")]
        while rows and not rows[0]:
            rows.pop(0)
        while rows and not rows[-1]:
            rows.pop()
        self.rows = rows
        self.codes = set(codes)
        self.blocked = set(blocked)
        self.no_move = set(no_move)
        self.starts: dict[int, tuple[int, int]] = {}
        self.keys: dict[tuple[int, int], str] = {}
        self.doors: dict[tuple[int, int], str] = {}
        all_goals = set()
        for y, row in enumerate(rows):
            for x, c in enumerate(row):
                if c.isdigit():
                    self.starts[int(c)] = (x, y)
                elif c == "G":
                    all_goals.add((x, y))
                elif c.islower():
                    self.keys[(x, y)] = c
                elif c.isupper() and c != "S":
                    self.doors[(x, y)] = c.lower()
        self.agents = sorted(self.starts)
        self.goals = {a: set(goals[a]) if goals and a in goals else all_goals for a in self.agents}

    def free(self, cell) -> bool:
        x, y = cell
        return 0 <= y < len(self.rows) and 0 <= x < len(self.rows[y]) and self.rows[y][x] != "#" \
            and cell not in self.blocked

    def start(self):
        n = len(self.agents)
        floor = frozenset(cell for cell, letter in self.keys.items() if letter not in self.codes)
        return (tuple(self.starts[a] for a in self.agents), (frozenset(),) * n, (frozenset(),) * n, frozenset(), floor)

    def successors(self, state):
        """Every joint state one step from `state`, with the index of the agent that told (or None)."""
        positions, keys, known, opened, floor = state
        n = len(positions)
        options = []
        for i in range(n):
            mine = []
            for name, (dx, dy) in STEPS.items():
                x, y = positions[i]
                target = (x + dx, y + dy)
                if name != "wait" and ((x, y, name) in self.no_move or not self.free(target)):
                    continue
                door = self.doors.get(target)
                if name != "wait" and door is not None:
                    if door in self.codes and door not in known[i]:
                        continue
                    if door not in self.codes and door not in keys[i] and door not in opened:
                        continue
                mine.append(("move", target))
            options.append(mine)
        tells = [None]
        for s in range(n):
            for r in range(n):
                (x, y), (x2, y2) = positions[s], positions[r]
                if s != r and abs(x - x2) + abs(y - y2) == 1:
                    tells += [(s, r, code) for code in sorted(known[s])]
        for tell in tells:
            choice = [opt if tell is None or i != tell[0] else [("move", positions[i])] for i, opt in enumerate(options)]
            for combo in product(*choice):
                targets = [target for _, target in combo]
                if len(set(targets)) < n:
                    continue
                if any(targets[i] == positions[j] and targets[j] == positions[i] and i != j
                       for i in range(n) for j in range(n)):
                    continue
                new_keys, new_known, new_opened, new_floor = list(keys), list(known), set(opened), set(floor)
                for i, cell in enumerate(targets):
                    if cell in new_floor:
                        new_floor.discard(cell)
                        new_keys[i] = new_keys[i] | {self.keys[cell]}
                    if self.keys.get(cell) in self.codes:
                        new_known[i] = new_known[i] | {self.keys[cell]}
                    door = self.doors.get(cell)
                    if door is not None and door not in self.codes and door in new_keys[i]:
                        new_opened.add(door)
                if tell is not None:
                    s, r, code = tell
                    new_known[r] = new_known[r] | {code}
                yield (tell[0] if tell else None,
                       (tuple(targets), tuple(new_keys), tuple(new_known), frozenset(new_opened), frozenset(new_floor)))

    def at_goals(self, state) -> bool:
        return all(cell in self.goals[a] for a, cell in zip(self.agents, state[0]))


def solve(text: str, goals: dict[int, set] | None = None, codes=(), blocked=(), no_move=()) -> Answer:
    team = Team(text, goals, set(codes), set(blocked), set(no_move))
    start = team.start()
    seen = {start}
    layer = [start]
    makespan = 0
    while not any(team.at_goals(s) for s in layer):
        nxt = []
        for state in layer:
            for _, succ in team.successors(state):
                if succ not in seen:
                    seen.add(succ)
                    nxt.append(succ)
        if not nxt:
            return Answer(False, None, None, len(seen))
        layer = nxt
        makespan += 1
    n = len(team.agents)
    on_goal = lambda state, i: state[0][i] in team.goals[team.agents[i]]  # noqa: E731
    costs: dict = {}
    for flags in product((0, 1), repeat=n):
        if all(not f or on_goal(start, i) for i, f in enumerate(flags)):
            costs[(start, flags)] = 0
    for _ in range(makespan):
        nxt: dict = {}
        for (state, flags), cost in costs.items():
            step_cost = cost + flags.count(0)
            for teller, succ in team.successors(state):
                if any(f and succ[0][i] != state[0][i] for i, f in enumerate(flags)):
                    continue  # a done agent stays
                if teller is not None and flags[teller]:
                    continue  # and does not tell
                options = [(1,) if f else ((0, 1) if on_goal(succ, i) else (0,)) for i, f in enumerate(flags)]
                for new_flags in product(*options):
                    key = (succ, new_flags)
                    if step_cost < nxt.get(key, step_cost + 1):
                        nxt[key] = step_cost
        costs = nxt
    best = min(cost for (state, flags), cost in costs.items() if all(flags))
    return Answer(True, makespan, best, len(seen))

