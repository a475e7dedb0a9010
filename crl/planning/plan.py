"""Plans as proofs: the shortest plan of a gridworld, read off the derivation of `plan_goal`.

Owns: `plan(program) -> Plan`. It evaluates the shipped dynamics over states (position, keys
held) with semi-naive iteration, which derives every state in breadth-first order, and stops
at the first iteration that derives `plan_goal`: the recorded derivation of that fact is a
shortest plan, and its proof checks with `crl check`. Then it reads the moves and their
justifications off that proof, never off a separate search, and replays them in the plain
simulator, which does not know the rules, to count invalid actions (there must be none).
For an unsolvable world it explains what blocks the goal, from the monotone knowledge Gamma.

Does not own: the dynamics (crl/grid/dynamics.crl), the simulator or the pictures (crl/grid).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from crl import collector
from crl.engine import Model, evaluate
from crl.errors import Frozen, UsageError, WorldError, frozen
from crl.grid import DIRECTIONS, MOVES, Replay, Simulator, World
from crl.program import Program
from crl.proof import Lemmas, Proof, extract
from crl.syntax.nodes import format_fact

Cell = tuple[int, int]


@frozen  # a frozen dataclass written once (crl/errors.py): a plan has a step per move, thousands of them
class Step(Frozen):
    """One move of a plan: where it goes, and why it is allowed (read off the proof)."""

    number: int
    move: str
    to: Cell
    reason: str
    node: int          # the proof node that derives the state after this move
    rule: str          # the rule of that node, as written, with its location
    picked: tuple[str, ...] = ()  # the keys this move picks up

    def __init__(self, number: int, move: str, to: Cell, reason: str, node: int, rule: str,
                 picked: tuple[str, ...] = ()):
        own = self.__dict__
        own["number"], own["move"], own["to"], own["reason"] = number, move, to, reason
        own["node"], own["rule"], own["picked"] = node, rule, picked

    def __str__(self) -> str:
        return f"{self.number}. {self.move} to ({self.to[0]},{self.to[1]}): {self.reason}"


@dataclass
class Plan:
    world: World
    solvable: bool
    moves: list[str] = field(default_factory=list)
    path: list[Cell] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)          # keys picked up, in order
    steps: list[Step] = field(default_factory=list)
    proof: Proof | None = None
    replay: Replay | None = None
    explanation: str = ""
    seconds: float = 0.0
    states: int = 0                                       # states derived before stopping

    @property
    def length(self) -> int:
        return len(self.moves)

    @property
    def invalid_actions(self) -> int:
        return len(self.replay.invalid) if self.replay else 0


class SearchModel(Model):
    """The model of a plan's search: its facts keep their premises (crl/engine/model.py), since its
    plan's proof, one step per move, is what it is evaluated for. Each state's recorded derivation is
    its first, of least height; with the shipped dynamics, the one the compact provenance finds again."""

    records_premises = True


def world_of(program: Program) -> World:
    """The world of a program with a grid block, with what its rules block and forbid."""
    if program.world is None:
        raise UsageError(f"{program.source} has no grid block", hint="a world file holds a `grid { ... }` map")
    return program.world


def plan(program: Program, engine: str = "python") -> Plan:
    """The shortest plan of a world program, with its proof, or an explanation if there is none.

    `engine`: "python", or "duckdb"/"auto" (crl/engine/duck.py; the search itself stays in Python)."""
    world_of(program)
    started = time.perf_counter()
    # The collector stays paused from the search to the replay (crl/collector.py): they build
    # tuples, proof steps and plan steps, none in a cycle, over a model of millions of tuples
    # that every collection would walk again.
    with collector.paused():
        if engine == "python":
            model = evaluate(program, goals=["plan_goal"], stop_when="plan_goal", model_type=SearchModel)
        else:
            from crl.engine import duck

            model = duck.evaluate(program, engine=engine, goals=["plan_goal"], stop_when="plan_goal")
        return plan_of_model(program, model, started)


def plan_of_model(program: Program, model, started: float, lemmas: Lemmas | None = None) -> Plan:
    """The plan a search over states (stopped at the first `plan_goal`) found, replayed; or why there is none.

    `lemmas`: proof steps built earlier (crl/proof/extract.py), reused where still valid."""
    world = with_rules(world_of(program), model)
    goals = sorted(model.facts("plan_goal"))
    if goals:
        result = read_model_plan(world, model, goals, lemmas)
        result.replay = Simulator(world).replay(result.moves)
        check_replay(result)
    else:
        result = Plan(world, False, explanation=explain_unsolvable(program, world))
    result.states = model.count("at")
    result.seconds = time.perf_counter() - started
    return result


def check_replay(result: Plan) -> None:
    """A plan is solvable only if the simulator, which knows the map but not the rules, replays it
    from the map's start to a goal without an invalid move. When the world's own rules let the
    agent start, move or finish where the map does not, say so rather than report a plan."""
    replay = result.replay
    if result.path and result.path[0] == result.world.start and replay.reached_goal and not replay.invalid:
        return
    if result.path and result.path[0] != result.world.start:
        why = f"the rules start the agent at {result.path[0]}, the map at {result.world.start}"
    elif replay.invalid:
        index, move, reason = replay.invalid[0]
        why = f"move {index + 1} ({move}) is invalid in the simulator ({reason})"
    else:
        why = f"the simulator ends at {replay.final_pos}, which is not a goal cell"
    raise WorldError(f"the world's rules and its map disagree: {why}", code="plan_mismatch",
                     hint="rules that derive at/reached or redefine the map's cells must keep to the map "
                          "(docs/gridworld.md)")


def read_model_plan(world: World, model, goals, lemmas: Lemmas | None = None) -> Plan:
    """The plan of the `plan_goal` fact with the lowest proof (several may be derived together)."""
    if lemmas is None and len(goals) > 1:
        lemmas = {}  # the proofs of goals derived together share most steps
    proofs = [extract(model, "plan_goal", goal, lemmas) for goal in goals]
    best = proofs[0] if len(proofs) == 1 else min(proofs, key=lambda proof: (proof.height, proof.goal.args))
    return read_plan(world, best)


def with_rules(world: World, model) -> World:
    """The world with the cells the program blocks and the moves it forbids, for the simulator."""
    blocked = frozenset((x, y) for x, y in model.facts("blocked")) if model.relation("blocked") else frozenset()
    forbidden = frozenset(model.facts("no_move")) if model.relation("no_move") else frozenset()
    if blocked or forbidden:
        return dataclasses.replace(world, blocked=blocked, forbidden=forbidden)
    return world


def read_plan(world: World, proof: Proof, state_args: slice = slice(0, 3), through: frozenset[str] = frozenset()) -> Plan:
    """Moves and justifications from the chain of `at(X, Y, M)` states in the proof.

    The chain is followed from the goal through `at` premises (and through premises of the
    predicates in `through`: in a plan through subgoals, the lemmas that start each segment);
    `state_args` picks (X, Y, M) out of a state's arguments.
    """
    rows = proof.rows  # (pred, args, clause, premises) per node: the proof's shape, without its nodes
    links = through | {"at"}
    chain: list[int] = []
    states: list[tuple] = []  # the (X, Y, M) of each node in `chain`
    row = rows[-1]
    while True:
        # The first premise on a link is the state (or lemma) before; a node with none is the start.
        for i in row[3]:
            if rows[i][0] in links:
                break
        else:
            break
        row = rows[i]
        if row[0] == "at":
            state = row[1][state_args]
            if not states or states[-1] != state:
                chain.append(i)
                states.append(state)
    chain.reverse()
    states.reverse()
    path = [(state[0], state[1]) for state in states]
    masks = [state[2] for state in states]
    bits = world.key_bits()
    letters = {bit: letter for letter, bit in bits.items()}
    picked_at: dict[str, int] = {}
    keys: list[str] = []
    for letter in sorted(letters[b] for b in letters if masks[0] & b):
        picked_at[letter] = 0
        keys.append(letter)
    steps: list[Step] = []
    moves: list[str] = []
    # The clause the last step was by, and how a step names it: a few rules serve thousands of steps.
    named, rule = (), ""
    doors, goals, last = world.doors, world.goals, len(chain) - 1
    add_step, add_move = steps.append, moves.append
    for number, (i, prev, here, before, mask) in enumerate(zip(chain[1:], path, path[1:], masks, masks[1:]), start=1):
        move = DIRECTIONS.get((here[0] - prev[0], here[1] - prev[1]))
        if move is None:
            raise WorldError(f"the dynamics derived a jump from {prev} to {here}; plans move one cell at a time")
        clause = rows[i][2]
        gained = mask & ~before
        new: tuple[str, ...] = ()
        if gained:
            new = tuple(sorted(letters[b] for b in letters if gained & b))
            for letter in new:
                picked_at[letter] = number
                keys.append(letter)
            reason = "picks up key " + ", ".join(new)
        elif here in doors:
            letter = doors[here]
            since = picked_at.get(letter)
            held = "since the start" if since == 0 else f"since step {since}" if since else "held"
            reason = f"door {letter.upper()} is open, key {letter} held {held}"
        elif number == last and here in goals:
            reason = "reaches the goal"
        else:
            reason = "floor"
        if clause is not named:
            named, rule = clause, f"{clause.text.strip()} ({clause.where})" if clause else "axiom"
        add_step(Step(number, move, here, reason, i, rule, new))
        add_move(move)
    return Plan(world, True, moves=moves, path=path, keys=keys, steps=steps, proof=proof)


def explain_unsolvable(program: Program, world: World) -> str:
    """What stops the agent, from the monotone knowledge Gamma (reached cells, keys held)."""
    model = evaluate(program, goals=["reached", "has_key"], proofs=False)
    reached = {(x, y) for x, y in model.facts("reached")}
    held = sorted(k for (k,) in model.facts("has_key"))
    border_doors = sorted({(letter, cell) for cell, letter in world.doors.items() if cell not in reached
                           and any((cell[0] + dx, cell[1] + dy) in reached for dx, dy in MOVES.values())},
                          key=lambda item: (item[0], item[1][1], item[1][0]))
    cells = f"{len(reached)} cell{'s' * (len(reached) != 1)}"
    region = f"the reachable region ({cells}) holds keys {{{', '.join(held)}}}" if held else \
        f"the reachable region ({cells}) holds no key"
    if not world.goals:
        return "goal not reachable: the map has no goal cell; draw a G where the agent should go"
    if not border_doors:
        return f"goal not reachable: {region}, and no door borders it: walls (or the world's rules) " \
               f"separate the start from every goal"
    parts = []
    for letter, (x, y) in border_doors:
        parts.append(f"door {letter.upper()} at ({x},{y}) is on its border and no key {letter} is reachable")
    return f"goal not reachable: {region}; " + "; ".join(parts)


def describe(result: Plan, *, show_map: bool = True) -> str:
    """The plan as a person reads it: the map with the path (unless not `show_map`), numbered steps, the total."""
    from crl.grid import render_text

    world = result.world
    drawn = render_text(world, result.path if result.solvable else None) if show_map else \
        f"(the {world.width}x{world.height} map is not shown; --map prints it)"
    if not result.solvable:
        return drawn + "\n" + result.explanation + "\n"
    lines = [drawn, ""]
    # Each step as `str(step)` reads it, written out here: a plan has thousands of steps.
    lines += [f"{s.number}. {s.move} to ({s.to[0]},{s.to[1]}): {s.reason}" for s in result.steps]
    invalid = result.invalid_actions
    keys = ", ".join(result.keys) if result.keys else "none"
    proof = result.proof
    steps = proof.steps
    lines += ["", f"total: {result.length} move{'s' * (result.length != 1)}, keys picked up: {keys}; replayed in the simulator: "
              f"{invalid} invalid action{'s' * (invalid != 1)}, "
              f"{'ends on a goal' if result.replay and result.replay.reached_goal else 'DOES NOT reach a goal'}; "
              f"proof: {steps} step{'s' * (steps != 1)} ({format_fact(proof.goal.pred, proof.goal.args)})"]
    return "\n".join(lines) + "\n"


def to_json(result: Plan) -> dict:
    with collector.paused():  # a dict per step and per proof node: see plan()
        return _to_json(result)


def _to_json(result: Plan) -> dict:
    data = {"solvable": result.solvable, "length": result.length if result.solvable else None,
            "moves": result.moves, "path": [list(c) for c in result.path], "keys": result.keys,
            "steps": [{"number": s.number, "move": s.move, "to": list(s.to), "reason": s.reason,
                       "proof_node": s.node} for s in result.steps],
            "invalid_actions": result.invalid_actions}
    if result.solvable:
        data["proof"] = result.proof.to_json()
    else:
        data["explanation"] = result.explanation
    return data
