"""Joint plans of several agents as proofs: the centralised optimal planner.

Owns: `plan_agents(program) -> TeamPlan`, the joint-step rules of a team of n agents
(`joint_rules(n, costs)`: text made only from integers and fixed names, never from the
user's program), reading per-agent timelines and their justifications off the proof, and
replaying them in the independent team simulator (crl.grid.team).

How: a joint state is one fact `js(...)` (docs/agents.md). Semi-naive evaluation derives the
joint states in breadth-first order, one joint step per iteration, so the first iteration
that derives the team's goal gives the minimal makespan. Two searches, both by the engine:
1. `js(X1, Y1, M1, K1, ..., O)`: whether the agents can all stand on their goals, and the
   least makespan T; it terminates on every world (finitely many joint states).
2. the same states with, per agent, a flag F (done: on its goal for good, only waiting) and
   the cost C so far (one per agent not done per step), bounded by the sum of costs of the
   first search's plan (which has makespan T, so a plan within the bound exists): the goal
   `team_goal(C)` is first derived at makespan T, and the least C among those is the least
   sum of costs of a plan of makespan T. Its proof is the plan.
Each joint step's rule checks, as comparisons the checker replays, that no two agents end
on one cell (`(Xi - Xj) bor (Yi - Yj) != 0`) or swap cells, that each agent passes a door
with its own key or an opened one, a code door with a code it knows, and that a tell's
sender knows what it tells and stands next to the receiver.

Does not own: the per-agent relations the steps look up (crl/grid/agents.crl), the simulator.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from importlib import resources

from crl.engine import evaluate
from crl.errors import Source, UsageError, WorldError
from crl.grid import DIRECTIONS, MOVES, World
from crl.grid.team import TeamReplay, TeamSimulator
from crl.program import Program, build
from crl.proof import Proof, extract
from crl.syntax.parse import parse_text

Cell = tuple[int, int]
AGENTS_NAME = "crl/grid/agents.crl"
MAX_CENTRALISED = 4
"""The largest team the centralised planner takes: its joint states grow as cells ** n."""


@dataclass(frozen=True)
class TeamStep:
    """What one agent does in the joint step that ends at `time`, and why it is allowed."""

    time: int
    agent: int
    action: str           # up, down, left, right, wait, or "tell 2 c" (tell agent 2 code c)
    to: Cell
    reason: str
    node: int             # the proof node of the joint state this step leads to

    def __str__(self) -> str:
        return f"t={self.time} agent {self.agent}: {self.action} at ({self.to[0]},{self.to[1]}): {self.reason}"


@dataclass
class TeamPlan:
    world: World
    solvable: bool
    timelines: dict[int, list[TeamStep]] = field(default_factory=dict)
    paths: dict[int, list[Cell]] = field(default_factory=dict)
    makespan: int = 0
    sum_of_costs: int = 0
    costs: dict[int, int] = field(default_factory=dict)
    proof: Proof | None = None                             # the joint plan's proof (centralised)
    certificate: dict | None = None                        # unsolvable: the certificate (crl/planning/team_relaxed.py)
    program: Program | None = None                         # the program it is a proof in: world + team rules
    proofs: dict[int, Proof] = field(default_factory=dict)  # each agent's proof (prioritised)
    order: list[int] = field(default_factory=list)          # the order agents were planned in (prioritised)
    replay: TeamReplay | None = None
    simulator: TeamSimulator | None = None                 # what the plan was replayed in
    explanation: str = ""
    planner: str = "centralised"                           # which planner found it: centralised or prioritised
    seconds: float = 0.0
    states: int = 0

    def actions(self) -> dict[int, list[str]]:
        return {a: [s.action for s in steps] for a, steps in self.timelines.items()}


def _state_vars(i: int, suffix: str, costs: bool) -> list[str]:
    return [f"X{i}{suffix}", f"Y{i}{suffix}", f"M{i}{suffix}", f"K{i}{suffix}"] + ([f"F{i}{suffix}"] if costs else [])


def _state(n: int, suffix: str, costs: bool, done: dict[int, str] | None = None) -> str:
    names: list[str] = []
    for i in range(1, n + 1):
        vs = _state_vars(i, suffix, costs)
        if done and i in done and costs:
            vs[-1] = done[i]
        names += vs
    names += [f"O{suffix}"] + ([f"C{suffix}", f"T{suffix}"] if costs else [])
    return f"js({', '.join(names)})"


def _step_rule(n: int, costs: bool, tell: tuple[int, int] | None) -> str:
    """One joint step: every agent moves (or waits), or `tell = (s, r)`: s tells r a code."""
    sender, receiver = tell if tell else (None, None)
    body = [_state(n, "", costs, {sender: "0"} if sender else None)]
    held = " bor ".join(f"M{i}" for i in range(1, n + 1))
    body.append(f"H = {held}")
    heads: dict[int, list[str]] = {}
    opened = ["O"]
    if sender:
        body += [f"in_range(X{sender}, Y{sender}, X{receiver}, Y{receiver})", "code_bit(_, B)",
                 f"K{sender} band B = B", f"K{receiver} band B = 0"]
        if costs:
            body.append(f"agent_move({sender}, X{sender}, Y{sender}, 0, X{sender}, Y{sender}, F{sender}n)")
        heads[sender] = [f"X{sender}", f"Y{sender}", f"M{sender}", f"K{sender}"] + ([f"F{sender}n"] if costs else [])
    for i in range(1, n + 1):
        if i == sender:
            continue
        if costs:
            body.append(f"agent_move({i}, X{i}, Y{i}, F{i}, X{i}n, Y{i}n, F{i}n)")
        else:
            body.append(f"step_to(X{i}, Y{i}, X{i}n, Y{i}n, _)")
        body.append(f"enter(X{i}n, Y{i}n, D{i}, P{i}, S{i}, R{i})")
        body.append(f"(M{i} bor O) band D{i} = D{i}")
        body.append(f"K{i} band S{i} = S{i}")
        body.append(f"M{i}n = M{i} bor (P{i} - (P{i} band H))")
        body.append(f"K{i}n = K{i} bor R{i}" + (" bor B" if i == receiver else ""))
        opened.append(f"D{i}")
        heads[i] = _state_vars(i, "n", costs)
    where = {i: (heads[i][0], heads[i][1]) for i in heads}
    for i in range(1, n + 1):
        for j in range(i + 1, n + 1):
            (xi, yi), (xj, yj) = where[i], where[j]
            body.append(f"({xi} - {xj}) bor ({yi} - {yj}) != 0")
            if i != sender and j != sender:
                body.append(f"({xi} - X{j}) bor ({yi} - Y{j}) bor ({xj} - X{i}) bor ({yj} - Y{i}) != 0")
    body.append(f"On = {' bor '.join(opened)}")
    head = [v for i in range(1, n + 1) for v in heads[i]] + ["On"]
    if costs:
        body.append(f"Cn = C + {n} - " + " - ".join(f"F{i}" for i in range(1, n + 1) if i != sender))
        body += ["Tn = T + 1", "cost_bound(Bound)", "makespan_bound(Last)"]
        # Pruning only (docs/agents.md): an agent not done after the step needs at least D more
        # steps to its goal, all by the least makespan, and costs at least W = max(1, D) more.
        for i in range(1, n + 1):
            body.append(f"goal_rest({i}, {where[i][0]}, {where[i][1]}, {heads[i][4]}, G{i}, W{i})")
            body.append(f"Tn + G{i} <= Last")
        body.append("Cn + " + " + ".join(f"W{i}" for i in range(1, n + 1)) + " <= Bound")
        head += ["Cn", "Tn"]
    return f"js({', '.join(head)}) :- {', '.join(body)}."


def joint_rules(n: int, costs: bool) -> str:
    """The joint-step rules of a team of `n` agents, as crl text (from integers and fixed names).

    >>> print(joint_rules(2, False).splitlines()[1])
    js(X1, Y1, 0, 0, X2, Y2, 0, 0, 0) :- agent_start(1, X1, Y1, 0), agent_start(2, X2, Y2, 0).
    """
    if not 1 <= n <= 9:
        raise UsageError(f"a team has 1 to 9 agents, got {n}")
    lines = [f"% The joint steps of a team of {n} agents" + (", with done flags and costs." if costs else ".")]
    starts = ", ".join(f"agent_start({i}, X{i}, Y{i}, {f'F{i}' if costs else 0})" for i in range(1, n + 1))
    if costs:
        state = ", ".join(f"X{i}, Y{i}, 0, 0, F{i}" for i in range(1, n + 1)) + ", 0, 0, 0"
    else:
        state = ", ".join(f"X{i}, Y{i}, 0, 0" for i in range(1, n + 1)) + ", 0"
    lines.append(f"js({state}) :- {starts}.")
    lines.append(_step_rule(n, costs, None))
    for s in range(1, n + 1):
        for r in range(1, n + 1):
            if s != r:
                lines.append(_step_rule(n, costs, (s, r)))
    if costs:
        lines.append(f"team_goal(C) :- {_state(n, '', True, {i: '1' for i in range(1, n + 1)})[:-2]}_).")
    else:
        goals = ", ".join(f"agent_goal({i}, X{i}, Y{i})" for i in range(1, n + 1))
        lines.append(f"team_goal :- {_state(n, '', False)}, {goals}.")
    return "\n".join(lines) + "\n"


@functools.cache
def agents_items() -> tuple:
    """The parsed per-agent relations of crl/grid/agents.crl (parsed once per process)."""
    text = resources.files("crl.grid").joinpath("agents.crl").read_text(encoding="utf-8")
    return parse_text(text, Source(AGENTS_NAME, text)).items


@functools.cache
def joint_items(n: int, costs: bool) -> tuple:
    """The parsed joint-step rules of a team of `n` agents (see `joint_rules`)."""
    text = joint_rules(n, costs)
    return parse_text(text, Source(f"<joint steps of {n} agents{' with costs' if costs else ''}>", text)).items


def team_program(program: Program, costs: bool, bound: int = 0, pruning: dict[str, set] | None = None) -> Program:
    """The world's program with the team dynamics added: per-agent relations and joint steps;
    with `costs`, the facts `cost_bound(bound)` and the pruning facts `makespan_bound`, `goal_rest`."""
    world = team_world(program)
    if program.items is None:
        raise UsageError("the program was not built from parsed items; load it with crl.load or crl.parse")
    items = list(program.items) + list(agents_items()) + list(joint_items(len(world.agents), costs))
    team = build(items, program.source)
    team.world = program.world
    if costs:
        team.add_facts("cost_bound", [(bound,)])
        for pred in PRUNING:
            team.add_facts(pred, sorted((pruning or {}).get(pred, ())))
    return team


PRUNING = ("makespan_bound", "goal_rest")
"""The facts that only prune the second search: a proof's claim does not depend on them."""


def pruning_facts(world: World, goals: dict[int, frozenset[Cell]], makespan: int) -> dict[str, set]:
    """`makespan_bound(T)` and, per agent, `goal_rest(A, X, Y, F, D, R)`: D the distance from (X, Y)
    to the agent's nearest goal on the map without doors, keys or hooks (a lower bound of the steps
    it needs, so that pruning with it keeps every plan of makespan T), R = max(1, D) when it is not
    done (F = 0), and D = R = 0 on a goal when it is (F = 1)."""
    from collections import deque

    rest: set = set()
    for agent, cells in goals.items():
        dist = {cell: 0 for cell in cells}
        queue = deque(cells)
        while queue:
            x, y = queue.popleft()
            for dx, dy in MOVES.values():
                nxt = (x + dx, y + dy)
                if nxt not in dist and world.is_cell(nxt):
                    dist[nxt] = dist[(x, y)] + 1
                    queue.append(nxt)
        rest.update((agent, x, y, 0, d, max(1, d)) for (x, y), d in dist.items())
        rest.update((agent, x, y, 1, 0, 0) for x, y in cells)
    return {"makespan_bound": {(makespan,)}, "goal_rest": rest}


def checked_program(program: Program, proof) -> Program:
    """The program a team plan's proof (a dict, JSON text or bytes) must embed when it was planned in the world
    `program`: its rules with the team dynamics of the second search and the cost bound the proof states (any
    bound: the plan's claim, a joint plan of the stated sum of costs, does not depend on which)."""
    import json

    data = proof if isinstance(proof, dict) else json.loads(proof)
    axioms = data.get("axioms") if isinstance(data, dict) else None
    bounds = [fact.get("args") for fact in axioms or () if isinstance(fact, dict) and fact.get("pred") == "cost_bound"]
    bound = bounds[0][0] if len(bounds) == 1 and isinstance(bounds[0], list) and len(bounds[0]) == 1 else 0
    pruning = {pred: {tuple(fact["args"]) for fact in axioms or () if isinstance(fact, dict)
                      and fact.get("pred") == pred and isinstance(fact.get("args"), list)} for pred in PRUNING}
    return team_program(program, True, bound if type(bound) is int else 0, pruning)


def team_world(program: Program, limit: int | None = MAX_CENTRALISED) -> World:
    """The world of a program whose map has agents 1..n, checked for what the team dynamics assume."""
    world = program.world
    if world is None or not world.agents:
        raise UsageError(f"{program.source} has no agents", hint="draw agents as digits 1-9 in the map (docs/agents.md)")
    numbers = sorted(world.agents)
    if numbers != list(range(1, len(numbers) + 1)):
        missing = min(set(range(1, len(numbers) + 1)) - set(numbers))
        raise WorldError(f"the agents are numbered {', '.join(map(str, numbers))}: agent {missing} is missing",
                         world.spans.get(world.agents[numbers[-1]]), hint="number the agents 1, 2, ... without gaps")
    if limit is not None and len(numbers) > limit:
        raise UsageError(f"the centralised planner takes at most {limit} agents, the map has {len(numbers)}",
                         hint="its joint states grow as cells ** agents; crl.planning.prioritised plans larger teams")
    seen: dict[str, Cell] = {}
    for cell, letter in sorted(world.keys.items(), key=lambda item: (item[0][1], item[0][0])):
        if letter in seen and letter not in codes_of(program):
            raise WorldError(f"key {letter} appears twice: with agents every key is one object",
                             world.spans.get(cell), notes=((f"key {letter} is also here", world.spans.get(seen[letter])),),
                             hint="give each key its own letter")
        seen[letter] = cell
    return world


def codes_of(program: Program) -> set[str]:
    return {k for (k,) in program.facts.get("code", set())}


DEEPEN = 3
"""How many makespans above the lower bound the planner tries with the pruned search alone."""


def plan_agents(program: Program) -> TeamPlan:
    """The joint plan of least makespan (then least sum of costs) of a world with agents, with its proof.

    First the pruned search with costs alone (`makespan_bound(L)`) for L from the largest
    distance of an agent to its goal up to DEEPEN above it: the first L with a plan is the least
    makespan. If none, the search without costs finds the least makespan (or that there is none)
    and a bound on the sum of costs, and the pruned search runs once more with those.
    """
    started = time.perf_counter()
    world = team_world(program)
    n = len(world.agents)
    codes = codes_of(program)
    states = 0
    goals = agent_goals(evaluate(team_program(program, True), goals=["agent_goal"]), n)
    lower = _lower_bound(world, goals)
    model = None
    known = _known_plan(program) if lower is not None and n > 1 else None
    for last in range(lower, lower + DEEPEN + 1) if lower is not None else ():
        # A plan of makespan `last` known, its sum of costs bounds the search; else n * last does.
        bounds = ([known[1]] if known and known[0] == last else []) + [n * last]
        for bound in bounds:
            team = team_program(program, True, bound, pruning_facts(world, goals, last))
            model = evaluate(team, goals=["team_goal"], stop_when="team_goal")
            states += model.count("js")
            if model.facts("team_goal"):
                break
        if model.facts("team_goal") or (known and known[0] <= last):
            break
    if model is None or not model.facts("team_goal"):
        reach = evaluate(team_program(program, False), goals=["team_goal"], stop_when="team_goal")
        states += reach.count("js")
        if not reach.facts("team_goal"):
            result = TeamPlan(world, False, explanation=explain_unsolvable(world, reach, n, codes))
            result.states = states
            result.seconds = time.perf_counter() - started
            return result
        first = extract(reach, "team_goal", ())
        team = team_program(program, True, sum_of_costs(first, n), pruning_facts(world, goals, len(_chain(first)) - 1))
        model = evaluate(team, goals=["team_goal"], stop_when="team_goal")
        states += model.count("js")
    costs = sorted(model.facts("team_goal"))
    proof = extract(model, "team_goal", costs[0])
    result = read_team_plan(world, proof, n, codes)
    result.program = team
    result.states = states
    hooked = with_hooks(world, model)
    result.simulator = TeamSimulator(hooked, codes=codes, goals=agent_goals(model, n))
    result.replay = result.simulator.replay(result.actions())
    result.world = hooked
    result.seconds = time.perf_counter() - started
    return result


def _known_plan(program: Program) -> tuple[int, int] | None:
    """The makespan and sum of costs of a plan the prioritised planner finds quickly (in two orders), if any.

    Only a bound: a plan of least makespan is at most that long, and the least sum of costs of plans of
    that makespan at most that. (Should the plan not be one of the joint steps, e.g. two tells in one
    step, the search with its bound finds nothing, and the planner searches again without it.)
    """
    from crl.planning.prioritised import plan_prioritised

    quick = plan_prioritised(program, tries=2, fallback=0, cbs=False)
    return (quick.makespan, quick.sum_of_costs) if quick.solvable else None


def _lower_bound(world: World, goals: dict[int, frozenset[Cell]]) -> int | None:
    """The largest distance of an agent's start to its goals on the map without doors (None: some agent has none)."""
    rest = pruning_facts(world, goals, 0)["goal_rest"]
    dist = {(a, x, y): d for a, x, y, f, d, _ in rest if f == 0}
    found = [dist.get((a, *cell)) for a, cell in world.agents.items()]
    return None if None in found else max(found, default=0)


def _chain(proof: Proof) -> list[int]:
    """The joint states of a plan's proof, from the start: each step's first premise is the state before."""
    nodes = proof.nodes
    chain = [nodes[-1].premises[0]]
    while nodes[chain[-1]].clause is not None and nodes[chain[-1]].premises \
            and nodes[nodes[chain[-1]].premises[0]].pred == "js":
        chain.append(nodes[chain[-1]].premises[0])
    chain.reverse()
    return chain


def sum_of_costs(proof: Proof, n: int) -> int:
    """The sum of costs of the plan of a first-search proof: each agent's last step that moves or tells.

    It bounds the second search: that plan, with each agent done after its last such step, is one
    the second search can derive.
    """
    nodes = proof.nodes
    chain = _chain(proof)
    last = [0] * n
    for t in range(1, len(chain)):
        before, after = nodes[chain[t - 1]].args, nodes[chain[t]].args
        tell = next((nodes[p].args for p in nodes[chain[t]].premises if nodes[p].pred == "in_range"), None)
        for a in range(n):
            moved = before[4 * a: 4 * a + 2] != after[4 * a: 4 * a + 2]
            if moved or (tell is not None and tuple(before[4 * a: 4 * a + 2]) == tell[:2]):
                last[a] = t
    return sum(last)


def with_hooks(world: World, model) -> World:
    """The world with the cells the program blocks and the moves it forbids, for the simulator."""
    import dataclasses

    blocked = frozenset((x, y) for x, y in model.facts("blocked")) if model.relation("blocked") else frozenset()
    forbidden = frozenset(model.facts("no_move")) if model.relation("no_move") else frozenset()
    return dataclasses.replace(world, blocked=blocked, forbidden=forbidden) if blocked or forbidden else world


def agent_goals(model, n: int) -> dict[int, frozenset[Cell]]:
    goals: dict[int, set[Cell]] = {i: set() for i in range(1, n + 1)}
    for a, x, y in model.facts("agent_goal"):
        goals.setdefault(a, set()).add((x, y))
    return {a: frozenset(cells) for a, cells in goals.items()}


def _unpack(args: tuple, n: int) -> tuple[list[tuple], int, int]:
    """A js fact with costs: per agent (x, y, keys mask, codes mask, done), the opened mask, the cost."""
    agents = [tuple(args[5 * i: 5 * i + 5]) for i in range(n)]
    return agents, args[5 * n], args[5 * n + 1]


def read_team_plan(world: World, proof: Proof, n: int, codes: set[str]) -> TeamPlan:
    """Per-agent timelines, each step justified, from the chain of joint states of the proof."""
    nodes = proof.nodes
    chain = _chain(proof)
    letters = {bit: letter for letter, bit in world.key_bits().items()}
    states = [_unpack(nodes[i].args, n) for i in chain]
    key_since: dict[str, tuple[int, int]] = {}          # letter -> (agent, time picked up)
    opened_by: dict[str, tuple[int, int]] = {}          # letter -> (agent, time opened)
    learnt: dict[tuple[int, str], str] = {}             # (agent, code) -> how it came to know it
    timelines: dict[int, list[TeamStep]] = {i: [] for i in range(1, n + 1)}
    done_at: dict[int, int] = {}
    for a in range(1, n + 1):
        if states[0][0][a - 1][4]:
            done_at[a] = 0
    for t in range(1, len(chain)):
        node = nodes[chain[t]]
        before, opened_before, _ = states[t - 1]
        after, opened_after, _ = states[t]
        sender = receiver = None
        told = None
        premises = [nodes[p] for p in node.premises]
        in_range = next((p for p in premises if p.pred == "in_range"), None)
        if in_range is not None:
            told = next(p for p in premises if p.pred == "code_bit").args[0]
            sender = next(a for a in range(1, n + 1) if before[a - 1][:2] == in_range.args[:2])
            receiver = next(a for a in range(1, n + 1) if a != sender and before[a - 1][:2] == in_range.args[2:])
        for a in range(1, n + 1):
            (x, y, m, k, f), (x2, y2, m2, k2, f2) = before[a - 1], after[a - 1]
            here = (x2, y2)
            if a == sender:
                action, reason = f"tell {receiver} {told}", f"tells agent {receiver} code {told} ({learnt[(a, told)]})"
            else:
                action = DIRECTIONS.get((x2 - x, y2 - y), "wait")
                reason = _reason(world, a, t, here, action, f, (m, k), (m2, k2), opened_before, opened_after,
                                 letters, key_since, opened_by, learnt, codes, sender if a == receiver else None,
                                 told)
            if reason == "waits":
                passing = [(b, after[b - 1][:2]) for b in range(1, n + 1) if b != a
                           and after[b - 1][:2] != before[b - 1][:2]
                           and abs(after[b - 1][0] - x2) + abs(after[b - 1][1] - y2) == 1]
                if passing:
                    reason = "waits while " + ", ".join(f"agent {b} passes ({bx},{by})" for b, (bx, by) in passing)
            if f2 and not f:
                done_at[a] = t
                reason += "; done: stays on its goal"
            timelines[a].append(TeamStep(t, a, action, here, reason, chain[t]))
    costs = {a: done_at.get(a, len(chain) - 1) for a in range(1, n + 1)}
    _, _, total = states[-1]
    paths = {a: [tuple(s[0][a - 1][:2]) for s in states] for a in range(1, n + 1)}
    return TeamPlan(world, True, timelines=timelines, paths=paths, makespan=len(chain) - 1, sum_of_costs=total,
                    costs=costs, proof=proof)


def _reason(world, a, t, here, action, done, before, after, opened_before, opened_after, letters, key_since, opened_by,
            learnt, codes, sender, told) -> str:
    """Why agent `a` may stand on `here` after step `t`, and what it gains there."""
    (m, k), (m2, k2) = before, after
    parts: list[str] = []
    if sender is not None:
        source = learnt[(sender, told)]  # "read at t=3", or "received from agent 1 at t=9 (...)"
        who = "who " + source.replace("read at", "read it at", 1).replace("received from", "received it from", 1)
        parts.append(f"receives code {told} from agent {sender} ({who})")
        learnt[(a, told)] = f"received from agent {sender} at t={t} ({who})"
    if here in world.doors and action != "wait":
        letter = world.doors[here]
        if letter in codes:
            parts.append(f"code door {letter.upper()}: knows code {letter}, {learnt[(a, letter)]}")
        elif letter in opened_by and opened_by[letter][0] != a:
            who, when = opened_by[letter]
            parts.append(f"door {letter.upper()} opened by agent {who} at t={when}")
        elif letter in opened_by:
            parts.append(f"door {letter.upper()} is open")
        else:
            since = key_since.get(letter, (a, 0))[1]
            opened_by[letter] = (a, t)
            parts.append(f"opens door {letter.upper()} with its key {letter}, picked up at t={since}")
    for bit, letter in sorted(letters.items()):
        if m2 & bit and not m & bit:
            key_since[letter] = (a, t)
            parts.append(f"picks up key {letter}")
        if k2 & bit and not k & bit and letter != told:
            learnt[(a, letter)] = f"read at t={t}"
            parts.append(f"reads code {letter} on the terminal")
    if not parts:
        parts.append(("waits, done" if done else "waits") if action == "wait" else "floor")
    return "; ".join(parts)


def explain_unsolvable(world: World, model, n: int, codes: set[str]) -> str:
    """Why no joint plan exists, from every joint state the search derived."""
    goals = agent_goals(model, n)
    cells = {a: set() for a in range(1, n + 1)}
    knows = {a: 0 for a in range(1, n + 1)}
    for args in model.facts("js"):
        for a in range(1, n + 1):
            cells[a].add((args[4 * a - 4], args[4 * a - 3]))
            knows[a] |= args[4 * a - 1]
    stuck = [a for a in range(1, n + 1) if not cells[a] & goals[a]]
    if not stuck:
        return (f"no joint plan: each agent reaches a goal in some joint state ({len(model.facts('js'))} derived), "
                "but never all at once")
    bits = world.key_bits()
    parts = []
    for a in stuck:
        if not goals[a]:
            parts.append(f"agent {a} has no goal (no G in the map, no goal_of({a}, X, Y))")
            continue
        border = sorted({(letter, cell) for cell, letter in world.doors.items() if cell not in cells[a]
                         and any((cell[0] + dx, cell[1] + dy) in cells[a] for dx, dy in MOVES.values())})
        why = []
        for letter, (x, y) in border:
            if letter in codes:
                why.append(f"code door {letter.upper()} at ({x},{y}) borders them"
                           + ("" if knows[a] & bits[letter] else f" and agent {a} never knows code {letter}"))
            else:
                why.append(f"door {letter.upper()} at ({x},{y}) borders them")
        parts.append(f"agent {a} never reaches {'its goal' if len(goals[a]) == 1 else 'a goal'} "
                     f"(it reaches {len(cells[a])} cells" + (": " + ", ".join(why) if why else "") + ")")
    return "no joint plan: " + "; ".join(parts)


def describe(result: TeamPlan) -> str:
    """The joint plan as a person reads it: the map, one timeline per agent, the totals."""
    from crl.grid import render_text

    if not result.solvable:
        return render_text(result.world) + "\n" + result.explanation + "\n"
    lines = [render_text(result.world), ""]
    for a, steps in result.timelines.items():
        lines.append(f"agent {a} (cost {result.costs[a]}):")
        lines += [f"  {step}" for step in steps]
    replay = result.replay
    lines += ["", f"makespan {result.makespan}, sum of costs {result.sum_of_costs}; replayed in the team simulator: "
              f"{len(replay.collisions)} collisions, {len(replay.invalid)} invalid actions, "
              f"{'all agents end on their goals' if replay.at_goals else 'NOT all agents end on their goals'}; "
              + (f"proof: {result.proof.steps} steps" if result.proof is not None else
                 f"one proof per agent: {sum(p.steps for p in result.proofs.values())} steps in all")]
    return "\n".join(lines) + "\n"


def to_json(result: TeamPlan) -> dict:
    data: dict = {"solvable": result.solvable, "agents": len(result.world.agents), "planner": result.planner}
    if not result.solvable:
        data["explanation"] = result.explanation
        if result.certificate is not None:
            data["certificate"] = result.certificate
        return data
    data |= {"makespan": result.makespan, "sum_of_costs": result.sum_of_costs,
             "costs": {str(a): c for a, c in result.costs.items()},
             "timelines": {str(a): [{"time": s.time, "action": s.action, "to": list(s.to), "reason": s.reason,
                                     "proof_node": s.node} for s in steps] for a, steps in result.timelines.items()},
             "collisions": len(result.replay.collisions), "invalid_actions": len(result.replay.invalid),
             **({"proof": result.proof.to_json()} if result.proof is not None else
                {"proofs": {str(a): p.to_json() for a, p in result.proofs.items()}})}
    return data
