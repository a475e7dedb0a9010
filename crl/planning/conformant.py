"""Conformant plans as proofs: one move sequence that reaches a goal in every possible world.

Owns: `plan_conformant(program) -> ConformantPlan` for a world with uncertain input
(crl/program/worlds.py), the generated rules of the search (`step_rules()`, `belief_rules(k)`,
`follow_rules()`: text made only from integers and fixed names, never from the user's
program), and the proof per world.

How (docs/worlds.md), three evaluations by the engine, never a search beside it:
1. Each world's own program is evaluated (its map, its rules, its hooks) for the cells it lets
   the agent enter (`effect`) and the moves it forbids (`no_move`). Those facts, tagged with the
   world's number, feed one shared program, `step_rules()`, which derives every world's reachable
   states and moves `wstep(W, D, X, Y, M, X2, Y2, M2)` at once. A world on a goal is done and
   stays put (the simulator stops at the first goal), so every move is defined there.
2. A belief state is one fact `b(X1, Y1, M1, ..., Xk, Yk, Mk)`: where the agent is, and with
   which keys, in each of the k worlds. `belief_rules(k)` moves all worlds by one direction at
   once, a move allowed only if it is allowed in every world; semi-naive evaluation derives the
   belief states in breadth-first order, so the first `conformant(...)` fact derived is reached by
   a shortest conformant plan, whose moves are read off its proof.
3. Per world, the world's own program plus `follow_rules()` and the moves as `follow_move(I, D)`
   facts proves `follow_goal(X, Y, M)`: that world's agent makes every move validly and ends on
   a goal. That proof is an ordinary crl-proof; `crl check` verifies it unchanged.
The simulator (crl/grid) then replays the moves in every world; none may be invalid.

When no conformant plan exists, the conflicting worlds are named: a world with no plan of its
own, else a smallest-by-deletion set of worlds with no common plan (the step facts of stage 1
are shared by every such re-search).

Does not own: the worlds (crl/program/worlds.py), the single-world dynamics or the simulator.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

from crl.engine import evaluate
from crl.errors import Source, UsageError, WorldError
from crl.grid import Simulator
from crl.planning.plan import with_rules
from crl.program import Program, build
from crl.program.program import _dynamics_items
from crl.proof import Proof, extract
from crl.syntax import nodes as n
from crl.syntax.parse import parse_text

DIRECTIONS = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}
FOLLOW_PREDICATES = ("follow_at", "follow_move", "follow_length", "follow_goal")
MAX_BELIEF_WORLDS = 64
"""The most worlds a conformant search takes: a belief state holds three numbers per world."""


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


def belief_rules(k: int) -> list[n.Rule]:
    """The belief states of k worlds, built as nodes from integers and fixed names only (parsing
    their text would cost more than the search on small maps).

    >>> print(belief_rules(1)[1])
    b(U1, V1, N1) :- b(X1, Y1, M1), wstep(1, up, X1, Y1, M1, U1, V1, N1).
    """
    def var(name: str, i: int) -> n.Var:
        return n.Var(f"{name}{i}")

    def state(a: str, b: str, c: str) -> tuple:
        return tuple(v for i in range(1, k + 1) for v in (var(a, i), var(b, i), var(c, i)))

    def atom(pred: str, *args) -> n.Atom:
        return n.Atom(pred, tuple(a if isinstance(a, n.Var) else n.Const(a) for a in args))

    def rule(head: n.Atom, *body) -> n.Rule:
        made = n.Rule(head, tuple(body))
        return n.Rule(head, tuple(body), text=str(made))

    worlds = range(1, k + 1)
    here, there = atom("b", *state("X", "Y", "M")), atom("b", *state("U", "V", "N"))
    rules = [rule(here, *(lit for i in worlds for lit in
                          (atom("wstart", i, var("X", i), var("Y", i)), n.Comparison("=", var("M", i), n.Const(0)))))]
    for move in DIRECTIONS:
        rules.append(rule(there, here, *(atom("wstep", i, move, *(var(v, i) for v in "XYMUVN")) for i in worlds)))
    rules.append(rule(atom("conformant", *state("X", "Y", "M")), here,
                      *(atom("wgoal", i, var("X", i), var("Y", i)) for i in worlds)))
    return rules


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


def _generated(items, facts: dict[str, set]) -> Program:
    program = build(list(items))
    for pred, rows in facts.items():
        program.add_facts(pred, rows)
    return program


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
    if program.worlds is not None and len(program.worlds) > MAX_BELIEF_WORLDS:
        raise WorldError(f"a conformant plan is searched over at most {MAX_BELIEF_WORLDS} worlds; "
                         f"{program.source} has {len(program.worlds)}", program.worlds.options[0].span,
                         code="too_many_worlds", hint="make fewer cells or facts uncertain (docs/worlds.md)")
    programs = grid_world_programs(program, FOLLOW_PREDICATES, "conformant")
    choices = [program.worlds.choices(i) for i in range(len(programs))]
    models = [evaluate(world_program, proofs=False, goals=["effect", "no_move", "blocked"])
              for world_program in programs]
    steps = _steps(programs, models)
    model = _search(steps, list(range(len(programs))))
    found = sorted(model.facts("conformant"))
    if not found:
        conflict = _conflict(steps, len(programs))
        named = "; ".join(f"world {i + 1} ({', '.join(choices[i]) or 'no choice'})" for i in conflict)
        why = ("it has no plan of its own" if len(conflict) == 1
               else "no single move sequence reaches a goal in all of them")
        return ConformantPlan(False, choices=choices, conflict=conflict, beliefs=model.count("b"),
                              explanation=f"no conformant plan: {named}: {why}",
                              seconds=time.perf_counter() - started)
    best = min((extract(model, "conformant", args) for args in found), key=lambda p: (p.height, p.goal.args))
    moves = read_moves(best)
    follow = follow_program(programs[0], moves)
    proofs = [prove_following(program.worlds.program(i, base=follow)) for i in range(len(programs))]
    replays = [Simulator(with_rules(world_program.world, model)).replay(moves)
               for world_program, model in zip(programs, models)]
    for i, replay in enumerate(replays):
        if replay.invalid or not replay.reached_goal:
            raise WorldError(f"the conformant plan does not replay in world {i + 1} ({', '.join(choices[i])})",
                             code="plan_mismatch", hint="the world's rules and its map disagree (docs/gridworld.md)")
    return ConformantPlan(True, moves, choices, proofs, replays, beliefs=model.count("b"),
                          seconds=time.perf_counter() - started)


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


def _search(steps: dict, worlds: list[int]):
    """Stage 2: the belief states of `worlds` (0-based), to the first conformant one."""
    number = {w + 1: i + 1 for i, w in enumerate(worlds)}
    facts = {pred: {(number[row[0]], *row[1:]) for row in rows if row[0] in number} for pred, rows in steps.items()}
    program = _generated(belief_rules(len(worlds)), facts)
    return evaluate(program, goals=["conformant"], stop_when="conformant")


def _conflict(steps: dict, count: int) -> list[int]:
    """Worlds with no common plan, none of which can be left out: one alone if it has no plan."""
    for w in range(count):
        if not _search(steps, [w]).facts("conformant"):
            return [w]
    kept = list(range(count))
    for w in range(count):
        rest = [v for v in kept if v != w]
        if not _search(steps, rest).facts("conformant"):
            kept = rest
    return kept


def read_moves(proof: Proof) -> list[str]:
    """The moves of a `conformant` proof: the direction of the first world's step in each belief move."""
    nodes = proof.nodes
    moves: list[str] = []
    i = next(p for p in nodes[-1].premises if nodes[p].pred == "b")
    while True:
        premises = nodes[i].premises
        step = next((p for p in premises if nodes[p].pred == "wstep"), None)
        if step is None:
            break
        moves.append(nodes[step].args[1])
        i = next(p for p in premises if nodes[p].pred == "b")
    moves.reverse()
    return moves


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
