"""Prioritised planning for larger teams: each agent searches its own time-indexed states, with
what the agents planned before it do given as facts.

Owns: `plan_prioritised(program, order=None) -> TeamPlan`. Agents are planned one by one
(in `order`, by default 1, 2, ...), each by the engine over crl/grid/timed.crl: states
`at_t(T, X, Y, M, K)`, one time step per iteration, so the first `timed_goal` derived is the
agent's earliest arrival that the agents before it leave free. What those agents do becomes
facts for the next one: the cells they occupy at each time (`busy`; from its arrival on, an
agent stays on its goal), their moves (`crossing`, against swaps), the doors they opened by
each time (`open_mask`), the keys they pick up (`claimed_mask`, and `busy` on a key's cell
until it is picked up, so that nobody takes it first).

Each agent's plan is the proof of its `timed_goal` fact, which checks with `crl check`; those
facts are its axioms. That the axioms are what the other agents' proofs say is checked here
(`reservations_match`) and, independently, by replaying the joint plan in the team simulator.
No tells: knowledge comes only from terminals. The planner is incomplete (an order may fail
where another succeeds, and where the centralised planner finds a plan); it gives up with an
explanation naming the agent that found no way.

Does not own: the per-agent relations (crl/grid/agents.crl), the simulator (crl/grid/team.py).
"""

from __future__ import annotations

import functools
import time
from importlib import resources

from crl.engine import evaluate
from crl.errors import Source, UsageError
from crl.grid import DIRECTIONS, MOVES, World
from crl.grid.team import TeamSimulator
from crl.planning.agents import TeamPlan, TeamStep, agent_goals, agents_items, codes_of, team_world, with_hooks
from crl.program import Program, build
from crl.proof import Proof, extract
from crl.syntax.parse import parse_text

Cell = tuple[int, int]
TIMED_NAME = "crl/grid/timed.crl"
RESERVATIONS = ("me", "horizon", "busy", "crossing", "open_mask", "claimed_mask", "settle")
"""The facts the planner gives each agent's search."""


@functools.cache
def timed_items() -> tuple:
    """The parsed rules of crl/grid/timed.crl (parsed once per process)."""
    text = resources.files("crl.grid").joinpath("timed.crl").read_text(encoding="utf-8")
    return parse_text(text, Source(TIMED_NAME, text)).items


def timed_program(program: Program) -> Program:
    """The world's program with the per-agent relations and one agent's timed search."""
    if program.items is None:
        raise UsageError("the program was not built from parsed items; load it with crl.load or crl.parse")
    timed = build(list(program.items) + list(agents_items()) + list(timed_items()), program.source)
    timed.world = program.world
    return timed


class _Reservations:
    """What the agents planned so far do, as the facts the next agent's search reads."""

    def __init__(self, world: World):
        self.world = world
        self.cells: dict[int, list[Cell]] = {}       # agent -> its cell at each time up to its arrival
        self.opened: dict[int, tuple[int, int]] = {}  # door bit -> (time, agent) first stood on by its key holder
        self.claimed: dict[int, tuple[Cell, int]] = {}  # key bit -> (cell, time picked up)

    def add(self, agent: int, cells: list[Cell], masks: list[int]) -> None:
        self.cells[agent] = cells
        bits = self.world.key_bits()
        for t in range(1, len(cells)):
            gained = masks[t] & ~masks[t - 1]
            for cell, letter in self.world.keys.items():
                if bits[letter] & gained and cell == cells[t]:
                    self.claimed[bits[letter]] = (cell, t)
            door = self.world.doors.get(cells[t])
            if door is not None and masks[t] & bits[door]:
                self.opened.setdefault(bits[door], (t, agent))

    def horizon(self, free_cells: int) -> int:
        longest = max((len(c) - 1 for c in self.cells.values()), default=0)
        return longest + 2 * free_cells

    def facts(self, agent: int, horizon: int) -> dict[str, set]:
        busy: set = set()
        crossing: set = set()
        settle: dict[Cell, int] = {}
        for cells in self.cells.values():
            end = len(cells) - 1
            for t, cell in enumerate(cells):
                busy.add((t, *cell))
                settle[cell] = max(settle.get(cell, 0), t + 1)
                if t and cells[t - 1] != cell:
                    crossing.add((t, *cells[t - 1], *cell))
            for t in range(end + 1, horizon + 1):
                busy.add((t, *cells[end]))
            settle[cells[end]] = horizon + 1
        for cell, when in self.claimed.values():
            busy.update((t, *cell) for t in range(when))
            settle[cell] = max(settle.get(cell, 0), when)
        open_mask = set()
        for t in range(horizon + 1):
            mask = 0
            for bit, (when, _) in self.opened.items():
                if when < t:
                    mask |= bit
            open_mask.add((t, mask))
        claimed = 0
        for bit in self.claimed:
            claimed |= bit
        cells = [(x, y) for y in range(self.world.height) for x in range(self.world.width)
                 if self.world.is_cell((x, y))]
        return {"me": {(agent,)}, "horizon": {(horizon,)}, "busy": busy, "crossing": crossing,
                "open_mask": open_mask, "claimed_mask": {(claimed,)},
                "settle": {(x, y, settle.get((x, y), 0)) for x, y in cells}}


def plan_prioritised(program: Program, order: list[int] | None = None) -> TeamPlan:
    """A collision-free joint plan found agent by agent; each agent's plan a checked proof.

    With `order`, the agents are planned in that order; without, in the order 1, 2, ..., n,
    and if that fails, in reverse, then in each rotation of 1..n, until one succeeds.
    """
    started = time.perf_counter()
    world = team_world(program, limit=None)
    agents = sorted(world.agents)
    if order is not None:
        if sorted(order) != agents:
            raise UsageError(f"the order {list(order)} must name every agent once: {agents}")
        orders = [list(order)]
    else:
        orders = [agents, agents[::-1]] + [agents[k:] + agents[:k] for k in range(1, len(agents))]
        orders = [o for i, o in enumerate(orders) if o not in orders[:i]]
    timed = timed_program(program)
    states = tried = 0
    for attempt in orders:
        result = _plan_in_order(program, world, timed, attempt)
        states += result.states
        tried += 1
        if result.solvable or "has no goal" in result.explanation:  # no order gives a goal
            break
    if not result.solvable and tried > 1:
        result.explanation += f" (tried {tried} orders)"
    result.states, result.seconds = states, time.perf_counter() - started
    result.order = attempt
    return result


def _plan_in_order(program: Program, world: World, timed: Program, order: list[int]) -> TeamPlan:
    codes = codes_of(program)
    free = sum(1 for y in range(world.height) for x in range(world.width) if world.is_cell((x, y)))
    plans = _Reservations(world)
    proofs: dict[int, Proof] = {}
    states = 0
    model = None
    for agent in order:
        horizon = plans.horizon(free)
        given = plans.facts(agent, horizon)
        searched = timed.with_facts({pred: (rows, timed.facts.get(pred, set())) for pred, rows in given.items()})
        model = evaluate(searched, goals=["timed_goal"], stop_when="timed_goal")
        states += model.count("at_t")
        goals = model.facts("timed_goal")
        if not goals and not any(row[0] == agent for row in model.facts("agent_goal")):
            result = TeamPlan(world, False, explanation=f"agent {agent} has no goal (no G in the map, "
                              f"no goal_of({agent}, X, Y))")
            result.states = states
            return result
        if not goals:
            result = TeamPlan(world, False, explanation=f"prioritised planning (order {', '.join(map(str, order))}) "
                              f"found no way for agent {agent} around the agents planned before it "
                              f"within {horizon} steps; the centralised planner may still find a joint plan")
            result.states = states
            return result
        proof = extract(model, "timed_goal", min(goals))
        proofs[agent] = proof
        cells, masks = _read(proof)
        plans.add(agent, cells, masks)
    result = _team_plan(world, plans, proofs, order)
    result.states = states
    hooks = with_hooks(world, model)
    result.world = hooks
    result.simulator = TeamSimulator(hooks, codes=codes, goals=agent_goals(model, len(world.agents)))
    result.replay = result.simulator.replay(result.actions())
    return result


def _chain(proof: Proof) -> list[int]:
    """The `at_t` nodes of an agent's proof, time 0 first: each step's first premise is the state before."""
    nodes = proof.nodes
    chain = [nodes[-1].premises[0]]
    while nodes[chain[-1]].premises and nodes[nodes[chain[-1]].premises[0]].pred == "at_t":
        chain.append(nodes[chain[-1]].premises[0])
    chain.reverse()
    return chain


def _read(proof: Proof) -> tuple[list[Cell], list[int]]:
    """The cells and key masks of an agent's proof, time 0 first."""
    nodes = proof.nodes
    chain = _chain(proof)
    return [tuple(nodes[i].args[1:3]) for i in chain], [nodes[i].args[3] for i in chain]


def _team_plan(world: World, plans: _Reservations, proofs: dict[int, Proof], order: list[int]) -> TeamPlan:
    makespan = max(len(cells) - 1 for cells in plans.cells.values())
    timelines: dict[int, list[TeamStep]] = {}
    paths: dict[int, list[Cell]] = {}
    for agent in sorted(plans.cells):
        cells = plans.cells[agent] + [plans.cells[agent][-1]] * (makespan + 1 - len(plans.cells[agent]))
        paths[agent] = cells
        before = [a for a in order[:order.index(agent)]]
        chain = _chain(proofs[agent])
        states = [proofs[agent].nodes[i].args for i in chain]
        steps = []
        for t in range(1, makespan + 1):
            move = DIRECTIONS.get((cells[t][0] - cells[t - 1][0], cells[t][1] - cells[t - 1][1]), "wait")
            if t >= len(chain):
                steps.append(TeamStep(t, agent, move, cells[t], "waits, done", chain[-1]))
                continue
            if move == "wait":
                blockers = [a for a in before if plans.cells[a][min(t, len(plans.cells[a]) - 1)]
                            in _neighbours(cells[t])]
                reason = "waits" + (f" for agent {', '.join(map(str, blockers))}" if blockers else "")
            else:
                reason = _reason(world, plans, cells[t], states[t - 1], states[t])
            if t == len(chain) - 1:
                reason += "; reaches its goal, done: stays on it"
            steps.append(TeamStep(t, agent, move, cells[t], reason, chain[t]))
        timelines[agent] = steps
    costs = {a: len(c) - 1 for a, c in sorted(plans.cells.items())}
    return TeamPlan(world, True, timelines=timelines, paths=paths, makespan=makespan,
                    sum_of_costs=sum(costs.values()), costs=costs, proofs=proofs)


def _reason(world: World, plans: _Reservations, here: Cell, before: tuple, after: tuple) -> str:
    """Why an agent may step onto `here` (its `at_t` states before and after), and what it gains there."""
    bits = world.key_bits()
    parts = []
    door = world.doors.get(here)
    if door is not None:
        bit = bits[door]
        if before[4] & bit:
            parts.append(f"code door {door.upper()}: knows code {door}")
        elif before[3] & bit:
            parts.append(f"door {door.upper()}: holds key {door}")
        elif bit in plans.opened:
            when, who = plans.opened[bit]
            parts.append(f"door {door.upper()} opened by agent {who} at t={when}")
    for letter, bit in sorted(bits.items()):
        if after[3] & bit and not before[3] & bit:
            parts.append(f"picks up key {letter}")
        if after[4] & bit and not before[4] & bit:
            parts.append(f"reads code {letter} on the terminal")
    return "; ".join(parts) or "floor"


def _neighbours(cell: Cell) -> set[Cell]:
    return {(cell[0] + dx, cell[1] + dy) for dx, dy in MOVES.values()}


def reservations_match(result: TeamPlan, order: list[int] | None = None) -> bool:
    """Whether each agent's proof assumed of the agents before it exactly what their proofs say.

    The facts a proof relies on are its axioms and, for the negated `busy` and `crossing`, the
    extensions it embeds; each must be what the agents before it do.
    """
    world = result.world
    order = list(order) if order is not None else sorted(world.agents)
    free = sum(1 for y in range(world.height) for x in range(world.width) if world.is_cell((x, y)))
    plans = _Reservations(world)
    for agent in order:
        data = result.proofs[agent].to_json()
        given = plans.facts(agent, plans.horizon(free))
        for fact in data["axioms"]:
            if fact["pred"] in given and tuple(fact["args"]) not in given[fact["pred"]]:
                return False
        for pred in ("busy", "crossing"):
            if {tuple(row) for row in data["extensions"].get(pred, [])} != given[pred]:
                return False
        cells, masks = _read(result.proofs[agent])
        plans.add(agent, cells, masks)
    return True
