"""Prioritised planning for larger teams: each agent searches its own time-indexed states, with
what the agents planned before it do given as facts.

Owns: `plan_prioritised(program, order=None, tries=8, fallback=3, cbs=True, errands=True) -> TeamPlan`.
Agents are planned one by one, each by the engine over crl/grid/timed.crl: states `at_t(T, X, Y, M, K)`,
one time step per iteration, so the first `timed_goal` derived is the agent's earliest arrival
that the agents before it leave free. What those agents do becomes facts for the next one:
the cells they occupy at each time (`busy`; from its arrival on, an agent stays on its goal),
their moves (`crossing`, against swaps), the doors they opened by each time (`open_mask`), the
keys they pick up (`claimed_mask`, and `busy` on a key's cell until it is picked up, so that
nobody takes it first), and the tells they can make (`hear`: an agent that stays in place next
to a cell can tell a code it knows to whoever stands there; it does so if that agent uses it).

Each agent's plan is the proof of its `timed_goal` fact, which checks with `crl check`; those
facts are its axioms. That the axioms are what the other agents' proofs say is checked here
(`reservations_match`) and, independently, by replaying the joint plan in the team simulator.
Prioritised planning is incomplete: an agent planned early ignores the ones after it. When an
order fails, the agent that found no way goes first in the next order, up to `tries` orders;
then helpers are given errands for the agents that find no way (crl/planning/errands.py), then
conflict-based search tries; a team of at most `fallback` agents that none plans goes to the
centralised planner.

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
from crl.planning.agents import (MAX_CENTRALISED, TeamPlan, TeamStep, agent_goals, agents_items, codes_of, plan_agents,
                                 team_world, with_hooks)
from crl.program import Program, build
from crl.proof import Proof, extract
from crl.syntax.parse import parse_text

Cell = tuple[int, int]
TIMED_NAME = "crl/grid/timed.crl"
RESERVATIONS = ("me", "horizon", "busy", "crossing", "open_mask", "claimed_mask", "settle", "hear")
"""The facts the planner gives each agent's search."""
OWN = ("errand", "errands_required")
"""The facts of an agent's own errands (crl/planning/errands.py), which speak of no other agent."""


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


class Kept:
    """What an agent's proof keeps of the model it was extracted from: the program, which its JSON
    embeds with the facts its search was given. Dropping the derived relations (every state the
    search derived) keeps a team's proofs small."""

    __slots__ = ("program",)

    def __init__(self, program: Program):
        self.program = program


def kept(proof: Proof) -> Proof:
    """The proof, holding only the program of its model (`Kept`)."""
    proof.model = Kept(proof.model.program)
    return proof


class _Reservations:
    """What the agents planned so far do, as the facts the next agent's search reads."""

    def __init__(self, world: World, free: list[Cell] | None = None):
        self.world = world
        self.code_bits = sum(world.key_bits().values())
        self.cells: dict[int, list[Cell]] = {}       # agent -> its cell at each time up to its arrival
        self.known: dict[int, list[int]] = {}        # agent -> the mask of the codes it knows at each time
        self.opened: dict[int, tuple[int, int]] = {}  # door bit -> (time, agent) first stood on by its key holder
        self.claimed: dict[int, tuple[Cell, int]] = {}  # key bit -> (cell, time picked up)
        self.tells: dict[tuple[int, int], tuple[int, int]] = {}  # (sender, step) -> (receiver, code bit)
        self.free = free if free is not None else [(x, y) for y in range(world.height) for x in range(world.width)
                                                    if world.is_cell((x, y))]

    def add(self, agent: int, proof: Proof) -> None:
        self.add_read(agent, *_read(proof))

    def add_read(self, agent: int, cells: list[Cell], masks: list[int], known: list[int],
                 heard: list[tuple[int, int, int]]) -> None:
        """Add an agent's plan as `_read` reads it off its proof."""
        self.cells[agent] = cells
        self.known[agent] = [k & self.code_bits for k in known]  # not the bits of errands (crl/planning/errands.py)
        for t, bit, sender in heard:
            self.tells[(sender, t)] = (agent, bit)
        bits = self.world.key_bits()
        for t in range(1, len(cells)):
            gained = masks[t] & ~masks[t - 1]
            for cell, letter in self.world.keys.items():
                if bits[letter] & gained and cell == cells[t]:
                    self.claimed[bits[letter]] = (cell, t)
            door = self.world.doors.get(cells[t])
            if door is not None and masks[t] & bits[door]:
                self.opened.setdefault(bits[door], (t, agent))

    def horizon(self) -> int:
        return self.longest() + 2 * len(self.free)

    def short_horizon(self) -> int:
        """The horizon searched first: a way round the map past the last arrival (the facts of
        every busy cell up to the horizon are most of a search's input)."""
        return min(self.horizon(), self.longest() + self.world.width + self.world.height)

    def longest(self) -> int:
        return max((len(c) - 1 for c in self.cells.values()), default=0)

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
        return {"me": {(agent,)}, "horizon": {(horizon,)}, "busy": busy, "crossing": crossing,
                "open_mask": open_mask, "claimed_mask": {(claimed,)},
                "settle": {(x, y, settle.get((x, y), 0)) for x, y in self.free}, "hear": self._hear(horizon),
                "errands_required": {(0,)}}  # no errands (crl/planning/errands.py gives an agent its own)

    def _hear(self, horizon: int) -> set:
        """hear(T, X, Y, B, S): in step T agent S stays next to (X, Y), knowing code bit B at T - 1,
        and tells nobody else then."""
        out: set = set()
        for sender, cells in self.cells.items():
            known, end = self.known[sender], len(cells) - 1
            if not known[end]:
                continue
            for t in range(horizon):
                mask, here = known[min(t, end)], cells[min(t, end)]
                if not mask or cells[min(t + 1, end)] != here or (sender, t + 1) in self.tells:
                    continue
                near = [cell for cell in _neighbours(here) if self.world.is_cell(cell)]
                bit = 1
                while bit <= mask:
                    if mask & bit:
                        out.update((t + 1, x, y, bit, sender) for x, y in near)
                    bit <<= 1
        return out


def plan_prioritised(program: Program, order: list[int] | None = None, tries: int = 8,
                     fallback: int = 3, cbs: bool = True, errands: bool = True) -> TeamPlan:
    """A collision-free joint plan found agent by agent; each agent's plan a checked proof.

    With `order`, the agents are planned in that order only. Without, first in the order 1, 2,
    ..., n; when an order fails, the agent that found no way goes first in the next (or, if that
    order was tried, the reverse or a rotation of the last), up to `tries` orders. When no order
    plans the team and `errands`, agents are given errands for the ones that find no way
    (crl/planning/errands.py), at most `tries` orders: the result then has `errands`. When that fails
    too and `cbs`, conflict-based search (crl/planning/cbs.py, with errands too) tries next: its result
    has `planner == "cbs"`. A team of at most `fallback` agents (at most 4) that neither
    plans is planned by the centralised planner (`plan_agents`); the result then has its one
    joint proof and `planner == "centralised"`.
    """
    started = time.perf_counter()
    world = team_world(program, limit=None)
    agents = sorted(world.agents)
    if order is not None and sorted(order) != agents:
        raise UsageError(f"the order {list(order)} must name every agent once: {agents}")
    timed = timed_program(program)
    attempt = list(order) if order is not None else agents
    tried: list[list[int]] = []
    states = 0
    while True:
        result, failed = _plan_in_order(program, world, timed, attempt)
        states += result.states
        tried.append(attempt)
        if result.solvable or failed is None or order is not None or len(tried) >= tries:
            break
        ahead = [failed] + [a for a in attempt if a != failed]
        options = [ahead, attempt[::-1]] + [attempt[k:] + attempt[:k] for k in range(1, len(attempt))]
        attempt = next((o for o in options if o not in tried), None)
        if attempt is None:
            break
    if not result.solvable and len(tried) > 1:
        result.explanation += f" (tried {len(tried)} orders)"
    small = len(agents) <= min(fallback, MAX_CENTRALISED)
    if not result.solvable and failed is not None and order is None and errands:
        helped = _with_errands(program, world, timed, result, tries)
        states += helped.states
        if helped.solvable:
            helped.states, helped.seconds = states, time.perf_counter() - started
            return helped
    if not result.solvable and failed is not None and order is None and cbs:
        from crl.planning.cbs import MAX_NODES, SECONDS, SMALL_NODES, SMALL_SECONDS, plan_cbs

        searched = plan_cbs(program, *((SMALL_NODES, SMALL_SECONDS) if small else (MAX_NODES, SECONDS)),
                            errands=errands)
        states += searched.states
        if searched.solvable:
            searched.explanation = result.explanation + "; planned by conflict-based search instead: " \
                + searched.explanation
            searched.states, searched.seconds = states, time.perf_counter() - started
            return searched
        result.explanation += "; " + searched.explanation
    # No plan found: the relaxation (crl/planning/team_relaxed.py) may prove that none exists.
    from crl.planning.team_relaxed import certify_unsolvable

    if not result.solvable and failed is not None and small:
        central = plan_agents(program)
        if central.solvable:
            central.explanation = result.explanation + "; planned by the centralised planner instead"
        central.states += states
        central.seconds = time.perf_counter() - started
        return certify_unsolvable(program, central)
    result.states, result.seconds = states, time.perf_counter() - started
    result.order = tried[-1]
    return certify_unsolvable(program, result)


def _with_errands(program: Program, world: World, timed: Program, failed: TeamPlan, tries: int) -> TeamPlan:
    """Prioritised planning with errands (crl/planning/errands.py), at most `tries` orders, after every order
    failed; on failure, the explanation of `failed` says so."""
    from crl.planning.errands import plan_errands

    helped = plan_errands(program, world, timed, sorted(world.agents), max(tries, 2))
    if helped.solvable:
        helped.explanation = failed.explanation + "; planned with " + helped.explanation
    else:
        failed.explanation += "; with errands: " + helped.explanation
    return helped


def _plan_in_order(program: Program, world: World, timed: Program, order: list[int], errands: dict | None = None,
                   seen: dict | None = None) -> tuple[TeamPlan, int | None]:
    """The plan in `order`, or no plan and the agent that found no way (None if no order can help). With
    `errands` (agent -> its errands, crl/planning/errands.py), each agent's search runs its errands; into
    `seen`, the plans read so far (`reads`, agent -> `_read` of its proof) and the last search's model."""
    from crl.planning.errands import errand_facts

    codes = codes_of(program)
    reads: dict[int, tuple] = {}
    if seen is not None:
        seen["reads"] = reads
    plans = _Reservations(world)
    proofs: dict[int, Proof] = {}
    states = 0
    model = None
    for agent in order:
        for horizon in dict.fromkeys((plans.short_horizon(), plans.horizon())):
            given = plans.facts(agent, horizon) | errand_facts((errands or {}).get(agent, ()))
            searched = timed.with_facts({pred: (rows, timed.facts.get(pred, set())) for pred, rows in given.items()})
            model = evaluate(searched, goals=["timed_goal"], stop_when="timed_goal")
            states += model.count("at_t")
            goals = model.facts("timed_goal")
            if seen is not None:
                seen["model"] = model
            if goals or not any(row[0] == horizon for row in model.facts("at_t")):
                break  # found, or no state reached the horizon: a longer one finds nothing either
        if not goals and not any(row[0] == agent for row in model.facts("agent_goal")):
            result = TeamPlan(world, False, planner="prioritised", explanation=f"agent {agent} has no goal (no G in "
                              f"the map, no goal_of({agent}, X, Y))")
            result.states = states
            return result, None
        if not goals:
            result = TeamPlan(world, False, planner="prioritised",
                              explanation=f"prioritised planning (order {', '.join(map(str, order))}) found no way "
                              f"for agent {agent} around the agents planned before it within {horizon} steps")
            result.states = states
            return result, agent
        proof = kept(extract(model, "timed_goal", min(goals)))
        proofs[agent] = proof
        reads[agent] = _read(proof)
        plans.add_read(agent, *reads[agent])
    result = _team_plan(world, plans, proofs, order, codes)
    result.states = states
    hooks = with_hooks(world, model)
    result.world = hooks
    result.simulator = TeamSimulator(hooks, codes=codes, goals=agent_goals(model, len(world.agents)))
    result.replay = result.simulator.replay(result.actions())
    return result, None


def _chain(proof: Proof) -> list[int]:
    """The `at_t` nodes of an agent's proof, time 0 first: each step's first premise is the state before."""
    nodes = proof.nodes
    chain = [nodes[-1].premises[0]]
    while nodes[chain[-1]].premises and nodes[nodes[chain[-1]].premises[0]].pred == "at_t":
        chain.append(nodes[chain[-1]].premises[0])
    chain.reverse()
    return chain


def _read(proof: Proof) -> tuple[list[Cell], list[int], list[int], list[tuple[int, int, int]]]:
    """An agent's proof, time 0 first: its cells, key masks and code masks, and the tells it
    heard, `(step, code bit, sender)`, read off the `hear` premises of its steps."""
    nodes = proof.nodes
    chain = _chain(proof)
    heard = []
    for i in chain[1:]:
        for p in nodes[i].premises:
            if nodes[p].pred == "hear":
                t, _, _, bit, sender = nodes[p].args
                heard.append((t, bit, sender))
    return ([tuple(nodes[i].args[1:3]) for i in chain], [nodes[i].args[3] for i in chain],
            [nodes[i].args[4] for i in chain], heard)


def _team_plan(world: World, plans: _Reservations, proofs: dict[int, Proof], order: list[int],
               codes: set[str]) -> TeamPlan:
    makespan = max(len(cells) - 1 for cells in plans.cells.values())
    letters = {bit: letter for letter, bit in world.key_bits().items()}
    learnt: dict[tuple[int, str], str] = {}  # (agent, code) -> how it came to know it
    timelines: dict[int, list[TeamStep]] = {}
    paths: dict[int, list[Cell]] = {}
    costs: dict[int, int] = {}
    for agent in order:  # a sender is planned before its receivers: its knowledge is read first
        cells = plans.cells[agent] + [plans.cells[agent][-1]] * (makespan + 1 - len(plans.cells[agent]))
        paths[agent] = cells
        before = order[:order.index(agent)]
        chain = _chain(proofs[agent])
        states = [proofs[agent].nodes[i].args for i in chain]
        heard = {t: (bit, sender) for (sender, t), (receiver, bit) in plans.tells.items() if receiver == agent}
        told = {t: (receiver, bit) for (sender, t), (receiver, bit) in plans.tells.items() if sender == agent}
        steps = []
        for t in range(1, makespan + 1):
            move = DIRECTIONS.get((cells[t][0] - cells[t - 1][0], cells[t][1] - cells[t - 1][1]), "wait")
            node = chain[min(t, len(chain) - 1)]
            if t in told:
                receiver, bit = told[t]
                steps.append(TeamStep(t, agent, f"tell {receiver} {letters[bit]}", cells[t],
                                      f"tells agent {receiver} code {letters[bit]} "
                                      f"({learnt.get((agent, letters[bit]), 'not known to it')})",
                                      node))
                continue
            if t >= len(chain):
                steps.append(TeamStep(t, agent, move, cells[t], "waits, done", node))
                continue
            parts = []
            if t in heard:
                bit, sender = heard[t]
                source = learnt.get((sender, letters[bit]), "not known to it")
                who = "who " + source.replace("read at", "read it at", 1).replace("received from",
                                                                                   "received it from", 1)
                parts.append(f"receives code {letters[bit]} from agent {sender} ({who})")
                learnt[(agent, letters[bit])] = f"received from agent {sender} at t={t} ({who})"
            if move == "wait":
                blockers = [a for a in before if plans.cells[a][min(t, len(plans.cells[a]) - 1)]
                            in _neighbours(cells[t])]
                parts.append("waits" + (f" for agent {', '.join(map(str, blockers))}" if blockers else ""))
            else:
                parts.append(_reason(world, plans, agent, cells[t], states[t - 1], states[t], t, learnt, codes))
            reason = "; ".join(p for p in parts if p)
            if t == len(chain) - 1:
                reason += "; reaches its goal, done: stays on it"
            steps.append(TeamStep(t, agent, move, cells[t], reason, chain[t]))
        timelines[agent] = steps
        costs[agent] = max([len(plans.cells[agent]) - 1] + list(told))
    timelines = dict(sorted(timelines.items()))
    paths = dict(sorted(paths.items()))
    costs = dict(sorted(costs.items()))
    return TeamPlan(world, True, timelines=timelines, paths=paths, makespan=makespan,
                    sum_of_costs=sum(costs.values()), costs=costs, proofs=proofs, planner="prioritised")


def _reason(world: World, plans: _Reservations, agent: int, here: Cell, before: tuple, after: tuple, t: int,
            learnt: dict, codes: set[str]) -> str:
    """Why an agent may step onto `here` (its `at_t` states before and after), and what it gains there."""
    bits = world.key_bits()
    parts = []
    door = world.doors.get(here)
    if door is not None:
        bit = bits[door]
        if door in codes:
            parts.append(f"code door {door.upper()}: knows code {door}, {learnt.get((agent, door), 'from nowhere')}")
        elif before[3] & bit:
            parts.append(f"door {door.upper()}: holds key {door}")
        elif bit in plans.opened:
            when, who = plans.opened[bit]
            parts.append(f"door {door.upper()} opened by agent {who} at t={when}")
    for letter, bit in sorted(bits.items()):
        if after[3] & bit and not before[3] & bit:
            parts.append(f"picks up key {letter}")
        if after[4] & bit and not before[4] & bit and (agent, letter) not in learnt:
            learnt[(agent, letter)] = f"read at t={t}"
            parts.append(f"reads code {letter} on the terminal")
    return "; ".join(parts) or "floor"


def _neighbours(cell: Cell) -> set[Cell]:
    return {(cell[0] + dx, cell[1] + dy) for dx, dy in MOVES.values()}


def reservations_match(result: TeamPlan, order: list[int] | None = None) -> bool:
    """Whether each agent's proof assumed of the agents before it exactly what their proofs say.

    The facts a proof relies on are its axioms and, for the negated `busy` and `crossing`, the
    extensions it embeds; each must be what the agents before it do. A `hear` axiom is a tell
    whose sender, planned before, knows the code and stays next to the receiver in its proof.
    """
    world = result.world
    order = list(order) if order is not None else sorted(world.agents)
    plans = _Reservations(world)
    for agent in order:
        data = result.proofs[agent].to_json()
        horizons = [fact["args"][0] for fact in data["axioms"] if fact["pred"] == "horizon"]
        if len(horizons) > 1:
            return False
        given = plans.facts(agent, horizons[0] if horizons else plans.horizon())  # any horizon: the facts for it
        if not assumes_only(data, given, embeds_all=True):
            return False
        plans.add(agent, result.proofs[agent])
    return True


def assumes_only(data: dict, given: dict[str, set], *, embeds_all: bool) -> bool:
    """Whether the proof `data` assumes of the other agents only what `given` (`_Reservations.facts`) says:
    each of its reservation axioms is among them, and the negated `busy` and `crossing` it embeds are
    exactly them. With `embeds_all` false, a proof that embeds one of the two not at all assumes nothing of it."""
    for fact in data["axioms"]:
        if fact["pred"] in OWN:
            continue  # the agent's own errands: they assume nothing of the others
        if fact["pred"] in given and tuple(fact["args"]) not in given[fact["pred"]]:
            return False
    return all({tuple(row) for row in data["extensions"].get(pred, [])} == given[pred]
               for pred in ("busy", "crossing") if embeds_all or pred in data["extensions"])
