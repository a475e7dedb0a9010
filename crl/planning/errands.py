"""Errands: the scalable planners make one agent detour for another (docs/agents.md, Errands).

Owns: `errand_facts(errands)`, the facts that give one agent's timed search its errands;
`diagnose(...)`, what an agent that finds no way lacks and which agents can supply it; and
`plan_errands(...)`, prioritised planning with errands.

When an agent finds no way to its goal, even with what the others' plans give it, a relaxed
search of that agent alone (no other agent on the map, every door passable and every code
known, each at a price: it pays first for the fewest such assumptions, then for the steps)
tells which door bits and code bits its way needs. For each, a helper is picked, the one whose
own way (from its start, through the errand, to its goal, in the same relaxed search) is the
shortest, and given an errand, a fact of its timed search (crl/grid/timed.crl):

- a door: `errand(X, Y, 0, D, 0, E)`, stay a step on the door's cell (X, Y) holding its key D:
  entering it opened the door for everyone;
- a code: `errand(X, Y, T0, 0, C, E)`, stay a step ending at some T2 >= T0 on a cell (X, Y) next
  to a cell the receiver can reach alone without C, knowing C; T0 is one past the earliest time
  the receiver can be there. The helper can then tell the code to an
  agent on that cell (`hear`, as for any stay of an agent that knows a code).

E is a bit above every key and code bit, set in the helper's code mask by the errand, and the
helper's `timed_goal` needs `errands_required(R)`, every errand bit: its proof is one proof from
its true start through its errands to its goal. The helpers are planned before the agents they
help, so those agents' searches see the door opened (`open_mask`) and the tell (`hear`) as they
see any other agent's. Errand facts only constrain the helper: the others' proofs rest on what
its proof does, as before (`reservations_match`, the team checker).

Does not own: the timed rules (crl/grid/timed.crl), one order's planning (crl/planning/prioritised.py).
"""

from __future__ import annotations

import heapq
import itertools

from crl.grid import MOVES, World

Cell = tuple[int, int]
Errand = tuple[int, int, int, int, int, int]
"""(x, y, t0, keys held, codes known, errand bit), the arguments of an `errand` fact."""


def errand_facts(errands: list[Errand] | tuple = ()) -> dict[str, set]:
    """The facts of one agent's search for its errands: `errand` rows and `errands_required(R)` (0 for none)."""
    required = 0
    for errand in errands:
        required |= errand[5]
    return {"errand": set(errands), "errands_required": {(required,)}}


class Relaxed:
    """One world's map as the timed rules see it (the moves `step_to` derives, hooks included), for relaxed
    searches of one agent alone."""

    def __init__(self, world: World, model, codes: set[str]):
        self.world = world
        self.moves: dict[Cell, list[Cell]] = {}
        for x, y, x2, y2, _ in sorted(model.facts("step_to")):
            if (x, y) != (x2, y2):
                self.moves.setdefault((x, y), []).append((x2, y2))
        bits = world.key_bits()
        self.bits = bits
        self.letters = {bit: letter for letter, bit in bits.items()}
        self.codes = {bits[c] for c in codes if c in bits}
        self.doors = {cell: bits[letter] for cell, letter in world.doors.items()}
        self.keys = {cell: bits[letter] for cell, letter in world.keys.items()}
        self.goals: dict[int, set[Cell]] = {}
        for a, x, y in model.facts("agent_goal"):
            self.goals.setdefault(a, set()).add((x, y))

    def is_code(self, bit: int) -> bool:
        return bit in self.codes

    def successors(self, state: tuple, claimed: int, opened: int, errands: list[Errand], assume: bool,
                   forbid: int) -> list[tuple]:
        """The states one step (or one errand run, its one-step stay not counted) after `state`."""
        cell, m, k, e, a = state
        follow = []
        for x, y, _, km, kc, bit in errands:
            if (x, y) == cell and not e & bit and m & km == km and (assume or not kc & ~k) and not kc & ~k & forbid:
                follow.append((cell, m, k | kc, e | bit, a | (kc & ~k)))
        for cell2 in self.moves.get(cell, ()):
            m2, k2, a2 = m, k, a
            bit = self.doors.get(cell2)
            if bit is not None and not (k if bit in self.codes else m | opened) & bit:
                if not assume or bit & forbid:
                    continue
                a2 |= bit
                k2, m2 = (k2 | bit, m2) if bit in self.codes else (k2, m2 | bit)
            bit = self.keys.get(cell2)
            if bit is not None:
                if bit in self.codes:
                    k2 |= bit
                elif not claimed & bit:
                    m2 |= bit
            follow.append((cell2, m2, k2, e, a2))
        return follow

    def reach(self, start: tuple, claimed: int, opened: int, errands: list[Errand]) -> dict[Cell, int]:
        """Each cell the agent can reach from `start` alone, assuming nothing, and the earliest time."""
        when: dict[Cell, int] = {}
        seen, frontier, t = {start}, [start], 0
        while frontier:
            nxt = []
            for state in frontier:
                when.setdefault(state[0], t)
                for step in self.successors(state, claimed, opened, errands, False, 0):
                    if step not in seen:
                        seen.add(step)
                        nxt.append(step)
            frontier, t = nxt, t + 1
        return when

    def search(self, start: tuple, stop, claimed: int, opened: int, errands: list[Errand], assume: bool,
               forbid: int = 0):
        """The cheapest way from `start` = (cell, keys, codes, errand bits, assumed bits) to a state where
        `stop(cell, keys, codes, errands done, assumed)` holds: fewest assumed bits first (with `assume`;
        else none; never those of `forbid`), then fewest steps. Returns its states, or None."""
        tie = itertools.count()
        queue = [(0, 0, next(tie), start)]
        parent: dict[tuple, tuple | None] = {start: None}
        best = {start: (0, 0)}
        while queue:
            n, t, _, state = heapq.heappop(queue)
            if best[state] != (n, t):
                continue
            cell, m, k, e, a = state
            if stop(cell, m, k, e, a):
                path = [state]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return path[::-1]
            follow = self.successors(state, claimed, opened, errands, assume, forbid)
            for nxt in follow:
                cost = (bin(nxt[4]).count("1"), t + 1)
                if nxt not in best or cost < best[nxt]:
                    best[nxt], parent[nxt] = cost, state
                    heapq.heappush(queue, (*cost, next(tie), nxt))
        return None


def _required(errands: list[Errand]) -> int:
    return errand_facts(errands)["errands_required"].pop()[0]


def _to_goal(relaxed: Relaxed, agent: int, errands: list[Errand]):
    goals, need = relaxed.goals.get(agent, set()), _required(errands)
    return lambda cell, m, k, e, a: cell in goals and e & need == need


def diagnose(relaxed: Relaxed, agent: int, starts: dict[int, Cell], claims: dict[int, int], opened: int,
             errands: dict[int, list[Errand]], free_bit: int,
             supplied: set = frozenset()) -> dict[int, list[Errand]] | None:
    """The errands that let `agent` through: for each door or code bit its cheapest relaxed way assumes, a
    helper and its errand (bits from `free_bit` up), leaving out the bits some errand `supplied` (a set of
    (agent, bit)) already gives it. None when its way needs nothing more of another agent (it is blocked by
    the others' ways, not by doors or codes), or some bit has no helper.

    `claims[a]`: the keys agent a's plan picks up; `opened`: the doors the plans so far open."""
    claimed = _others_keys(claims, agent)
    mine = errands.get(agent, [])
    start = (starts[agent], 0, 0, 0, 0)
    path = relaxed.search(start, _to_goal(relaxed, agent, mine), claimed, opened, mine, assume=True)
    if path is None or not path[-1][4]:
        return None
    new: dict[int, list[Errand]] = {}
    assumed = path[-1][4]
    bit = 1
    while bit <= assumed:
        if assumed & bit and (agent, bit) not in supplied:
            first = next(i for i, s in enumerate(path) if s[4] & bit)
            found = _helper(relaxed, agent, bit, path[:first], starts, claims, opened, errands, free_bit)
            if found is None:
                return None
            helper, errand = found
            new.setdefault(helper, []).append(errand)
            free_bit <<= 1
        bit <<= 1
    return new or None


def _others_keys(claims: dict[int, int], agent: int) -> int:
    """The mask of the keys the other agents' plans pick up (`claims[a]`: agent a's)."""
    mask = 0
    for other, keys in claims.items():
        if other != agent:
            mask |= keys
    return mask


def _helper(relaxed: Relaxed, agent: int, bit: int, before: list, starts: dict[int, Cell], claims: dict[int, int],
            opened: int, errands: dict[int, list[Errand]], errand_bit: int) -> tuple[int, Errand] | None:
    """The helper whose relaxed way through an errand supplying `bit` to `agent` (whose way before needing it
    is `before`) and on to its own goal is cheapest (fewest assumptions, then steps), and the errand."""
    best = None
    near: dict[Cell, int] = {}  # for a code: a cell next to where the receiver can be -> the earliest time
    if relaxed.is_code(bit):
        for there, t in relaxed.reach(before[0], _others_keys(claims, agent), opened, errands.get(agent, [])).items():
            for dx, dy in MOVES.values():
                cell = (there[0] + dx, there[1] + dy)
                if relaxed.world.is_cell(cell) and cell in relaxed.moves:
                    near[cell] = min(near.get(cell, t), t)
    for helper in sorted(starts):
        if helper == agent:
            continue
        claimed = _others_keys(claims, helper)
        mine = errands.get(helper, [])
        start = (starts[helper], 0, 0, 0, 0)
        if not relaxed.is_code(bit):
            if claimed & bit:
                continue  # another agent holds the door's key
            door = next(cell for cell, b in relaxed.doors.items() if b == bit)
            errand = (*door, 0, bit, 0, errand_bit)
            path = relaxed.search(start, _to_goal(relaxed, helper, mine + [errand]), claimed, opened,
                                  mine + [errand], assume=True, forbid=bit)
        else:  # the nearest cell next to the receiver's way, knowing the code (or assuming it); then its goal
            anywhere = [(*cell, 0, 0, bit, errand_bit) for cell in near]
            there = relaxed.search(start, lambda c, m, k, e, a: e & errand_bit, claimed, opened, mine + anywhere,
                                   assume=True)
            if there is None:
                continue
            cell = there[-1][0]
            errand = (*cell, max(near[cell] + 1, len(there) - 1), 0, bit, errand_bit)
            rest = relaxed.search(there[-1], _to_goal(relaxed, helper, mine + [errand]), claimed, opened,
                                  mine + [errand], assume=True)
            path = None if rest is None else there + rest[1:]
        if path is None:
            continue
        cost = (bin(path[-1][4]).count("1"), len(path) - 1)
        if best is None or cost < best[0]:
            best = (cost, helper, errand)
    return None if best is None else (best[1], best[2])


def describe(relaxed: Relaxed, errand: Errand, receiver: int) -> str:
    """An errand in words."""
    x, y, t0, keys, codes, _ = errand
    if keys:
        letter = relaxed.letters[keys]
        return f"opens door {letter.upper()} for agent {receiver} (stands on ({x},{y}) holding key {letter})"
    return (f"tells agent {receiver} code {relaxed.letters[codes]} (stays a step on ({x},{y}) knowing it, "
            f"ending at t>={t0})")


def plan_errands(program, world: World, timed, order: list[int], rounds: int | None = None):
    """Prioritised planning with errands: from `order`, each time an agent finds no way, the errands that
    `diagnose` gives its helpers are added and the helpers planned before it; when it lacks nothing a
    helper could give, it goes first among the agents it does not depend on (if no agent has errands yet,
    errands cannot help: it stops). Up to `rounds` tries (default: the team plus two). The result is a
    `TeamPlan` (solvable or not) with `errands`."""
    from crl.planning.agents import codes_of
    from crl.planning.prioritised import _plan_in_order

    agents = sorted(world.agents)
    rounds = rounds if rounds is not None else len(agents) + 2
    codes = codes_of(program)
    errands: dict[int, list[Errand]] = {}
    helps: dict[int, set[int]] = {}  # receiver -> its helpers, planned before it
    for_whom: dict[int, int] = {}  # errand bit -> the agent it is for
    supplied: set[tuple[int, int]] = set()  # (agent, door or code bit) an errand gives it
    words: list[str] = []
    free_bit = _first_free_bit(world)
    tried: set = set()
    states = 0
    relaxed = None
    result = None
    for _ in range(rounds):
        tried.add((tuple(order), sum(len(e) for e in errands.values())))
        seen: dict = {}
        result, failed = _plan_in_order(program, world, timed, order, errands, seen)
        states += result.states
        if result.solvable or failed is None:
            break
        if relaxed is None:
            relaxed = Relaxed(world, seen["model"], codes)
        claims, opened = {}, 0
        for a, (cells, masks, _, _) in seen["reads"].items():
            claims[a] = masks[-1]
            for t, cell in enumerate(cells):
                if cell in relaxed.doors and masks[t] & relaxed.doors[cell]:
                    opened |= relaxed.doors[cell]
        new = diagnose(relaxed, failed, dict(world.agents), claims, opened, errands, free_bit, supplied)
        if new:
            for helper, more in sorted(new.items()):
                errands.setdefault(helper, []).extend(more)
                helps.setdefault(failed, set()).add(helper)
                free_bit = max(free_bit, max(e[5] for e in more) << 1)
                words += [f"agent {helper} {describe(relaxed, e, failed)}" for e in more]
                for_whom.update((e[5], failed) for e in more)
                supplied.update((failed, e[3] | e[4]) for e in more)
            prefer = order
        elif not errands:
            break  # it lacks nothing a helper could give: the orders tried before are all errands could do
        else:
            prefer = [failed] + [a for a in order if a != failed]
        order = _helpers_first(prefer, helps)
        if (tuple(order), sum(len(e) for e in errands.values())) in tried:
            break
    result.states = states
    result.errands = {a: list(e) for a, e in sorted(errands.items())}
    if words:
        result.explanation = ("errands: " + "; ".join(words) + ". " + result.explanation) if result.solvable \
            else result.explanation + " (with errands: " + "; ".join(words) + ")"
    if result.solvable:
        result.order = order
        tell_errands(result, relaxed, errands, for_whom)
    return result


def _first_free_bit(world: World) -> int:
    """The lowest bit above every key and code bit of the world."""
    return 1 << len(world.key_bits())


def _helpers_first(prefer: list[int], helps: dict[int, set[int]]) -> list[int]:
    """`prefer`, each agent moved after the helpers it waits for (where they do not wait for it in turn)."""
    order: list[int] = []
    while len(order) < len(prefer):
        ready = [a for a in prefer if a not in order and helps.get(a, set()) <= set(order)]
        order.append(ready[0] if ready else next(a for a in prefer if a not in order))
    return order


def tell_errands(result, relaxed: Relaxed, errands: dict[int, list[Errand]], for_whom: dict[int, int]) -> None:
    """Name each helper's errand in the reason of the step that runs it (its code mask gains the bit)."""
    import dataclasses

    for helper, mine in errands.items():
        proof = result.proofs[helper]
        steps = result.timelines[helper]
        for n, step in enumerate(steps):
            if step.node >= len(proof.nodes) or proof.nodes[step.node].pred != "at_t" \
                    or proof.nodes[step.node].args[0] != step.time:
                continue
            now = proof.nodes[step.node].args[4]
            before = [p for p in proof.nodes[step.node].premises if proof.nodes[p].pred == "at_t"]
            gained = now & ~proof.nodes[before[0]].args[4] if before else 0
            for errand in mine:
                if gained & errand[5]:
                    said = f"errand: {describe(relaxed, errand, for_whom.get(errand[5], 0))}"
                    steps[n] = dataclasses.replace(step, reason=said if step.action == "wait"
                                                   else f"{step.reason}; {said}")
