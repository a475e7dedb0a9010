"""Conflict-based search for teams: a tree of constraints above per-agent searches by the engine.

Owns: `plan_cbs(program, max_nodes, seconds, errands=True) -> TeamPlan` and `plans_match(plan)`.

How (Sharon et al., 2015): each node of the constraint tree holds, per agent, a set of
constraints and a plan that keeps them; the node's cost is the sum of the agents' arrival
times. Nodes are expanded cheapest first. A node whose plans do not conflict is the answer;
otherwise its first conflict (earliest time) is resolved by branching, one child per agent
involved, each child replanning only that agent with one more constraint:

- vertex: agents i and j on one cell at time t; the child forbids (t, cell) to one of them
  (a constraint on an agent's goal after its arrival makes it arrive later);
- swap: i moves u -> v while j moves v -> u in step t; the child forbids that move to one;
- key: i and j both pick up key k (keys are single objects); the child forbids k to one,
  which then also keeps off k's cell until the other picks it up.

Each agent's plan is one evaluation of the same rules the prioritised planner uses
(crl/grid/timed.crl, `at_t(T, X, Y, M, K)`, one time step per iteration, so the first
`timed_goal` is the least arrival time under the constraints) with the constraints as its
facts: a vertex constraint is `busy(T, X, Y)`, a forbidden move `crossing(T, X2, Y2, X, Y)`, a
forbidden key a bit of `claimed_mask`, and `settle(X, Y, L)` keeps the agent from settling on
a cell before its last constraint there. The shared objects other agents act on are facts read
off their current plans, as for the prioritised planner: `open_mask` (doors they open and when)
and `hear` (tells they can make). A plan that relied on another agent's door or tell which a
replanning took away is replanned in the same node (no branching); if it then finds no way, the
node is dropped. An agent that finds no way even alone, with what the others' plans give it,
gets errands of other agents for it (crl/planning/errands.py: open a door, walk over to tell a
code) before the tree is searched (worlds/agents/handover.crl, relay.crl); `errands=False`
leaves them out.

With no keys, doors or codes this is plain CBS, and its first answer has the least sum of costs
(of arrival times) of any collision-free plan; with them it is sound but neither complete nor
optimal.

The answer's certificate: every agent is planned once more with the other agents' final plans
as its facts (exactly the facts the prioritised planner gives the last agent of an order:
`busy` for every other agent's cells at every time, `crossing`, `settle`, `open_mask`,
`claimed_mask`, `hear`), until no plan changes. Each agent's proof then checks with `crl
check`, and `plans_match` recomputes, from the other agents' proofs alone, the facts each proof
assumed: when they match, no two plans meet or swap, and every door, key and tell an agent used
is one the others' proofs provide. The team simulator replays the joint plan once more.

Does not own: the rules (crl/grid/timed.crl, crl/grid/agents.crl), the facts of other agents'
plans and the reading of proofs into timelines (crl/planning/prioritised.py).
"""

from __future__ import annotations

import heapq
import itertools
import time

from crl.engine import evaluate
from crl.grid import World
from crl.grid.team import TeamSimulator
from crl.planning.agents import TeamPlan, agent_goals, codes_of, team_world, with_hooks
from crl.planning.errands import Relaxed, describe, diagnose, errand_facts, tell_errands
from crl.planning.prioritised import _read, _Reservations, _team_plan, assumes_only, kept, timed_program
from crl.program import Program
from crl.proof import Proof, extract

MAX_NODES = 2000
"""Constraint-tree nodes expanded before giving up."""
SECONDS = 60.0
"""Wall time before giving up."""
SMALL_NODES, SMALL_SECONDS = 128, 10.0
"""The limits for a team the centralised planner takes next: it also finds that there is no plan, which
conflict-based search cannot (it gives up at its limits). On the generated test worlds every plan CBS finds
takes at most 63 nodes, worlds/agents/three.crl 72."""
ROUNDS = 4
"""Rounds of the certificate's replanning before giving up on a fixed point."""

Constraint = tuple
"""("v", t, x, y): not on (x, y) at t; ("e", t, x, y, x2, y2): not (x, y) -> (x2, y2) in step t; ("k", bit)."""


class _Plan:
    """One agent's plan: its proof and what the proof says, read once."""

    __slots__ = ("proof", "cells", "masks", "known", "heard", "given")

    def __init__(self, proof: Proof, given: dict[str, set]):
        self.proof = proof
        self.cells, self.masks, self.known, self.heard = _read(proof)
        self.given = given

    @property
    def cost(self) -> int:
        return len(self.cells) - 1


class _Search:
    """The per-agent searches of one world: the rules, and the facts each search is given."""

    def __init__(self, program: Program):
        self.world: World = team_world(program, limit=None)
        self.timed = timed_program(program)
        self.free = [(x, y) for y in range(self.world.height) for x in range(self.world.width)
                     if self.world.is_cell((x, y))]
        self.keys = {bit: cell for cell, letter in self.world.keys.items()
                     for name, bit in self.world.key_bits().items() if name == letter}
        self.code_letters = codes_of(program)
        self.codes = bool(self.code_letters)
        self.unsettled = {(x, y, 0) for x, y in self.free}
        self.errands: dict[int, list] = {}  # agent -> its errands (crl/planning/errands.py)
        self.model = None
        self.searches = 0
        self.states = 0

    def others(self, agent: int, plans: dict[int, _Plan]) -> _Reservations:
        res = _Reservations(self.world, self.free)
        for other in sorted(plans):
            if other != agent:
                plan = plans[other]
                res.add_read(other, plan.cells, plan.masks, plan.known, plan.heard)
        return res

    def horizon(self, agent: int, mine: frozenset, plans: dict[int, _Plan], short: bool = False) -> int:
        """The last time a constraint or another agent's plan names, plus twice the free cells (or, when
        `short`, tried first, plus at most the map's width and height)."""
        last = max([0] + [c[1] for c in mine if c[0] != "k"] + [p.cost for a, p in plans.items() if a != agent])
        return last + (min(2 * len(self.free), self.world.width + self.world.height) if short else 2 * len(self.free))

    def facts(self, agent: int, mine: frozenset, plans: dict[int, _Plan], horizon: int) -> dict[str, set]:
        """The facts of agent's search under its constraints `mine`, the others' plans giving doors and tells."""
        res = self.others(agent, plans)
        busy = {c[1:] for c in mine if c[0] == "v"}
        crossing = {(c[1], c[4], c[5], c[2], c[3]) for c in mine if c[0] == "e"}
        claimed = 0
        for c in mine:
            if c[0] == "k":
                claimed |= c[1]
                when = res.claimed.get(c[1], (None, horizon + 1))[1]  # off the key's cell until the holder has it
                busy.update((t, *self.keys[c[1]]) for t in range(when))
        settle: dict = {}
        for t, x, y in busy:
            settle[(x, y)] = max(settle.get((x, y), 0), t + 1)
        mask, opened, open_mask = 0, sorted((when, bit) for bit, (when, _) in res.opened.items()), set()
        for t in range(horizon + 1):  # open_mask(T, O): the doors opened before T
            while opened and opened[0][0] < t:
                mask |= opened.pop(0)[1]
            open_mask.add((t, mask))
        settled = self.unsettled - {(x, y, 0) for x, y in settle} | {(x, y, last) for (x, y), last in settle.items()}
        return {"me": {(agent,)}, "horizon": {(horizon,)}, "busy": busy, "crossing": crossing,
                "open_mask": open_mask, "claimed_mask": {(claimed,)}, "settle": settled,
                "hear": res._hear(horizon) if self.codes else set()}

    def plan(self, agent: int, mine: frozenset, plans: dict[int, _Plan]) -> _Plan | None:
        """The agent's earliest arrival under its constraints, the short horizon first."""
        for horizon in dict.fromkeys((self.horizon(agent, mine, plans, True), self.horizon(agent, mine, plans))):
            plan = self.run(agent, self.facts(agent, mine, plans, horizon))
            if plan is not None or not any(row[0] == horizon for row in self.model.facts("at_t")):
                return plan  # found, or no state reached the horizon: a longer one finds nothing either
        return None

    def run(self, agent: int, given: dict[str, set]) -> _Plan | None:
        """One evaluation of the timed rules with `given`: the agent's earliest arrival, or None."""
        timed = self.timed
        given = given | errand_facts(self.errands.get(agent, ()))
        searched = timed.with_facts({pred: (rows, timed.facts.get(pred, set())) for pred, rows in given.items()})
        model = evaluate(searched, goals=["timed_goal"], stop_when="timed_goal")
        self.model = model
        self.searches += 1
        self.states += model.count("at_t")
        goals = model.facts("timed_goal")
        return _Plan(kept(extract(model, "timed_goal", min(goals))), given) if goals else None


def _stale(search: _Search, agent: int, plan: _Plan, mine: frozenset, plans: dict[int, _Plan]) -> bool:
    """Whether agent's plan assumed something that the facts its search would now be given (with the same
    horizon) no longer say."""
    (horizon,), = plan.given["horizon"]
    given = search.facts(agent, mine, plans, horizon)
    if given["busy"] != plan.given["busy"] or given["crossing"] != plan.given["crossing"]:
        return True
    return any(node.clause is None and node.pred in ("open_mask", "hear", "settle", "claimed_mask")
               and node.args not in given[node.pred] for node in plan.proof.nodes)


def _shares(search: _Search, plan: _Plan) -> tuple:
    """What of a plan the other agents' searches are given: the doors it opens and the keys it picks up,
    with their times, and, in a world with codes, its cells and what it knows (the tells it can make)."""
    doors, keys = [], []
    bits = search.world.key_bits()
    for t in range(1, len(plan.cells)):
        door = search.world.doors.get(plan.cells[t])
        if door is not None and plan.masks[t] & bits[door]:
            doors.append((t, bits[door]))
        if plan.masks[t] != plan.masks[t - 1]:
            keys.append((t, plan.masks[t]))
    return (tuple(doors), tuple(keys)) + ((tuple(plan.cells), tuple(plan.known)) if search.codes else ())


def _refresh(search: _Search, constraints: dict[int, frozenset], plans: dict[int, _Plan]) -> bool:
    """Replan, until none is left, every agent whose plan relied on a door or tell the others' plans no
    longer give (or whose key cells' wait changed); False when one then finds no way."""
    for _ in range(2 * len(plans) + 2):
        changed = False
        for agent in sorted(plans):
            if _stale(search, agent, plans[agent], constraints[agent], plans):
                plan = search.plan(agent, constraints[agent], plans)
                if plan is None:
                    return False
                plans[agent] = plan
                changed = True
        if not changed:
            return True
    return False


def _conflict(search: _Search, plans: dict[int, _Plan]) -> tuple | None:
    """The earliest conflict of the plans: ("v", t, cell, i, j), ("e", t, u, v, i, j) or ("k", t, bit, i, j)."""
    agents = sorted(plans)
    makespan = max(p.cost for p in plans.values())
    at = {a: plans[a].cells + [plans[a].cells[-1]] * (makespan - plans[a].cost) for a in agents}
    first: dict[int, tuple[int, int]] = {}  # key bit -> (time, agent) of its first pick-up
    found = None
    for a in agents:
        masks = plans[a].masks
        for t in range(1, len(masks)):
            gained = masks[t] & ~masks[t - 1]
            for bit in search.keys:
                if gained & bit:
                    if bit in first and first[bit][1] != a:
                        when = max(t, first[bit][0])
                        if found is None or when < found[1]:
                            found = ("k", when, bit, first[bit][1], a)
                    else:
                        first[bit] = (t, a)
    for t in range(1, makespan + 1):
        if found is not None and found[1] <= t:
            return found
        where: dict = {}
        for a in agents:
            cell = at[a][t]
            if cell in where:
                return ("v", t, cell, where[cell], a)
            where[cell] = a
        moves = {(at[a][t - 1], at[a][t]): a for a in agents if at[a][t - 1] != at[a][t]}
        for (u, v), a in moves.items():
            b = moves.get((v, u))
            if b is not None:
                return ("e", t, u, v, min(a, b), max(a, b)) if a < b else ("e", t, v, u, b, a)
    return found


def _branches(conflict: tuple) -> list[tuple[int, Constraint]]:
    kind, t = conflict[0], conflict[1]
    if kind == "v":
        cell, i, j = conflict[2:]
        return [(i, ("v", t, *cell)), (j, ("v", t, *cell))]
    if kind == "e":
        u, v, i, j = conflict[2:]
        return [(i, ("e", t, *u, *v)), (j, ("e", t, *v, *u))]
    bit, i, j = conflict[2:]
    return [(i, ("k", bit)), (j, ("k", bit))]


def plan_cbs(program: Program, max_nodes: int = MAX_NODES, seconds: float = SECONDS, errands: bool = True) -> TeamPlan:
    """A collision-free joint plan by conflict-based search, each agent's plan a checked proof.

    >>> import crl
    >>> corridor = "grid {\\n#######\\n#1...2#\\n###.###\\n#######\\n}\\ngoal_of(1, 5, 1).\\ngoal_of(2, 1, 1).\\n"
    >>> plan = plan_cbs(crl.parse(corridor, "corridor.crl"))
    >>> plan.planner, plan.makespan, plan.sum_of_costs, plan.replay.collisions
    ('cbs', 6, 11, [])
    """
    started = time.perf_counter()
    search = _Search(program)
    world = search.world
    agents = sorted(world.agents)
    codes = codes_of(program)

    def failed(why: str) -> TeamPlan:
        result = TeamPlan(world, False, planner="cbs", explanation=f"conflict-based search found no plan: {why}")
        result.states, result.seconds = search.states, time.perf_counter() - started
        return result

    constraints = {a: frozenset() for a in agents}
    plans: dict[int, _Plan] = {}
    errands_given: dict = {"words": [], "for_whom": {}, "supplied": set(), "relaxed": None}
    for agent in agents:
        plan = search.plan(agent, constraints[agent], plans)
        if plan is not None:
            plans[agent] = plan
        elif not any(row[0] == agent for row in search.model.facts("agent_goal")):
            return failed(f"agent {agent} has no goal (no G in the map, no goal_of({agent}, X, Y))")
    for agent in agents:  # a second try, with every other agent's doors and tells
        if agent not in plans:
            plan = search.plan(agent, constraints[agent], plans)
            if plan is None and errands:
                plan = _with_errands(search, agent, constraints, plans, errands_given)
            if plan is None:
                return failed(f"agent {agent} finds no way to its goal even alone, with the doors the others open "
                              "and the tells they can make on their own ways"
                              + (", nor with errands of the others for it" if errands else ""))
            plans[agent] = plan
    if not _refresh(search, constraints, plans):
        return failed("the agents' plans rely on doors or tells that their other plans take away")
    tie = itertools.count()
    queue = [(sum(p.cost for p in plans.values()), next(tie), constraints, plans)]
    expanded = 0
    kinds = {"v": 0, "e": 0, "k": 0}  # the conflicts branched on, by kind
    while queue:
        if expanded >= max_nodes:
            return failed(f"{max_nodes} constraint-tree nodes expanded without a conflict-free plan")
        if time.perf_counter() - started > seconds:
            return failed(f"no conflict-free plan within {seconds:g} s ({expanded} nodes expanded)")
        _, _, constraints, plans = heapq.heappop(queue)
        expanded += 1
        conflict = _conflict(search, plans)
        if conflict is None:
            result = _answer(search, plans, codes, started)
            if result is None:
                return failed("its conflict-free plans did not settle into matching proofs")
            result.explanation = (f"{expanded} constraint-tree nodes expanded, branching on {kinds['v']} vertex, "
                                  f"{kinds['e']} swap and {kinds['k']} key conflicts; {search.searches} agent searches")
            if search.errands:
                result.explanation = "errands: " + "; ".join(errands_given["words"]) + ". " + result.explanation
                result.errands = {a: list(e) for a, e in sorted(search.errands.items())}
                tell_errands(result, errands_given["relaxed"], search.errands, errands_given["for_whom"])
            return result
        kinds[conflict[0]] += 1
        for agent, constraint in _branches(conflict):
            if constraint in constraints[agent]:
                continue
            child = dict(constraints)
            child[agent] = constraints[agent] | {constraint}
            replanned = dict(plans)
            plan = search.plan(agent, child[agent], replanned)
            if plan is None:
                continue
            shared = _shares(search, plan) != _shares(search, replanned[agent])
            replanned[agent] = plan
            if shared and not _refresh(search, child, replanned):  # the others' facts changed
                continue
            heapq.heappush(queue, (sum(p.cost for p in replanned.values()), next(tie), child, replanned))
    return failed(f"every branch of the constraint tree ends with an agent that finds no way ({expanded} nodes)")


def _with_errands(search: _Search, agent: int, constraints: dict, plans: dict[int, _Plan], given: dict,
                  depth: int = 0) -> _Plan | None:
    """The agent's plan after errands of other agents for it (crl/planning/errands.py): each helper is
    replanned with its new errand (and, if it then finds no way, given errands in turn, a few levels deep)."""
    world = search.world
    if given["relaxed"] is None:
        given["relaxed"] = Relaxed(world, search.model, codes_of_world(search))
    relaxed = given["relaxed"]
    for _ in range(3):
        claims, opened = {}, 0
        for a, plan in plans.items():
            claims[a] = plan.masks[-1]
            for t, cell in enumerate(plan.cells):
                if cell in relaxed.doors and plan.masks[t] & relaxed.doors[cell]:
                    opened |= relaxed.doors[cell]
        free_bit = 1 << len(world.key_bits())
        for mine in search.errands.values():
            free_bit = max([free_bit] + [e[5] << 1 for e in mine])
        new = diagnose(relaxed, agent, dict(world.agents), claims, opened, search.errands, free_bit, given["supplied"])
        if not new:
            return None
        for helper, more in sorted(new.items()):
            search.errands.setdefault(helper, []).extend(more)
            given["words"] += [f"agent {helper} {describe(relaxed, e, agent)}" for e in more]
            given["for_whom"].update((e[5], agent) for e in more)
            given["supplied"].update((agent, e[3] | e[4]) for e in more)
        for helper in sorted(new):
            plan = search.plan(helper, constraints[helper], plans)
            if plan is None and depth < 3:
                plan = _with_errands(search, helper, constraints, plans, given, depth + 1)
            if plan is None:
                return None
            plans[helper] = plan
        plan = search.plan(agent, constraints[agent], plans)
        if plan is not None:
            return plan
    return None


def codes_of_world(search: "_Search") -> set[str]:
    """The code letters of the search's world (the ones whose doors need knowledge, not a key)."""
    return search.code_letters


def _certify(search: _Search, plans: dict[int, _Plan]) -> dict[int, _Plan] | None:
    """Each agent planned again with the others' plans as facts, until no plan changes; None if none settles."""
    plans = dict(plans)
    for _ in range(ROUNDS):
        changed = False
        for agent in sorted(plans):
            res = search.others(agent, plans)
            horizon = max(p.cost for p in plans.values()) + 1
            plan = search.run(agent, res.facts(agent, horizon))
            if plan is None:
                return None
            if plan.cells != plans[agent].cells or plan.masks != plans[agent].masks \
                    or plan.known != plans[agent].known or plan.heard != plans[agent].heard:
                changed = True
            plans[agent] = plan
        if not changed:
            return plans
    return None


def _answer(search: _Search, plans: dict[int, _Plan], codes: set[str], started: float) -> TeamPlan | None:
    certified = _certify(search, plans)
    if certified is None:
        return None
    world = search.world
    proofs = {a: p.proof for a, p in certified.items()}
    order = _senders_first(certified)
    res = _Reservations(world)
    for agent in order:
        res.add(agent, proofs[agent])
    result = _team_plan(world, res, proofs, order, codes)
    result.planner = "cbs"
    result.order = order
    result.states = search.states
    hooks = with_hooks(world, search.model)
    result.world = hooks
    result.simulator = TeamSimulator(hooks, codes=codes, goals=agent_goals(search.model, len(world.agents)))
    result.replay = result.simulator.replay(result.actions())
    result.seconds = time.perf_counter() - started
    return result


def _senders_first(plans: dict[int, _Plan]) -> list[int]:
    """The agents, each sender of a tell before its receiver where the tells allow (their timelines read so)."""
    after = {a: {s for _, _, s in p.heard} for a, p in plans.items()}
    order: list[int] = []
    while len(order) < len(plans):
        ready = [a for a in sorted(plans) if a not in order and after[a] <= set(order)]
        order.append(ready[0] if ready else min(a for a in plans if a not in order))
    return order


def plans_match(result: TeamPlan) -> bool:
    """Whether each agent's proof assumed of the other agents exactly what their proofs say.

    For each agent, the facts its search is given are recomputed from the other agents' proofs
    (with the horizon its proof states): its axioms among them must be there, and the negated
    `busy` and `crossing` embed exactly those (a proof of an agent that never steps embeds
    neither). Then no two agents meet or swap (each agent's
    steps are `not busy`, `not crossing` of every other's cells and moves, and it settles only
    where nobody comes later), and each door, key and tell it used, the others provide.
    """
    world = result.world
    proofs = result.proofs
    if set(proofs) != set(world.agents):
        return False
    if any(proof.goal.pred != "timed_goal" for proof in proofs.values()):
        return False
    for agent, proof in proofs.items():
        data = proof.to_json()
        horizons = [f["args"][0] for f in data["axioms"] if f["pred"] == "horizon"]
        if len(horizons) > 1:
            return False
        if not horizons:  # a proof without a step: the horizon the certificate gives
            horizons = [max(p.goal.args[0] for p in proofs.values()) + 1]
        res = _Reservations(world)
        for other in sorted(proofs):
            if other != agent:
                res.add(other, proofs[other])
        # a proof without a step embeds neither busy nor crossing: it assumes nothing of them
        if not assumes_only(data, res.facts(agent, horizons[0]), embeds_all=False):
            return False
    return True
