"""Contingent plans as proofs: a policy tree that branches on what the agent observes.

Owns: `plan_contingent(program) -> ContingentPlan` for a world with uncertain input, the
generated observation rules (`sense_rules()`, used when the world declares no `sense`) and
branch rules (`branch_rules(r)`: text made only from integers and fixed names), the policy tree
and one proof per world along the branch that world follows.

How (docs/worlds.md, Contingent plans), on the engine and the proofs of conformant.py:
1. Each world's own program, plus the observation rules, is evaluated once: its moves
   (`effect`, `no_move`, as for a conformant plan) and what the agent observes in each cell,
   `sense(X, Y, V1, ..., Vr)`. The moves of every world are derived by the engine in one shared
   program (`conformant._steps`, the same `wstep` facts); this module never moves an agent itself.
2. A belief state is the set of worlds still consistent with what was observed, with the agent's
   state (X, Y, M) in each. A move is allowed only if every world has a `wstep` for it; after it
   the worlds split by what they observe (the `sense` facts of the new cell, and whether it is a
   goal: the simulator ends an episode there). Every belief state reachable so is expanded, then
   each one's worst-case number of moves to a goal in all its worlds is found backwards, by
   increasing value (an AND-OR graph: a move is an OR choice, the observations after it an AND).
3. The tree is read off those values; a leaf is a set of worlds that have all reached a goal by
   one branch, the moves and observations from the root to it. Per world, the world's program
   plus `branch_rules(r)` and the branch as facts (`follow_move(I, D)`, `follow_sees(I, V...)`,
   `follow_length(N)`) proves `follow_goal(X, Y, M)`: every move of the branch is valid in that
   world, what it observes after each one is exactly the branch's label, and it ends on a goal.
   That is an ordinary crl-proof, and what the policy does in that world.
The simulator (crl/grid) then runs the policy in every world (observations from that world's
`sense` facts): 0 invalid actions and a goal in each, or crl refuses the plan.

Does not own: the worlds (crl/program/worlds.py), the moves of one world (the dynamics, and
`conformant._steps`), the simulator.
"""

from __future__ import annotations

import time
from collections import defaultdict, deque
from dataclasses import dataclass, field

from crl.engine import evaluate
from crl.errors import WorldError
from crl.grid import Simulator
from crl.planning.conformant import DIRECTIONS, _items, _steps, grid_world_programs, prove_following
from crl.planning.plan import with_rules
from crl.program import Program, build
from crl.program.program import _dynamics_items
from crl.proof import Proof

BRANCH_PREDICATES = ("sense_near", "follow_at", "follow_move", "follow_sees", "follow_wrong", "follow_ok", "follow_length",
                     "follow_goal")
MAX_BELIEF_STATES = 2_000_000
"""The most belief states a contingent search expands before it refuses (each is a set of world states)."""


@dataclass
class Node:
    """A node of the policy tree: the worlds that observed `sees` here; a move and the branches after
    it, or (a leaf) every world on a goal."""

    sees: tuple                     # the observation: a sorted tuple of sense tuples, and `done`
    done: bool
    worlds: list[int]               # 0-based worlds consistent with the branch to here
    move: str | None = None
    then: list["Node"] = field(default_factory=list)
    leaf: int | None = None         # a leaf's index in ContingentPlan.leaves


@dataclass
class Leaf:
    """A branch from the root to a leaf: the moves, the observation after each (index 0: at the start)."""

    moves: list[str]
    sees: list[tuple]
    worlds: list[int]


@dataclass
class ContingentPlan:
    """A policy tree (or why there is none), with a proof per world along the branch it follows."""

    solvable: bool
    tree: list[Node] = field(default_factory=list)              # one root per first observation
    leaves: list[Leaf] = field(default_factory=list)
    depth: int = 0                                              # the worst-case number of moves
    choices: list[list[str]] = field(default_factory=list)
    proofs: list[dict] = field(default_factory=list)            # per world: its proof's JSON, maybe without program
    program: dict = field(default_factory=dict)                 # the program and digest the proofs share
    leaf_of: list[int] = field(default_factory=list)            # per world: its leaf
    replays: list = field(default_factory=list)                 # per world: (moves, invalid, reached)
    sense_arity: int = 5
    explanation: str = ""
    beliefs: int = 0
    seconds: float = 0.0

    @property
    def invalid_actions(self) -> int:
        return sum(len(r[1]) for r in self.replays)


def sense_rules() -> str:
    """The default observation: in a cell the agent can stand on, what each cell next to it is,
    `sense(X, Y, D, floor, none)`, `sense(X, Y, D, key, K)` or `sense(X, Y, D, door, K)` with K the key's
    letter (no fact for a direction: a wall, the map's edge, or a cell the world blocks).

    The neighbours come first, `sense_near(X, Y, D, X2, Y2)`, so that each rule looks its neighbour up by
    its coordinates: a checker that joins a rule's atoms before its arithmetic (crl/checker) then reads
    each map cell once, not every pair of cells."""
    lines = []
    for move, (dx, dy) in DIRECTIONS.items():
        for place in ("floor(X, Y)", "door(_, X, Y)"):
            lines.append(f"sense_near(X, Y, {move}, X2, Y2) :- {place}, X2 = X + {dx}, Y2 = Y + {dy}.")
    near = "sense_near(X, Y, D, X2, Y2)"
    lines += [f"sense(X, Y, D, floor, none) :- {near}, floor(X2, Y2), not key(_, X2, Y2), not blocked(X2, Y2).",
              f"sense(X, Y, D, key, K) :- {near}, key(K, X2, Y2), not blocked(X2, Y2).",
              f"sense(X, Y, D, door, K) :- {near}, door(K, X2, Y2), not blocked(X2, Y2)."]
    return "\n".join(lines) + "\n"


def branch_rules(r: int) -> str:
    """One world's agent following a branch: its moves, what it must observe after each, and a goal at the end.

    >>> print(branch_rules(1).splitlines()[-1])
    follow_goal(X, Y, M) :- follow_at(I, X, Y, M), follow_length(I), follow_ok(I), goal(X, Y).
    """
    vs = "".join(f", V{i}" for i in range(1, r + 1))
    lines = ["follow_at(0, X, Y, 0) :- start(X, Y)."]
    for move, (dx, dy) in DIRECTIONS.items():
        lines.append(f"follow_at(I2, X2, Y2, M2) :- follow_at(I, X, Y, M), follow_move(I, {move}), not goal(X, Y), "
                     f"I2 = I + 1, X2 = X + {dx}, Y2 = Y + {dy}, effect(X2, Y2, N, G), M band N = N, M2 = M bor G, "
                     f"not no_move(X, Y, {move}).")
    lines += [f"follow_wrong(I) :- follow_at(I, X, Y, _), sense(X, Y{vs}), not follow_sees(I{vs}).",
              f"follow_wrong(I) :- follow_at(I, X, Y, _), follow_sees(I{vs}), not sense(X, Y{vs}).",
              "follow_ok(0) :- follow_at(0, _, _, _), not follow_wrong(0).",
              "follow_ok(I2) :- follow_ok(I), I2 = I + 1, follow_at(I2, _, _, _), not follow_wrong(I2).",
              "follow_goal(X, Y, M) :- follow_at(I, X, Y, M), follow_length(I), follow_ok(I), goal(X, Y)."]
    return "\n".join(lines) + "\n"


def _own_items(world_program: Program) -> list:
    own = list(world_program.items)
    shipped = _dynamics_items()
    return own[len(shipped):] if own[:len(shipped)] == shipped else own


def _sense_arity(first: Program) -> int | None:
    """The arity of the world's own `sense` rule, or None when it declares none."""
    if "sense" not in first.arities:
        return None
    arity, span = first.arities["sense"]
    if arity < 2:
        raise WorldError("an observation rule is sense(X, Y, ...): what the agent observes in cell (X, Y)", span,
                         hint="e.g. sense(X, Y, rock, yes) :- rock(X2, Y), X2 = X + 1. (docs/worlds.md)")
    return arity


def sense_arity(first: Program) -> int:
    """The arity of the observation relation: the world's own `sense`, else 5 (`sense_rules()`)."""
    return _sense_arity(first) or 5


def sensing_program(first: Program, extra: str = "") -> Program:
    """World 1's program with the observation rules (its own `sense`, or `sense_rules()`) and `extra` rules."""
    text = ("" if _sense_arity(first) is not None else sense_rules()) + extra
    return build(_own_items(first) + (list(_items("<observation and branch rules>", text)) if text else []),
                 first.source)


def plan_contingent(program: Program) -> ContingentPlan:
    """A policy tree minimising the worst-case number of moves to a goal, in every possible world."""
    started = time.perf_counter()
    programs = grid_world_programs(program, BRANCH_PREDICATES, "contingent")
    worlds = program.worlds
    arity = sense_arity(programs[0])
    base = branch_base(programs[0], arity)  # the branch rules too: built once, for the search's evaluations and the proofs
    choices = [worlds.choices(i) for i in range(len(programs))]
    # One world at a time, keeping only what the search and the simulator read of its model.
    sensed, seen, sims, sees = [], [], [], []
    for i, world_program in enumerate(programs):
        p = on_base(base, programs, i, worlds)
        model = evaluate(p, proofs=False, goals=["effect", "no_move", "blocked", "sense"])
        sensed.append(p)
        seen.append(_Facts({pred: model.facts(pred) for pred in ("effect", "no_move") if model.relation(pred)}))
        sims.append(with_rules(p.world, model))
        cells: dict = defaultdict(list)
        if model.relation("sense"):
            for row in model.facts("sense"):
                cells[row[:2]].append(row[2:])
        sees.append({cell: tuple(sorted(rows, key=repr)) for cell, rows in cells.items()})
        del model
    steps = _steps(sensed, seen)
    del seen
    moves: dict = defaultdict(dict)   # (world, x, y, m) -> direction -> (x2, y2, m2)
    for w, d, x, y, m, x2, y2, m2 in steps.pop("wstep"):
        moves[(w - 1, x, y, m)][d] = (x2, y2, m2)
    goals = [p.world.goals for p in sensed]
    starts = [(i, *p.world.start, 0) for i, p in enumerate(sensed)]
    search = _Search(moves, sees, goals)
    roots = search.split(starts)
    search.solve(roots)
    unsolved = [key for key in roots.values() if key not in search.value]
    if unsolved:
        lost, beliefs = search.worlds(unsolved[0]), len(search.edges)
        alone = next((w for w in range(len(programs)) if search.alone(starts[w])), None)
        if alone is not None:
            named, why = f"world {alone + 1} ({_named(choices[alone])})", "it has no plan of its own"
        else:
            named = "; ".join(f"world {w + 1} ({_named(choices[w])})" for w in lost[:8])
            named += f"; and {len(lost) - 8} more" if len(lost) > 8 else ""
            why = "they observe the same things from the start, and no policy reaches a goal in all of them"
        return ContingentPlan(False, choices=choices, explanation=f"no contingent plan: {named}: {why}",
                              beliefs=beliefs, seconds=time.perf_counter() - started, sense_arity=arity)
    leaves: list[Leaf] = []
    tree = [search.tree(label, key, [], [], leaves) for label, key in sorted(roots.items(), key=repr)]
    depth = max(search.value[key] for key in roots.values())
    leaf_of = [0] * len(programs)
    for k, leaf in enumerate(leaves):
        for w in leaf.worlds:
            leaf_of[w] = k
    beliefs = len(search.edges)
    del search, moves
    proofs, shared = prove_branches(program, programs, leaves, arity, base)
    result = ContingentPlan(True, tree, leaves, depth, choices, proofs, shared, leaf_of, sense_arity=arity,
                            beliefs=beliefs, seconds=0.0)
    for i, world in enumerate(sims):
        replay = run_policy(result, Simulator(world), sees[i])
        if replay[1] or not replay[2]:
            raise WorldError(f"the policy does not run in world {i + 1} ({_named(choices[i])})", code="plan_mismatch",
                             hint="the world's rules and its map disagree (docs/gridworld.md)")
        result.replays.append(replay)
    result.seconds = time.perf_counter() - started
    return result


class _Facts:
    """What the search reads of one world's model: the facts of a few predicates."""

    def __init__(self, facts: dict):
        self._facts = facts

    def relation(self, pred: str):
        return self._facts.get(pred)

    def facts(self, pred: str) -> set:
        return self._facts.get(pred, set())


def on_base(base: Program, programs: list[Program], i: int, worlds) -> Program:
    """World `i` (its program `programs[i]`) on `base`, a program built from world 1's items plus more rules:
    `base` with the facts in which world i differs from world 1, as `Worlds.program(i, base)` makes it,
    without reading the world's items again."""
    first, mine = programs[0], programs[i]
    if i == 0:
        return base
    if mine.rules is not first.rules:  # a world with a predicate of its own was built whole
        return worlds.program(i, base=base)
    empty: set = set()
    changes = {pred: (rows - first.facts.get(pred, empty), first.facts.get(pred, empty) - rows)
               for pred, rows in mine.facts.items() if rows is not first.facts.get(pred)}
    out = base.with_facts(changes)
    out.world, out.worlds, out.items = mine.world, None, None
    return out


def _named(choices: list) -> str:
    return ", ".join(choices) or "no choice"


class _Search:
    """The AND-OR graph of belief states over the engine's moves, and its worst-case values.

    Worlds are shared, not followed one by one: a set of worlds is a bit mask (bit w for world w),
    and for each agent state (x, y, m) the worlds are grouped once by what each move does there
    (`valid`, `target`) and by what they observe there (`seen`). A belief state's key is then a
    sorted tuple of (state, mask), the worlds still consistent and where the agent is in them, and
    a move costs a few mask operations per state of the belief, whatever the number of worlds.
    Each key is numbered once (`ids`, `keys`), and the graph is over those numbers: `edges[k][d]` are the numbers of the belief states after move d, one per observation;
    `value[key]` the fewest moves that reach a goal in all its worlds whatever they observe."""

    def __init__(self, moves: dict, sees: list, goals: list):
        self.sees, self.goals = sees, goals
        self.valid: dict = defaultdict(lambda: dict.fromkeys(DIRECTIONS, 0))   # state -> d -> worlds
        self.target: dict = defaultdict(lambda: {d: defaultdict(int) for d in DIRECTIONS})  # state -> d -> after
        for (w, x, y, m), out in moves.items():
            bit = 1 << w
            valid, target = self.valid[(x, y, m)], self.target[(x, y, m)]
            for d, after in out.items():
                valid[d] |= bit
                target[d][after] |= bit
        self.seen: dict = {}    # state -> observation label -> worlds, filled as states are met
        self.clear()

    def clear(self) -> None:
        """Forget the graph and its values, keeping what the worlds' moves and observations are."""
        self.edges: dict = {}
        self.done: set = set()
        self.value: dict = {}
        self.ids: dict = {}     # key -> its number
        self.keys: list = []    # number -> key
        self.labels: list = []  # number -> what its worlds observed

    def observed(self, state, mask: int) -> dict:
        """The worlds of `mask` at `state`, by what they observe there (computed once per state for every world)."""
        groups = self.seen.get(state)
        if groups is None:
            groups = self.seen[state] = defaultdict(int)
            cell = state[:2]
            for w in range(len(self.sees)):
                groups[(self.sees[w].get(cell, ()), cell in self.goals[w])] |= 1 << w
        return groups

    def split(self, states) -> dict:
        """The belief states that the (world, x, y, m) of `states` fall into, keyed by what they observe."""
        at: dict = defaultdict(int)
        for w, x, y, m in states:
            at[(x, y, m)] |= 1 << w
        return self._split(at)

    def _split(self, at: dict) -> dict:
        parts: dict = defaultdict(dict)
        for state, mask in at.items():
            for label, worlds in self.observed(state, mask).items():
                both = mask & worlds
                if both:
                    parts[label][state] = both
        out = {}
        for label, part in parts.items():
            key = tuple(sorted(part.items()))
            k = self.ids.get(key)
            if k is None:
                k = self.ids[key] = len(self.keys)
                self.keys.append(key)
                self.labels.append(label)
            out[label] = k
        return out

    def worlds(self, k: int) -> list[int]:
        """The 0-based worlds of belief state number `k`, in order."""
        mask = 0
        for _, worlds in self.keys[k]:
            mask |= worlds
        return [w for w, bit in enumerate(reversed(bin(mask)[2:])) if bit == "1"]

    def expand(self, roots) -> None:
        queue = deque(k for k in roots if k not in self.edges)
        for key in queue:
            self.edges.setdefault(key, {})
        while queue:
            key = queue.popleft()
            if self.labels[key][1]:
                self.done.add(key)
                continue
            out = self.edges[key]
            for d in DIRECTIONS:
                at: dict = defaultdict(int)
                for state, mask in self.keys[key]:
                    if mask & ~self.valid[state][d]:
                        break
                    for after, worlds in self.target[state][d].items():
                        both = mask & worlds
                        if both:
                            at[after] |= both
                else:
                    children = self._split(at)
                    out[d] = children
                    for child in children.values():
                        if child not in self.edges:
                            if len(self.edges) >= MAX_BELIEF_STATES:
                                raise WorldError(f"the contingent search passed {MAX_BELIEF_STATES:,} belief "
                                                 "states", code="too_many_worlds",
                                                 hint="make fewer inputs uncertain, or the map smaller")
                            self.edges[child] = {}
                            queue.append(child)

    def solve(self, roots: dict) -> None:
        """Values by increasing worst case: a (state, move) is solved when its last branch is."""
        self.expand(roots.values())
        parents: dict = defaultdict(list)
        waiting: dict = {}
        for key, out in self.edges.items():
            for d, children in out.items():
                waiting[(key, d)] = len(children)
                for child in children.values():
                    parents[child].append((key, d))
        frontier = list(self.done)
        for key in frontier:
            self.value[key] = 0
        level = 0
        while frontier:
            following = []
            for child in frontier:
                for pair in parents[child]:
                    waiting[pair] -= 1
                    if waiting[pair] == 0 and pair[0] not in self.value:
                        self.value[pair[0]] = level + 1
                        following.append(pair[0])
            frontier, level = following, level + 1

    def alone(self, start) -> bool:
        """Whether one world has no plan of its own (the graph searched so far is forgotten)."""
        self.clear()
        roots = self.split([start])
        self.solve(roots)
        return any(key not in self.value for key in roots.values())

    def tree(self, label, key, moves, seen, leaves) -> Node:
        worlds = self.worlds(key)
        seen = seen + [label[0]]
        if key in self.done:
            leaves.append(Leaf(list(moves), seen, worlds))
            return Node(label[0], True, worlds, leaf=len(leaves) - 1)
        best = min((d for d, children in self.edges[key].items()
                    if all(c in self.value for c in children.values())),
                   key=lambda d: (max(self.value[c] for c in self.edges[key][d].values()), list(DIRECTIONS).index(d)))
        then = [self.tree(lab, child, moves + [best], seen, leaves)
                for lab, child in sorted(self.edges[key][best].items(), key=repr)]
        return Node(label[0], False, worlds, best, then)


def branch_program(base: Program, leaf: Leaf) -> Program:
    """`base` (a world's program with the branch rules) following `leaf`'s branch."""
    return base.with_facts({"follow_move": ({(i, d) for i, d in enumerate(leaf.moves)}, set()),
                            "follow_sees": ({(i, *row) for i, rows in enumerate(leaf.sees) for row in rows}, set()),
                            "follow_length": ({(len(leaf.moves),)}, set())})


def prove_branches(program: Program, programs: list[Program], leaves: list[Leaf], arity: int,
                   base: Program | None = None) -> tuple[list, dict]:
    """Per world, the proof that it follows its leaf's branch to a goal (`programs`: every world's program), as
    JSON; and the program every proof is in, once (docs/proof-format.md, Contingent plans): a proof in it
    leaves out its `program` and `program_sha256`. Each proof is turned into JSON at once, so that its
    model (every fact of its world) is not kept.

    The program JSON is a function of the rules alone, and the worlds' programs made by `with_facts` share
    one rules list: a proof in a program with the shared program's rules (the same list) is encoded without
    its program, neither copied nor hashed; any other (a world built whole) is encoded whole and compared
    by its digest."""
    base = base if base is not None else branch_base(programs[0], arity)
    proofs: list = [None] * len(program.worlds)
    shared: dict = {}
    shared_rules = None   # the rules list whose program JSON is `shared`
    for leaf in leaves:
        mine = branch_program(base, leaf)
        for w in leaf.worlds:
            world_program = on_base(mine, programs, w, program.worlds)
            found = prove_branch(world_program)
            if world_program.rules is shared_rules:
                proofs[w] = found.to_json(program=False)
                continue
            proof = found.to_json()
            if not shared:
                shared = {"program": proof["program"], "program_sha256": proof["program_sha256"]}
                shared_rules = world_program.rules
            if proof["program_sha256"] == shared["program_sha256"]:
                del proof["program"], proof["program_sha256"]
            proofs[w] = proof
    return proofs, shared


def branch_base(first: Program, arity: int) -> Program:
    """World 1's program with the observation and branch rules (facts of no branch yet)."""
    return sensing_program(first, branch_rules(arity - 2))


def prove_branch(program: Program) -> Proof:
    return prove_following(program, "the branch does not reach a goal in this world")


def run_policy(result: ContingentPlan, simulator: Simulator, sees: dict) -> tuple[list[str], list, bool]:
    """The policy run by the simulator in one world, observing with `sees` (cell -> sense tuples):
    the moves made, the invalid ones, and whether it ended on a goal."""
    state = simulator.reset()
    goals = simulator.world.goals

    def branch(nodes):
        label = (sees.get(state.pos, ()), state.pos in goals)
        return next((node for node in nodes if (node.sees, node.done) == label), None)

    node, made, invalid = branch(result.tree), [], []
    while node is not None and not node.done:
        made.append(node.move)
        state, valid, reason = simulator.step(state, node.move)
        if not valid:
            invalid.append((len(made) - 1, node.move, reason))
        node = branch(node.then)
    return made, invalid, node is not None and state.pos in goals


def _shown(value) -> str:
    return str(value)


def observation_text(sees: tuple) -> str:
    """An observation as the agent's sense facts without the cell: `down 0 0; right 0 1`."""
    return "; ".join(" ".join(map(_shown, row)) for row in sees) or "nothing"


def _worlds_text(worlds: list[int]) -> str:
    shown = ", ".join(str(w + 1) for w in sorted(worlds)[:12]) + (", ..." if len(worlds) > 12 else "")
    return f"world{'s' if len(worlds) > 1 else ''} {shown}"


def _chain(node: Node) -> tuple[list[str], Node]:
    """The moves from `node` while the policy does not branch, and the node where it branches or ends."""
    moves = []
    while not node.done and len(node.then) == 1:
        moves.append(node.move)
        node = node.then[0]
    if not node.done:
        moves.append(node.move)
    return moves, node


def tree_text(result: ContingentPlan) -> str:
    """The policy as an indented tree: at each branch what is observed, the worlds, the moves until the next."""
    lines: list[str] = []

    def show(node: Node, depth: int, indent: str) -> None:
        moves, end = _chain(node)
        head = f"{indent}- observe [{observation_text(node.sees)}] ({_worlds_text(node.worlds)}): "
        total = depth + len(moves)
        if end.done:
            lines.append(head + (" ".join(moves) + ", " if moves else "") + f"goal after {total} moves")
            return
        lines.append(head + " ".join(moves))
        for child in end.then:
            show(child, total, indent + "  ")

    for root in result.tree:
        show(root, 0, "")
    return "\n".join(lines) + "\n"


def tree_json(node: Node) -> dict:
    out = {"sees": [list(row) for row in node.sees], "goal": node.done, "worlds": [w + 1 for w in node.worlds]}
    if node.done:
        return out | {"leaf": node.leaf}
    return out | {"move": node.move, "then": [tree_json(child) for child in node.then]}


def tree_svg(result: ContingentPlan) -> str:
    """The policy's branches as an SVG picture: a box per stretch without a branch (its worlds and moves),
    a line per observation to the next box, written as plain text."""
    from xml.sax.saxutils import escape

    boxes: list[tuple[int, float, list[str]]] = []   # (level, x slot, text lines)
    lines: list[tuple[int, float, int, float]] = []
    slot = [0]

    def place(node: Node, level: int) -> float:
        moves, end = _chain(node)
        text = [f"see {observation_text(node.sees)}"[:60], _worlds_text(node.worlds)[:60],
                (" ".join(moves) or "(no move)")[:60]]
        if end.done:
            x = float(slot[0])
            slot[0] += 1
            boxes.append((level, x, text + ["goal"]))
            return x
        xs = [place(child, level + 1) for child in end.then]
        x = sum(xs) / len(xs)
        for cx in xs:
            lines.append((level, x, level + 1, cx))
        boxes.append((level, x, text))
        return x

    for root in result.tree:
        place(root, 0)
    w, h, gap_x, gap_y = 230, 74, 20, 40
    width = max(1, slot[0]) * (w + gap_x) + gap_x
    height = (max(b[0] for b in boxes) + 1) * (h + gap_y) + gap_y if boxes else h
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="monospace" font-size="11">']
    left = lambda x: gap_x + x * (w + gap_x)  # noqa: E731
    top = lambda level: gap_y + level * (h + gap_y)  # noqa: E731
    for a, xa, b, xb in lines:
        out.append(f'<line x1="{left(xa) + w / 2:.0f}" y1="{top(a) + h}" x2="{left(xb) + w / 2:.0f}" '
                   f'y2="{top(b)}" stroke="#555"/>')
    for level, x, text in boxes:
        fill = "#d9f2d9" if text[-1] == "goal" else "#eef"
        out.append(f'<rect x="{left(x):.0f}" y="{top(level)}" width="{w}" height="{h}" fill="{fill}" stroke="#333"/>')
        for i, line in enumerate(text):
            out.append(f'<text x="{left(x) + 6:.0f}" y="{top(level) + 16 + 16 * i}">{escape(line)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"
