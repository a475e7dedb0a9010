"""Conformant plans as proofs: one move sequence that reaches a goal in every possible world.

Owns: `plan_conformant(program) -> ConformantPlan` for a world with uncertain input
(crl/program/worlds.py), the generated rules (`step_rules()`, the moves of every world over
world-tagged facts, which the contingent planner searches; `follow_rules()`: text made only from
integers and fixed names, never from the user's program), and the proof per world.

How (docs/worlds.md), in three stages that share the work between worlds:
1. The engine evaluates world 0's program for the cells it lets the agent enter (`effect`), the
   moves it forbids (`no_move`) and the cells it blocks, and keeps that model up to date
   (crl/engine/maintain.py) as its input becomes each other world's: a world costs what its
   choices change. The facts go into one table, each with the mask of the worlds it holds in.
2. A breadth-first search over compact belief states: a belief is a sorted tuple of groups
   (x, y, keys, worlds), the worlds of a group being in the same state; worlds on a goal are
   done and leave it. A move is taken only if it is valid in every world of every group, as the
   table of stage 1 says. The first empty belief is reached by a shortest conformant plan.
3. Per world, the world's own program plus `follow_rules()` and the moves as `follow_move(I, D)`
   facts proves `follow_goal(X, Y, M)`: that world's agent makes every move validly and ends on
   a goal. That proof is an ordinary crl-proof; `crl check` verifies it unchanged. World 0's
   follow program is evaluated once and kept up to date world by world; each world's proof is
   world 0's with the steps whose derivation changed extracted again from that world's model.
The simulator (crl/grid) then replays the moves in every world; none may be invalid.

When no conformant plan exists, the conflicting worlds are named: a world with no plan of its
own, else a smallest-by-deletion set of worlds with no common plan (the table of stage 1 is
shared by every such re-search).

Does not own: the worlds (crl/program/worlds.py), the single-world dynamics or the simulator.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field

from crl.engine import evaluate
from crl.engine.maintain import Maintained
from crl.errors import Source, UsageError, WorldError
from crl.grid import Simulator, World
from crl.program import Program, build
from crl.program.program import _dynamics_items
from crl.proof import Node, Proof, extract, extract_into
from crl.syntax.parse import parse_text

DIRECTIONS = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}
FOLLOW_PREDICATES = ("follow_at", "follow_move", "follow_length", "follow_goal")


@dataclass
class ConformantPlan:
    """A conformant plan (or why there is none): the moves, and per world its choices, proof and replay."""

    solvable: bool
    moves: list[str] = field(default_factory=list)
    choices: list[list[str]] = field(default_factory=list)     # each world's choices
    proofs: list[Proof] = field(default_factory=list)          # per world: follow_goal from its program
    replays: list = field(default_factory=list)                # per world: the simulator's replay
    conflict: list[int] = field(default_factory=list)          # unsolvable: the worlds that conflict
    explanation: str = ""
    beliefs: int = 0                                           # belief states derived
    seconds: float = 0.0

    @property
    def length(self) -> int:
        return len(self.moves)

    @property
    def invalid_actions(self) -> int:
        return sum(len(r.invalid) for r in self.replays)


def step_rules() -> str:
    """The single-world moves over states, lifted to carry the world's number W."""
    lines = ["wat(W, X, Y, 0) :- wstart(W, X, Y)."]
    for move, (dx, dy) in DIRECTIONS.items():
        lines.append(f"wstep(W, {move}, X, Y, M, X2, Y2, M2) :- wat(W, X, Y, M), not wgoal(W, X, Y), "
                     f"X2 = X + {dx}, Y2 = Y + {dy}, weffect(W, X2, Y2, N, G), M band N = N, M2 = M bor G, "
                     f"not wno_move(W, X, Y, {move}).")
        lines.append(f"wstep(W, {move}, X, Y, M, X, Y, M) :- wat(W, X, Y, M), wgoal(W, X, Y).")
    lines.append("wat(W, X2, Y2, M2) :- wstep(W, _, _, _, _, X2, Y2, M2).")
    return "\n".join(lines) + "\n"


def follow_rules() -> str:
    """One world's agent following the moves `follow_move(I, D)`, `follow_length(N)` of them."""
    lines = ["follow_at(0, X, Y, 0) :- start(X, Y)."]
    for move, (dx, dy) in DIRECTIONS.items():
        lines.append(f"follow_at(I2, X2, Y2, M2) :- follow_at(I, X, Y, M), follow_move(I, {move}), not goal(X, Y), "
                     f"I2 = I + 1, X2 = X + {dx}, Y2 = Y + {dy}, effect(X2, Y2, N, G), M band N = N, M2 = M bor G, "
                     f"not no_move(X, Y, {move}).")
    lines.append("follow_at(I2, X, Y, M) :- follow_at(I, X, Y, M), goal(X, Y), follow_move(I, _), I2 = I + 1.")
    lines.append("follow_goal(X, Y, M) :- follow_at(I, X, Y, M), follow_length(I), goal(X, Y).")
    return "\n".join(lines) + "\n"


@functools.cache
def _items(name: str, text: str):
    return parse_text(text, Source(name, text)).items


@functools.cache
def _rules_only(items) -> Program:
    """The program of generated `items` without facts, built once: each use is a copy with its facts."""
    return build(list(items))


def _generated(items, facts: dict[str, set]) -> Program:
    """The program of generated `items` (rules whose facts are all given) with `facts`, which the engine
    derived (so already checked values): the rules built once, their strata and compiled joins shared."""
    program = _rules_only(items)
    return program.with_facts({pred: (set(rows), set()) for pred, rows in facts.items()})


def world_programs(program: Program) -> list[Program]:
    """The program of every possible world of `program`, each an ordinary world."""
    if program.worlds is None:
        raise UsageError(f"{program.source} has no uncertain input",
                         hint="a conformant plan needs one_of { ... } or an uncertain legend entry (docs/worlds.md)")
    worlds = program.worlds
    return [worlds.program(i) for i in range(len(worlds))]



def grid_world_programs(program: Program, reserved, planner: str) -> list[Program]:
    """`world_programs(program)`, refused unless each world has a map and uses none of the names `reserved`."""
    programs = world_programs(program)
    for world_program in programs:
        if world_program.world is None:
            raise UsageError(f"{program.source} has no grid block", hint="a world file holds a `grid { ... }` map")
        clash = [p for p in reserved if p in world_program.arities]
        if clash:
            raise WorldError(f"the world uses {clash[0]}, a name the {planner} planner reserves",
                             world_program.arities[clash[0]][1], hint=f"rename it; reserved: {', '.join(reserved)}")
    return programs

def plan_conformant(program: Program) -> ConformantPlan:
    """The shortest move sequence that, in every possible world, is valid and ends on a goal."""
    started = time.perf_counter()
    programs = grid_world_programs(program, FOLLOW_PREDICATES, "conformant")
    choices = [program.worlds.choices(i) for i in range(len(programs))]
    table = _table(programs)
    every = (1 << len(programs)) - 1
    moves, beliefs = _search(table, every)
    if moves is None:
        conflict = _conflict(table, len(programs))
        named = "; ".join(f"world {i + 1} ({', '.join(choices[i]) or 'no choice'})" for i in conflict)
        why = ("it has no plan of its own" if len(conflict) == 1
               else "no single move sequence reaches a goal in all of them")
        return ConformantPlan(False, choices=choices, conflict=conflict, beliefs=beliefs,
                              explanation=f"no conformant plan: {named}: {why}",
                              seconds=time.perf_counter() - started)
    proofs = _prove_all(programs, moves)
    replays = [Simulator(_with_own(world_program.world, table, w)).replay(moves)
               for w, world_program in enumerate(programs)]
    for i, replay in enumerate(replays):
        if replay.invalid or not replay.reached_goal:
            raise WorldError(f"the conformant plan does not replay in world {i + 1} ({', '.join(choices[i])})",
                             code="plan_mismatch", hint="the world's rules and its map disagree (docs/gridworld.md)")
    return ConformantPlan(True, moves, choices, proofs, replays, beliefs=beliefs,
                          seconds=time.perf_counter() - started)


def _changes(program: Program, base: Program) -> dict[str, tuple[set, set]]:
    """How `program`'s input facts differ from `base`'s, as {pred: (added, removed)}. A world's
    program shares every unchanged fact set with world 0's (`Worlds.program`), so only the
    predicates its choices change are compared."""
    out = {}
    for pred in program.facts.keys() | base.facts.keys():
        mine, theirs = program.facts.get(pred, set()), base.facts.get(pred, set())
        if mine is not theirs and mine != theirs:
            out[pred] = (mine - theirs, theirs - mine)
    return out


def _maintained_worlds(programs: list[Program], maintained: Maintained, preds: tuple[str, ...]):
    """Per world after world 0, the facts of `preds` that may differ from world 0's
    ({(pred, row): present in this world}), read off one model of world 0 kept up to date
    (crl/engine/maintain.py) as its input moves from world to world: a world costs what its
    choices change, not a whole evaluation."""
    first = programs[0]
    current: dict[str, tuple[set, set]] = {}
    ever: set = set()
    for world_program in programs[1:]:
        wanted = _changes(world_program, first)
        add, remove = {}, {}
        for pred in wanted.keys() | current.keys():
            target = world_program.facts.get(pred, set())
            now = maintained.inputs.get(pred, set())
            add[pred], remove[pred] = target - now, now - target
        model = maintained.update(add=add, remove=remove)
        current = wanted
        ever |= {key for key in maintained.touched if key[0] in preds}
        inputs = {(pred, row) for given in (add, remove) for pred, rows in given.items() for row in rows}
        yield {key: model.contains(*key) for key in ever}, model, inputs


def _table(programs: list[Program]) -> dict:
    """Stage 1: every world's moves, from its own program's `effect`, `no_move` and `blocked`
    facts, derived by the engine for world 0 and kept up to date for each other world. World w
    is bit w of a mask: `effect[cell]` lists (N, G, worlds), `no_move[(x, y, move)]`, `goal[cell]`,
    `start[cell]` and `blocked[cell]` are masks of worlds."""
    maintained = Maintained(programs[0], goals=["effect", "no_move", "blocked"])
    model = maintained.model
    every = (1 << len(programs)) - 1
    masks: dict[str, dict] = {"effect": {}, "no_move": {}, "blocked": {}}
    for pred, rows in masks.items():
        if model.relation(pred):
            rows.update(dict.fromkeys(model.facts(pred), every))
    for w, (differs, _, _) in enumerate(_maintained_worlds(programs, maintained, tuple(masks)), start=1):
        bit = 1 << w
        for (pred, row), present in differs.items():
            rows = masks[pred]
            rows[row] = (rows.get(row, 0) & ~bit) | (bit if present else 0)
    effect: dict = {}
    for (x, y, need, give), mask in masks["effect"].items():
        if mask:
            effect.setdefault((x, y), []).append((need, give, mask))
    goal: dict = {}
    start: dict = {}
    for w, world_program in enumerate(programs):
        for cell in world_program.world.goals:
            goal[cell] = goal.get(cell, 0) | 1 << w
        start[world_program.world.start] = start.get(world_program.world.start, 0) | 1 << w
    return {"effect": {cell: tuple(rows) for cell, rows in effect.items()}, "goal": goal, "start": start,
            "every": every,
            "no_move": {key: mask for key, mask in masks["no_move"].items() if mask},
            "blocked": {key: mask for key, mask in masks["blocked"].items() if mask}}


def _with_own(world: World, table: dict, w: int) -> World:
    """World w's map with the cells its rules block and the moves they forbid, for the simulator."""
    bit = 1 << w
    blocked = frozenset(row[:2] for row, mask in table["blocked"].items() if mask & bit)
    forbidden = frozenset(row for row, mask in table["no_move"].items() if mask & bit)
    if blocked or forbidden:
        return dataclasses.replace(world, blocked=blocked, forbidden=forbidden)
    return world


def _search(table: dict, worlds: int) -> tuple[list[str] | None, int]:
    """Stage 2: breadth-first search over belief states of the worlds in the mask `worlds`, to
    the first belief in which every world is on a goal; (its moves or None, beliefs seen).

    A belief is a set of groups (x, y, keys, mask): the worlds of `mask` are at (x, y) holding
    `keys`, and worlds already on a goal are dropped (they are done and stay put). Worlds that
    agree on where the agent is share one group, so a belief costs its groups, not its worlds.
    A belief of one group is that group's tuple, of several a sorted tuple of groups, of none ().
    A move is taken only if it is allowed in every world of every group: not forbidden
    (`no_move`), into a cell the world lets the agent enter (`effect`) with the keys it needs."""
    effect, goal, no_move = table["effect"], table["goal"], table["no_move"]
    every = table["every"]
    # Cells every world enters alike, none of them a goal: a group moves there without its mask changing.
    simple = {cell: rows[0][:2] for cell, rows in effect.items()
              if len(rows) == 1 and rows[0][2] == every and cell not in goal}
    first: dict = {}
    for cell, mask in table["start"].items():
        if mask & worlds & ~goal.get(cell, 0):
            first[(cell[0], cell[1], 0)] = mask & worlds & ~goal.get(cell, 0)
    start = _belief(first)
    parent: dict = {start: None}
    frontier = [start]
    steps = [(move, dx, dy) for move, (dx, dy) in DIRECTIONS.items()]
    done = () if not start else None
    while frontier and done is None:
        later = []
        for belief in frontier:
            one = type(belief[0]) is int
            for move, dx, dy in steps:
                if one:
                    x, y, m, b = belief
                    if no_move and b & no_move.get((x, y, move), 0):
                        continue
                    cell = (x + dx, y + dy)
                    fast = simple.get(cell)
                    if fast is not None:
                        if m & fast[0] != fast[0]:
                            continue
                        after = (cell[0], cell[1], m | fast[1], b)
                    else:
                        after = _move((belief,), move, dx, dy, effect, goal, no_move)
                else:
                    after = _move(belief, move, dx, dy, effect, goal, no_move)
                if after is None or after in parent:
                    continue
                parent[after] = (belief, move)
                if not after:
                    done = after
                    break
                later.append(after)
            if done is not None:
                break
        frontier = later
    if done is None:
        return None, len(parent)
    moves = []
    belief = done
    while parent[belief] is not None:
        belief, move = parent[belief]
        moves.append(move)
    moves.reverse()
    return moves, len(parent)


def _belief(groups: dict) -> tuple:
    """A belief from {(x, y, keys): worlds}: one group's tuple, a sorted tuple of groups, or ()."""
    rows = sorted((x, y, m, b) for (x, y, m), b in groups.items() if b)
    return rows[0] if len(rows) == 1 else tuple(rows)


def _move(belief: tuple, move: str, dx: int, dy: int, effect: dict, goal: dict, no_move: dict):
    """The belief after `move` (`belief` a tuple of groups), or None when the move is invalid in
    one of its worlds."""
    out: dict = {}
    for x, y, m, b in belief:
        if no_move and b & no_move.get((x, y, move), 0):
            return None
        cell = (x + dx, y + dy)
        covered = 0
        for need, give, mask in effect.get(cell, ()):
            here = b & mask
            if here and m & need == need:
                covered |= here
                key = (cell[0], cell[1], m | give)
                out[key] = out.get(key, 0) | here
        if covered != b:
            return None
    return _belief({key: b & ~goal.get(key[:2], 0) for key, b in out.items()})


def _conflict(table: dict, count: int) -> list[int]:
    """Worlds with no common plan, none of which can be left out: one alone if it has no plan."""
    for w in range(count):
        if _search(table, 1 << w)[0] is None:
            return [w]
    kept = list(range(count))
    for w in range(count):
        rest = [v for v in kept if v != w]
        if _search(table, sum(1 << v for v in rest))[0] is None:
            kept = rest
    return kept


def _prove_all(programs: list[Program], moves: list[str]) -> list[Proof]:
    """Stage 3: per world, the proof that its agent makes every move validly and ends on a goal.

    World 0's follow program is evaluated once, with provenance, and kept up to date world by
    world (crl/engine/maintain.py). World 0's proof is extracted whole; each other world's is
    world 0's with every step whose fact's derivation changed since world 0 extracted again from
    that world's model (`_patched`): the same minimal-height derivation extraction would give."""
    follow = follow_program(programs[0], moves)
    maintained = Maintained(follow, goals=["follow_goal"])
    lemmas: dict = {}
    first = _proof_of(maintained.model, lemmas)
    proofs = [first]
    changed: set = set()
    # World i's follow program differs from world 0's as world i's program does from world 0's.
    keys = [(node.pred, node.args) for node in first.nodes]
    premises = [tuple(keys[p] for p in node.premises) for node in first.nodes]
    for _, model, inputs in _maintained_worlds(programs, maintained, ()):
        changed |= maintained.touched | inputs
        proofs.append(_patched(first, keys, premises, model, changed, lemmas))
    return proofs


def _proof_of(model, lemmas: dict) -> Proof:
    found = sorted(model.facts("follow_goal"))
    if not found:
        raise WorldError("the moves do not reach a goal in this world", code="plan_mismatch")
    return extract(model, "follow_goal", found[0], lemmas)


def _patched(base: Proof, keys: list, premises: list, model, changed: set, lemmas: dict) -> Proof:
    """The proof of `model`'s least follow_goal fact, built from `base` (a proof in another model
    of the same rules; `keys` and `premises` its nodes' facts and premise facts): a step of `base`
    whose fact is not in `changed` (the facts, input or derived, whose presence or derivation
    differs) has the same derivation in `model`, so it is copied with its premises renumbered;
    every other fact is extracted from `model`. The steps before the first changed one keep their
    numbers; steps the goal no longer rests on are dropped."""
    found = sorted(model.facts("follow_goal"))
    if not found:
        raise WorldError("the moves do not reach a goal in this world", code="plan_mismatch")
    old = base.nodes
    same = next((i for i, key in enumerate(keys) if key in changed), len(keys))
    nodes: list[Node] = old[:same]
    index: dict = dict(zip(keys[:same], range(same)))
    for i in range(same, len(old)):
        key = keys[i]
        if key in index:
            continue
        if key in changed or not all(k in index for k in premises[i]):
            if model.contains(*key):
                extract_into(model, key[0], key[1], index, nodes, lemmas)
            continue
        node = old[i]
        index[key] = len(nodes)
        nodes.append(Node(node.pred, node.args, node.clause, tuple([index[k] for k in premises[i]]), node.subst,
                          node.checks))
    goal = extract_into(model, "follow_goal", found[0], index, nodes, lemmas)
    used = {goal}
    for i in range(goal, -1, -1):  # premises precede their node: one backward pass marks what the goal uses
        if i in used:
            used.update(nodes[i].premises)
    if len(used) == len(nodes):
        return Proof(model, nodes)
    first = next(i for i in range(len(nodes)) if i not in used)
    number = dict(zip(range(first), range(first)))
    kept: list[Node] = nodes[:first]
    for i in range(first, len(nodes)):
        if i in used:
            node = nodes[i]
            number[i] = len(kept)
            kept.append(Node(node.pred, node.args, node.clause, tuple([number[p] for p in node.premises]),
                             node.subst, node.checks))
    return Proof(model, kept)


def _steps(programs: list[Program], models: list) -> dict:
    """Stage 1: every world's moves, from its own evaluated program, in one shared evaluation."""
    facts: dict[str, set] = {"wstart": set(), "wgoal": set(), "weffect": set(), "wno_move": set()}
    for w, (world_program, model) in enumerate(zip(programs, models), start=1):
        world = world_program.world
        facts["wstart"].add((w, *world.start))
        facts["wgoal"].update((w, *cell) for cell in world.goals)
        facts["weffect"].update((w, *row) for row in model.facts("effect"))
        if model.relation("no_move"):
            facts["wno_move"].update((w, *row) for row in model.facts("no_move"))
    model = evaluate(_generated(_items("<moves of every world>", step_rules()), facts), proofs=False, goals=["wstep"])
    return {"wstep": set(model.facts("wstep")), "wstart": facts["wstart"], "wgoal": facts["wgoal"]}


def follow_program(world_program: Program, moves: list[str]) -> Program:
    """A world's own program plus the rules that follow `moves`: what each world's proof is a proof in.

    The other worlds' follow programs are this one with their facts (`Worlds.program(i, base=...)`)."""
    own = list(world_program.items)
    shipped = _dynamics_items()
    if own[:len(shipped)] == shipped:  # build adds the dynamics again
        own = own[len(shipped):]
    program = build(own + list(_items("<follow the moves>", follow_rules())), world_program.source)
    program.add_facts("follow_move", [(i, move) for i, move in enumerate(moves)])
    program.add_facts("follow_length", [(len(moves),)])
    return program


def prove_following(program: Program, failure: str = "the moves do not reach a goal in this world") -> Proof:
    """The proof, in a world's follow program, that its moves are all valid and end on a goal."""
    model = evaluate(program, goals=["follow_goal"])
    found = sorted(model.facts("follow_goal"))
    if not found:
        raise WorldError(failure, code="plan_mismatch")
    return extract(model, "follow_goal", found[0])
