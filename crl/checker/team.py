"""A team plan's bundle (`"kind": "team"`): one proof per agent, and whether the proofs fit together.

Owns the meaning of a team bundle (docs/proof-format.md, Team plans). Each proof is checked alone by the kernel;
then the agent's timeline is read off its own checked nodes: the chain of `at_t(T, X, Y, M, K)` premises from the
goal `timed_goal(...)` back to time 0. The team is accepted when

  * every proof is valid, all embed one program (one digest), names a distinct agent (`me(A)`), and the world
    facts they share agree (an axiom of one is in the other's extension of its predicate, and two extensions of
    one world predicate are equal), and, when the caller gives the world's agents, there is one proof per agent,
  * each timeline moves at most one cell, up, down, left or right, per time step,
  * no two agents, a finished agent staying on its last cell, are on one cell at one time, or swap in one step,
    no key bit is picked up by two agents, and no agent stands on a key's cell before the agent that picks the
    key up does (under the world's rules the first to stand there takes it),
  * each reservation a proof assumed is what the others' timelines do: its `busy` and `crossing` extensions
    hold every cell and move of the others (so each `not busy`, `not crossing` is true of them), each `settle`
    it used is after the others' last visit, each `open_mask` bit a door another agent opened earlier, each
    `hear` a sender that stays next to it in that step, knows the bit, and tells nobody else then.

Each check either holds or raises `Reject`; the work is linear in the proofs times the agents and the horizon.
"""

from __future__ import annotations

from crl.checker.kernel import Result, check_proof
from crl.checker.schema import AxiomNode, ProofFormatError, read
from crl.checker.terms import Reject, render_fact

RESERVED = ("me", "horizon", "busy", "crossing", "open_mask", "claimed_mask", "settle", "hear", "errand",
            "errands_required")
"""The predicates a proof of a team is given of the other agents, or of its own errands (which only constrain
its own goal, so nothing here relies on them); every other axiom is a fact of the world."""


class _Timeline:
    """One agent's plan as its checked proof states it: its agent, horizon, and at_t states by time."""

    def __init__(self, index: int, proof):
        self.index = index
        used = [node.fact for node in proof.nodes if isinstance(node, AxiomNode)]
        self.used = {pred: [f.args for f in used if f.pred == pred] for pred in RESERVED}
        for pred, arity in (("me", 1), ("settle", 3), ("open_mask", 2), ("claimed_mask", 1), ("hear", 5)):
            if any(len(args) != arity or not all(type(a) is int for a in args) for args in self.used[pred]):
                raise Reject(f"proof {index}: a {pred} fact it uses is not {arity} integers")
        me = set(self.used["me"])
        if len(me) != 1 or len(next(iter(me))) != 1:
            raise Reject(f"proof {index}: it names {len(me)} agents with me(A), not one")
        self.agent = next(iter(me))[0]
        horizons = [f.args for f in proof.axioms if f.pred == "horizon"]
        if len(horizons) > 1 or any(len(h) != 1 or type(h[0]) is not int for h in horizons):
            raise Reject(f"proof {index}: it has {len(horizons)} horizons, not at most one")
        chain = _chain(proof, index)
        self.states = [node.fact.args for node in chain]
        self.horizon = horizons[0][0] if horizons else len(chain) - 1
        self.cells = [(s[1], s[2]) for s in self.states]
        self.extensions = proof.extensions
        self.gained = {}  # key bit -> the time it is picked up
        self.opened = {}  # door bit -> the first time the agent stands on its door holding its key
        for t in range(1, len(chain)):
            (x, y), (x2, y2) = self.cells[t - 1], self.cells[t]
            if abs(x - x2) + abs(y - y2) > 1:
                raise Reject(f"proof {index}: agent {self.agent} jumps from ({x}, {y}) to ({x2}, {y2}) in step {t}")
            for bit in _bits(self.states[t][3] & ~self.states[t - 1][3]):
                self.gained.setdefault(bit, t)
            for p in chain[t].premises:
                fact = proof.nodes[p].fact
                if fact.pred == "enter" and len(fact.args) >= 3 and type(fact.args[2]) is int:
                    for bit in _bits(fact.args[2] & self.states[t][3]):
                        self.opened.setdefault(bit, t)

    def at(self, t: int) -> tuple:
        """The agent's cell at time t; after its goal it stays on it."""
        return self.cells[min(t, len(self.cells) - 1)]

    def knows(self, t: int) -> int:
        return self.states[min(t, len(self.states) - 1)][4]

    @property
    def end(self) -> int:
        return len(self.cells) - 1


def _chain(proof, index: int) -> list:
    """The at_t nodes from time 0 to the goal's: from the goal node, each state's one at_t premise."""
    goal = next(node for node in proof.nodes if node.fact == proof.goal)
    if goal.fact.pred != "timed_goal" or isinstance(goal, AxiomNode) or len(goal.fact.args) != 5:
        raise Reject(f"proof {index}: its goal {render_fact(goal.fact)} is not a derived timed_goal/5")
    chain, node = [], goal
    while not chain or chain[-1].fact.args[0] != 0:
        before = [proof.nodes[p] for p in getattr(node, "premises", ()) if proof.nodes[p].fact.pred == "at_t"]
        if len(before) != 1:
            raise Reject(f"proof {index}: {render_fact(node.fact)} rests on {len(before)} at_t states, not one")
        args = before[0].fact.args
        want = goal.fact.args[0] if not chain else chain[-1].fact.args[0] - 1
        if len(args) != 5 or not all(type(a) is int for a in args) or args[0] != want \
                or (not chain and args[1:] != goal.fact.args[1:]):
            raise Reject(f"proof {index}: {render_fact(before[0].fact)} is not the state at time {want} "
                         f"{render_fact(node.fact)} rests on")
        node = before[0]
        chain.append(node)
    if isinstance(node, AxiomNode) or any(proof.nodes[p].fact.pred == "at_t" for p in node.premises):
        raise Reject(f"proof {index}: the state at time 0, {render_fact(node.fact)}, is an axiom or rests on "
                     "an earlier state, not derived from the agent's start")
    return chain[::-1]


def _bits(mask: int) -> list:
    out, bit = [], 1
    while 0 < bit <= mask:
        if mask & bit:
            out.append(bit)
        bit <<= 1
    return out


def check_team(proofs: list, order=None, agents=None) -> Result:
    """The team verdict on a team bundle's proofs (dicts, as `schema.bundle_proofs` returns them). With `order`
    (prioritised planning: a list of the agents), each agent was planned around those before it; without, around
    all the others (conflict-based search). With `agents` (a list of integers: the agents of the world the bundle
    claims to plan, as the caller read them), the proofs must be of exactly those agents."""
    read_proofs, results = [], []
    for i, data in enumerate(proofs):
        try:
            read_proofs.append(read(data))
        except ProofFormatError as err:
            raise ProofFormatError(f"proofs[{i}]: {err}") from None
        results.append(check_proof(read_proofs[-1]))
    steps, axioms = sum(r.steps for r in results), sum(r.axioms for r in results)

    def result(valid: bool, message: str) -> Result:
        return Result(valid, message, steps, axioms, all(r.constructive for r in results), results[0].digest)

    bad = [i for i, r in enumerate(results, 1) if not r.valid]
    if bad:
        return result(False, f"invalid: team: proof {bad[0]} does not check")
    try:
        if len({r.digest for r in results}) != 1:
            raise Reject("the proofs embed different programs")
        team = [_Timeline(i, proof) for i, proof in enumerate(read_proofs, 1)]
        _world(read_proofs)
        _meet(team)
        _cover(team, agents)
        _tells(team)
        rank = _order(order, team)
        for timeline in team:
            others = [other for other in team if other is not timeline]
            _reservations(timeline, others, others if rank is None else
                          [o for o in others if rank[o.agent] < rank[timeline.agent]])
    except Reject as err:
        return result(False, f"invalid: team: {err}")
    return result(True, f"valid: team of {len(team)} agents: each proof checks, no two meet or swap in "
                        f"{max(t.end for t in team)} steps, each reservation is what the others do")


def _order(order, team: list) -> dict | None:
    """Each agent's place in `order`; None without an order."""
    agents = sorted(t.agent for t in team)
    if order is None:
        return None
    if not isinstance(order, list) or not all(type(a) is int for a in order) or sorted(order) != agents:
        raise Reject(f"the order {order!r} does not name each agent of the proofs once")
    return {a: i for i, a in enumerate(order)}


def _world(proofs: list) -> None:
    """The world facts the proofs state agree: an axiom of one is in another's extension of its predicate, and two
    extensions of one predicate that is not a reservation are equal."""
    for i, proof in enumerate(proofs, 1):
        for j, other in enumerate(proofs, 1):
            for pred, rows in proof.extensions.items():
                theirs = other.extensions.get(pred)
                if pred not in RESERVED and theirs is not None and theirs != rows:
                    raise Reject(f"proofs {i} and {j} give different extensions of the world's {pred}")
            for fact in proof.axioms:
                rows = other.extensions.get(fact.pred)
                if fact.pred not in RESERVED and rows is not None and fact.args not in rows:
                    raise Reject(f"proof {i} has the world fact {render_fact(fact)}, which proof {j} does not")


def _cover(team: list, agents) -> None:
    """With the world's agents given, the proofs are of exactly those agents."""
    if agents is None:
        return
    if not isinstance(agents, list) or not all(type(a) is int for a in agents):
        raise ProofFormatError(f"the agents of the world are a list of integers, got {agents!r}")
    have = sorted(t.agent for t in team)
    if have != sorted(agents):
        missing = sorted(set(agents) - set(have))
        raise Reject(f"the world has agents {', '.join(map(str, sorted(agents)))}, the bundle proofs of agents "
                     f"{', '.join(map(str, have))}" + (f": agent {missing[0]} has no proof" if missing else ""))


def _meet(team: list) -> None:
    """No two agents on one cell at one time, nor swapping in one step; no key picked up twice."""
    agents = [t.agent for t in team]
    if len(set(agents)) != len(agents):
        raise Reject(f"two proofs are of one agent: {sorted(agents)}")
    last = max(t.end for t in team)
    for k, a in enumerate(team):
        for b in team[k + 1:]:
            for t in range(last + 1):
                if a.at(t) == b.at(t):
                    raise Reject(f"agents {a.agent} and {b.agent} are both on {a.at(t)} at time {t}")
                if t and a.at(t) != a.at(t - 1) and a.at(t) == b.at(t - 1) and b.at(t) == a.at(t - 1):
                    raise Reject(f"agents {a.agent} and {b.agent} swap {a.at(t - 1)} and {a.at(t)} in step {t}")
            for bit in a.gained.keys() & b.gained.keys():
                raise Reject(f"agents {a.agent} and {b.agent} both pick up the key of bit {bit}")
            for picker, walker in ((a, b), (b, a)):  # a key on the floor is the first visitor's
                for bit, when in picker.gained.items():
                    early = [t for t in range(when) if walker.at(t) == picker.at(when)]
                    if early:
                        raise Reject(f"agent {walker.agent} stands on {picker.at(when)} at time {early[0]}, where the "
                                     f"key of bit {bit} lies until agent {picker.agent} picks it up at time {when}")


def _reservations(me: _Timeline, others: list, before: list) -> None:
    """Each reservation `me`'s proof assumed is true of the others' timelines; `settle`, which speaks of the agents
    planned before `me`, of those in `before`."""
    who = f"agent {me.agent} (proof {me.index})"
    for pred in ("busy", "crossing"):
        given = me.extensions.get(pred)
        if given is None:
            if me.end > 0:
                raise Reject(f"{who} steps, but its proof gives no extension of {pred}")
            continue
        wrong = [row for row in given if not _true(pred, row, others, me.horizon)]
        if wrong:
            raise Reject(f"{who} assumes {pred}{min(wrong, key=repr)}, which no other agent's timeline has")
        if len(before) == len(others):  # planned around all the others: it was given all they do
            for o in others:
                last = max(me.horizon, o.end)
                if pred == "busy" and last > len(given):  # more times than rows: some are left out
                    raise Reject(f"{who} was planned around every other agent, but its proof's {pred} leaves out "
                                 f"times up to its horizon {me.horizon}")
                rows = [(t, *o.at(t)) for t in range(last + 1)] if pred == "busy" else \
                    [(t, *o.at(t - 1), *o.at(t)) for t in range(1, o.end + 1) if o.at(t) != o.at(t - 1)]
                if pred == "busy":
                    rows += [(t, *o.at(when)) for when in o.gained.values() for t in range(when)]
                left_out = [row for row in rows if row not in given]
                if left_out:
                    raise Reject(f"{who} was planned around every other agent, but its proof leaves out "
                                 f"{pred}{left_out[0]}")
    for x, y, when in me.used["settle"]:
        for o in before:
            late = [t for t in range(when, max(o.end, when) + 1) if o.at(t) == (x, y)]
            late += [t for t in o.gained.values() if o.at(t) == (x, y) and t > when]
            if late:
                raise Reject(f"{who} assumes settle({x}, {y}, {when}), but agent {o.agent} is there at time {late[0]}")
    for t, mask in me.used["open_mask"]:
        for bit in _bits(mask):
            if not any(o.opened.get(bit, t) < t for o in others):
                raise Reject(f"{who} assumes open_mask({t}, {mask}), but no other agent opens the door of bit {bit} "
                             f"before time {t}")
    for mask, in me.used["claimed_mask"]:
        for bit in _bits(mask):
            if not any(bit in o.gained for o in others):
                raise Reject(f"{who} assumes claimed_mask({mask}), but no other agent picks up the key of bit {bit}")
    for t, x, y, bit, sender in me.used["hear"]:
        o = next((o for o in others if o.agent == sender), None)
        if o is None or t < 1 or abs(o.at(t - 1)[0] - x) + abs(o.at(t - 1)[1] - y) != 1 or o.at(t) != o.at(t - 1) \
                or bit <= 0 or bit & (bit - 1) or o.knows(t - 1) & bit != bit:  # one bit, and the sender knows it
            raise Reject(f"{who} assumes hear({t}, {x}, {y}, {bit}, {sender}), but agent {sender} does not stay "
                         f"next to ({x}, {y}) in step {t} knowing code bit {bit}")


def _true(pred: str, row: tuple, others: list, horizon: int) -> bool:
    """Whether a busy row (t, x, y) or crossing row (t, x, y, x2, y2) is what some other agent does."""
    if len(row) != (3 if pred == "busy" else 5) or not all(type(v) is int for v in row) or row[0] < 0:
        return False
    t, cell = row[0], row[1:3]
    if pred == "crossing":
        return t >= 1 and any(t <= o.end and o.at(t - 1) == cell and o.at(t) == row[3:] != cell for o in others)
    return any(t <= max(horizon, o.end) and o.at(t) == cell
               or any(t < when and o.at(when) == cell for when in o.gained.values()) for o in others)


def _tells(team: list) -> None:
    """A sender tells one agent in one step."""
    told = {}
    for me in team:
        for t, _x, _y, _bit, sender in set(me.used["hear"]):
            if told.setdefault((sender, t), me.agent) != me.agent:
                raise Reject(f"agent {sender} tells agents {told[(sender, t)]} and {me.agent} in one step {t}")
