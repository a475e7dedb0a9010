"""Learning by safe trial: episodes in a world with hidden dynamics, every learned fact resting on an observation.

Owns: `learn(hidden, ...) -> Learning`. The agent's knowledge is a crl program, the fixed rules
of crl/grid/learning.crl over facts given as data: what the agent sees of the map, where it
stands, and the observations it has made (`observed_cell`, `observed_door`, `observed_heat`,
each with the episode and the step). Planning is the engine's: semi-naive evaluation stopped
at the first `plan_goal`, whose recorded derivation is a shortest plan, read off the proof.

The loop. In each episode the agent plans with what it knows, optimistic about transitions it
has not tried (an unknown cell may be floor, an untried key may open a door) but never into a
cell any outcome of which may be fatal: a risky cell is planned through only once an
observation proves it safe. It executes the plan up to its first try, observes the outcome,
records it (an input fact), and plans again. With no plan to the goal, it walks to a cell where
it can feel whether an unresolved risky cell borders lava (`probe`). A successful try adds the
observation that a general rule reads (`opens(M, D) :- observed_door(E, T, D, M, open).`), so
every learned fact's proof node has the observation among its premises; a failed try adds
only the record that it was tried, which the optimistic rules read so as never to try it again.
The run ends when a plan from the start needs no try (the shortest plan under every world
consistent with what was observed is then known), when nothing is left to try, or when the
environment contradicts an earlier observation (reported; the contradicting observation is
not admitted).

Does not own: the truth or the environment (crl/grid/hidden.py), the rules (learning.crl).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from importlib import resources

from crl.engine import evaluate
from crl.engine.maintain import Maintained
from crl.errors import Source, WorldError
from crl.grid import MOVES
from crl.grid.hidden import Environment, HiddenWorld
from crl.program import Program, build
from crl.proof import Proof, extract
from crl.syntax.nodes import format_fact
from crl.syntax.parse import parse_text

Cell = tuple[int, int]
LEARNING_NAME = "crl/grid/learning.crl"
_DIRECTIONS = {delta: move for move, delta in MOVES.items()}


@dataclass(frozen=True)
class Observation:
    """What the agent observed at `step` of `episode`: an input fact of its knowledge."""

    episode: int
    step: int
    kind: str          # cell, door, heat or exit
    subject: tuple     # (x, y) for a cell or heat, (door, mask) for a door, (x, y, move) for an exit
    outcome: str       # floor/wall, open/shut, warm/cool, open/shut

    @property
    def pred(self) -> str:
        return f"observed_{self.kind}"

    @property
    def args(self) -> tuple:
        return (self.episode, self.step, *self.subject, self.outcome)

    def to_json(self) -> dict:
        return {"episode": self.episode, "step": self.step, "fact": {"pred": self.pred, "args": list(self.args)}}


@dataclass(frozen=True)
class Try:
    """A transition attempted without knowing its outcome, and what happened."""

    episode: int
    step: int
    what: str
    outcome: str
    success: bool


@dataclass
class Learning:
    """The outcome of a run: the tries, the observations, what was learned, and the final plan."""

    hidden: HiddenWorld
    tries: list[Try] = field(default_factory=list)
    observations: list[Observation] = field(default_factory=list)
    episodes: int = 0
    moves: int = 0
    fatal: int = 0
    moves_to_first_success: int | None = None
    moves_to_optimal: int | None = None
    successes: int = 0
    final_proof: Proof | None = None
    final_moves: list[str] = field(default_factory=list)
    ended: str = ""
    inconsistency: dict | None = None
    seconds: float = 0.0
    key_bits: dict[str, int] = field(default_factory=dict)
    fatal_episodes: list[int] = field(default_factory=list)  # the episode of each fatal action

    @property
    def failed_tries(self) -> int:
        return sum(not t.success for t in self.tries)

    def learned(self) -> list[tuple[str, tuple, Observation]]:
        """Each learned fact with the first observation that is a witness of it."""
        out: list[tuple[str, tuple, Observation]] = []
        for obs in self.observations:
            if obs.kind == "cell" and obs.outcome == "floor":
                out.append(("known_floor", obs.subject, obs))
            elif obs.kind == "door" and obs.outcome == "open":
                out.append(("opens", (obs.subject[1], obs.subject[0]), obs))
            elif obs.kind == "exit" and obs.outcome == "open":
                out.append(("exits", obs.subject, obs))
            elif obs.kind == "heat" and obs.outcome == "cool":
                out += [("safe", c, obs) for c in _neighbours(obs.subject) if c in self.hidden.risky]
        first: dict[tuple, tuple[str, tuple, Observation]] = {}
        for item in out:
            first.setdefault(item[:2], item)
        return list(first.values())

    def letters(self, mask: int) -> list[str]:
        return sorted(k for k, b in self.key_bits.items() if mask & b)


@functools.cache
def _rules() -> tuple:
    text = resources.files("crl.grid").joinpath("learning.crl").read_text(encoding="utf-8")
    return parse_text(text, Source(LEARNING_NAME, text)).items


def door_name(cell: Cell) -> str:
    """The symbol naming the door on `cell` in the agent's knowledge: its letter says nothing."""
    return f"door_{cell[0]}_{cell[1]}"


def knowledge_program(hidden: HiddenWorld) -> Program:
    """The agent's knowledge before any observation: the rules and what it sees of the map."""
    world = hidden.world
    program = build(list(_rules()), LEARNING_NAME)
    hidden_cells = hidden.unknown | hidden.risky
    cells = [(x, y) for y in range(world.height) for x in range(world.width)
             if (x, y) not in world.walls and (x, y) not in hidden_cells and (x, y) not in world.doors]
    bits = key_bits(hidden)
    program.add_facts("floor", cells)
    program.add_facts("goal", sorted(world.goals))
    program.add_facts("key", [(k, x, y) for (x, y), k in sorted(world.keys.items())])
    program.add_facts("key_bit", sorted(bits.items()))
    program.add_facts("unknown", sorted(hidden.unknown))
    program.add_facts("risky", sorted(hidden.risky))
    program.add_facts("door", [(door_name(c), *c) for c in sorted(world.doors)])
    program.add_facts("oneway", sorted(hidden.oneway))
    return program


def key_bits(hidden: HiddenWorld) -> dict[str, int]:
    """The bit of each key the map shows (door letters are not keys the agent knows of)."""
    return {k: 1 << i for i, k in enumerate(sorted(set(hidden.world.keys.values())))}


class Knowledge:
    """What the agent knows: the base program and the observations so far; plans with them."""

    def __init__(self, hidden: HiddenWorld, maintained: bool = True):
        self.hidden = hidden
        self.base = knowledge_program(hidden)
        self.maintained = maintained
        self._maintained: Maintained | None = None  # the optimistic goal search, kept up to date
        self._synced = 0                            # observations already given to it
        self._now: tuple | None = None
        self.bits = key_bits(hidden)
        self.observations: list[Observation] = []
        self.floor: set[Cell] = set()            # unknown cells found to be floor
        self.tried_cells: dict[Cell, Observation] = {}
        self.opens: dict[Cell, list[tuple[int, Observation]]] = {}
        self.shut: dict[Cell, int] = {}           # union of the masks tried in vain on each door
        self.heat: dict[Cell, Observation] = {}
        self.safe: set[Cell] = set()              # cells next to a cell felt cool
        self.exits: dict[tuple, Observation] = {}  # (x, y, move) -> the observation of a one-way cell left so
        self.tried_exits: set[tuple] = set()
        self.evaluations = 0

    def mask(self, keys) -> int:
        return sum(self.bits[k] for k in keys if k in self.bits)

    def record(self, obs: Observation) -> None:
        self.observations.append(obs)
        if obs.kind == "cell":
            self.tried_cells[obs.subject] = obs
            if obs.outcome == "floor":
                self.floor.add(obs.subject)
        elif obs.kind == "door":
            door, mask = obs.subject
            cell = _door_cell(door)
            if obs.outcome == "open":
                self.opens.setdefault(cell, []).append((mask, obs))
            else:
                self.shut[cell] = self.shut.get(cell, 0) | mask
        elif obs.kind == "exit":
            self.tried_exits.add(obs.subject)
            if obs.outcome == "open":
                self.exits[obs.subject] = obs
        else:
            self.heat[obs.subject] = obs
            if obs.outcome == "cool":
                self.safe.update(_neighbours(obs.subject))

    def program(self, state: Cell, mask: int, optimistic: bool, daring: bool = False) -> Program:
        changes: dict[str, tuple[set, set]] = {"now": ({(*state, mask)}, set())}
        if optimistic:
            changes["optimistic"] = ({()}, set())
        if daring:
            changes["daring"] = ({()}, set())
        for obs in self.observations:
            changes.setdefault(obs.pred, (set(), set()))[0].add(obs.args)
        return self.base.with_facts(changes)

    def plan(self, pos: Cell, mask: int, *, optimistic: bool = True, goal: str = "plan_goal",
             daring: bool = False) -> Proof | None:
        """The shortest plan from (pos, mask) to a goal (or to a `probe` cell), as a proof, or None.
        `daring`: through untried risky cells too, a bound on what feeling more cells could gain."""
        self.evaluations += 1
        if self.maintained and optimistic and goal == "plan_goal" and not daring:
            model = self._update(pos, mask)
        else:
            model = evaluate(self.program(pos, mask, optimistic, daring), goals=[goal], stop_when=goal)
        found = sorted(model.facts(goal))
        if not found:
            return None
        proofs = [extract(model, goal, args) for args in found]
        return min(proofs, key=lambda proof: (proof.height, proof.goal.args))

    def _update(self, pos: Cell, mask: int):
        """The optimistic search from (pos, mask), repaired from the previous one: a new position and new
        observations are a small change of its input facts."""
        now = (*pos, mask)
        if self._maintained is None:
            self._maintained = Maintained(self.program(pos, mask, True), goals=["plan_goal"], stop_when="plan_goal")
        else:
            add: dict[str, list] = {"now": [now]}
            for obs in self.observations[self._synced:]:
                add.setdefault(obs.pred, []).append(obs.args)
            self._maintained.update(add=add, remove={"now": [self._now]} if self._now != now else {})
        self._now, self._synced = now, len(self.observations)
        return self._maintained.model

    def unknowns(self, mask: int, source: Cell, move: str, target: Cell) -> list[str]:
        """What is unknown about moving from `source` to `target` holding `mask`: "exit" (leaving a one-way
        cell that way), then "cell" or "door" (entering the target); empty when the move is known."""
        out = []
        if source in self.hidden.oneway and (*source, move) not in self.exits:
            out.append("exit")
        if target in self.hidden.unknown or target in self.hidden.risky:
            if target not in self.floor:
                out.append("cell")
        elif target in self.hidden.world.doors and self.expected_door(mask, target) is None:
            out.append("door")
        return out

    def expected_door(self, mask: int, target: Cell) -> Observation | None:
        for n, obs in self.opens.get(target, ()):
            if mask & n == n:
                return obs
        return None

    def expected(self, mask: int, source: Cell, move: str, target: Cell) -> Observation | None:
        """An observation that says the move succeeds (None when only the map says so)."""
        if (*source, move) in self.exits:
            return self.exits[(*source, move)]
        if target in self.floor:
            return self.tried_cells[target]
        return self.expected_door(mask, target)


def _neighbours(cell: Cell) -> list[Cell]:
    return [(cell[0] + dx, cell[1] + dy) for dx, dy in MOVES.values()]


def _door_cell(name: str) -> Cell:
    _, x, y = name.split("_")
    return int(x), int(y)


def path_of(proof: Proof) -> list[tuple[int, int, int]]:
    """The states (x, y, mask) of a plan proof, from where the agent stands to the end."""
    nodes = proof.nodes
    chain = []
    i: int | None = len(nodes) - 1
    while i is not None:
        if nodes[i].pred == "at":
            chain.append(tuple(nodes[i].args))
        i = next((p for p in nodes[i].premises if nodes[p].pred == "at"), None)
    chain.reverse()
    return chain


def moves_of(chain: list[tuple[int, int, int]]) -> list[str]:
    return [_DIRECTIONS[(b[0] - a[0], b[1] - a[1])] for a, b in zip(chain, chain[1:])]


def learn(hidden: HiddenWorld, *, episodes: int = 50, max_moves: int = 20000,
          environment: Environment | None = None, maintained: bool = True) -> Learning:
    """Run episodes of safe trial in `hidden` (or in `environment`, which holds its truth) until the
    shortest plan is known, nothing is left to try, or the environment contradicts itself.
    `maintained`: re-plan the optimistic goal search by repairing the previous one (the new position
    and observations as a change of its input facts, crl/engine/maintain.py) rather than from scratch."""
    started = time.perf_counter()
    env = environment or Environment(hidden)
    knowledge = Knowledge(hidden, maintained)
    result = Learning(hidden, observations=knowledge.observations, key_bits=knowledge.bits)
    run = _Run(env, knowledge, result, max_moves)
    for episode in range(1, episodes + 1):
        result.episodes = episode
        outcome = run.episode(episode)
        if outcome in ("optimal", "stuck", "inconsistent", "budget"):
            result.ended = outcome
            break
    else:
        result.ended = "episodes"
    if result.inconsistency is None:  # a contradicted knowledge base claims no plan
        result.final_proof = knowledge.plan(hidden.world.start, 0, optimistic=False)
    if result.final_proof is not None:
        result.final_moves = moves_of(path_of(result.final_proof))
    result.seconds = time.perf_counter() - started
    return result


class _Run:
    def __init__(self, env: Environment, knowledge: Knowledge, result: Learning, max_moves: int):
        self.env, self.knowledge, self.result, self.max_moves = env, knowledge, result, max_moves

    def episode(self, episode: int) -> str:
        """Play one episode; its outcome: success, optimal (success with no try), stuck, inconsistent, fatal, budget."""
        env, knowledge, result = self.env, self.knowledge, self.result
        state = env.reset()
        step = 0
        moves_before = result.moves
        if self.sense(episode, step, state.pos) is None:
            return "inconsistent"
        tried = False  # whether this episode learned anything: if not, its plan was the shortest
        while True:
            if state.pos in knowledge.hidden.world.goals:  # at the end of a plan: a probe may pass a goal
                result.successes += 1
                if result.moves_to_first_success is None:
                    result.moves_to_first_success = result.moves
                if not tried:
                    result.moves_to_optimal = moves_before
                    return "optimal"
                return "success"
            mask = knowledge.mask(state.keys)
            proof = knowledge.plan(state.pos, mask)
            if proof is None and knowledge.hidden.warmth:
                proof = knowledge.plan(state.pos, mask, goal="probe")
                tried = True
            if proof is None:
                if knowledge.hidden.oneway and (state.pos != knowledge.hidden.world.start or state.keys):
                    return "trapped"  # one-way cells led here; from the start, the next episode may do better
                return "stuck"
            chain = path_of(proof)
            if proof.goal.pred == "plan_goal" and knowledge.hidden.warmth and self.final(chain):
                # The plan needs no try, but a shorter one might go through risky cells not yet felt
                # safe: feel them first, or this plan is the one the run ends with.
                dare = knowledge.plan(state.pos, mask, daring=True)
                probe = knowledge.plan(state.pos, mask, goal="probe") if dare.height < proof.height else None
                if probe is not None:
                    proof, tried = probe, True
                    chain = path_of(proof)
            for (x, y, m), move in zip(chain, moves_of(chain)):
                if result.moves >= self.max_moves:
                    return "budget"
                dx, dy = MOVES[move]
                target = (x + dx, y + dy)
                unknown = knowledge.unknowns(m, (x, y), move, target)
                after, outcome = env.step(state, move)
                step += 1
                result.moves += 1
                if outcome == "fatal":
                    result.fatal += 1
                    result.fatal_episodes.append(episode)
                    return "fatal"
                observed = self.observe(episode, step, (x, y, m), move, target, unknown, outcome)
                if observed is None:
                    return "inconsistent"
                if unknown:
                    tried = True
                    result.tries.append(Try(episode, step, observed, outcome, outcome == "moved"))
                state = after
                if state.pos != target:
                    break  # a failed try: plan again from here
                proved = self.sense(episode, step, state.pos)
                if proved is None:
                    return "inconsistent"
                if unknown or proved:
                    tried = True
                    break  # a successful try, or a risky cell proved safe: plan again with what it taught

    def observe(self, episode: int, step: int, state: tuple, move: str, target: Cell, unknown: list[str],
                outcome: str) -> str | None:
        """Record what the move taught (each unknown it resolved) and describe the try; None (and the
        contradiction reported) when the outcome contradicts what was known, recording nothing."""
        knowledge, (x, y, m) = self.knowledge, state
        # A one-way cell is left, or not, before anything happens at the target.
        left = outcome != "oneway"
        exit_known = (x, y) not in knowledge.hidden.oneway or "exit" not in unknown
        target_unknown = [kind for kind in unknown if kind != "exit"]
        if (exit_known and not left) or (left and not target_unknown and outcome != "moved"):
            self.contradiction(episode, step, f"entering {target}", outcome,
                               knowledge.expected(m, (x, y), move, target))
            return None
        what = []
        if "exit" in unknown:
            knowledge.record(Observation(episode, step, "exit", (x, y, move), "open" if left else "shut"))
            what.append(f"leave the one-way cell ({x},{y}) moving {move}")
        if target_unknown and left:
            success = outcome == "moved"
            if target_unknown == ["cell"]:
                knowledge.record(Observation(episode, step, "cell", target, "floor" if success else "wall"))
            else:
                knowledge.record(Observation(episode, step, "door", (door_name(target), m),
                                             "open" if success else "shut"))
        if target_unknown == ["cell"]:
            kind = "risky" if target in knowledge.hidden.risky else "unknown"
            what.append(f"enter the {kind} cell ({target[0]},{target[1]})")
        elif target_unknown:
            held = ", ".join(self.result.letters(m)) or "no key"
            what.append(f"open the door at ({target[0]},{target[1]}) holding {held}")
        return ", then ".join(what)

    def final(self, chain) -> bool:
        """Whether a plan needs no try."""
        return not any(self.knowledge.unknowns(m, (x, y), move, (x + dx, y + dy))
                       for (x, y, m), move in zip(chain, moves_of(chain)) for dx, dy in [MOVES[move]])

    def sense(self, episode: int, step: int, cell: Cell) -> bool | None:
        """Feel the warmth on `cell` and record it the first time. Whether that proved an untried risky
        cell safe; None on a contradiction."""
        warm = self.env.warm(cell)
        if warm is None:
            return False
        heat = "warm" if warm else "cool"
        earlier = self.knowledge.heat.get(cell)
        if earlier is not None:
            if earlier.outcome != heat:
                self.contradiction(episode, step, f"the warmth on {cell}", heat, earlier)
                return None
            return False
        knowledge = self.knowledge
        proved = not warm and any(
            c in knowledge.hidden.risky and c not in knowledge.tried_cells and c not in knowledge.safe
            for c in _neighbours(cell))
        knowledge.record(Observation(episode, step, "heat", cell, heat))
        return proved

    def contradiction(self, episode: int, step: int, what: str, outcome: str, earlier: Observation | None) -> None:
        self.result.inconsistency = {
            "episode": episode, "step": step, "what": what, "outcome": outcome,
            "earlier": earlier.to_json() if earlier else None,
        }


def hidden_of(program: Program) -> HiddenWorld:
    """The hidden world of a world program: its map is the truth, its legend says what is hidden."""
    from crl.grid import dynamics_path
    from crl.planning.plan import world_of

    world = world_of(program)
    if world.agents:
        raise WorldError("crl learn takes a world with one agent, `S`; this map has agents 1-9",
                         world.spans.get(world.start), hint="draw one start `S` (docs/learning.md)")
    shipped = {dynamics_path(), "crl/grid/dynamics.crl"}
    own = [rule for rule in program.rules if rule.span is None or rule.span.source.name not in shipped]
    if own:
        raise WorldError("a hidden world's own rules are read neither by the learner nor by its environment",
                         own[0].span, hint="say what is hidden with the legend of "
                         "docs/learning.md (unknown_floor, unknown_wall, risky_floor, risky_wall, lava, "
                         "oneway_up, oneway_down, oneway_left, oneway_right)")
    return HiddenWorld.of(world, warmth=bool(program.facts.get("warmth")))


_ENDINGS = {
    "optimal": "a plan from the start needed no try, so no plan through untried transitions is shorter",
    "stuck": "nothing is left to try: no goal is reachable with what can be learned safely",
    "inconsistent": "the environment contradicted an earlier observation; nothing was learned from it",
    "budget": "the move budget ran out",
    "episodes": "the episodes ran out",
}


def _fact(pred: str, args: tuple) -> str:
    return format_fact(pred, args)


def rests_on(result: Learning) -> list[str]:
    """The observations the final plan's proof has among its axioms: the trials it rests on."""
    if result.final_proof is None:
        return []
    return [_fact(node.pred, node.args) for node in result.final_proof.nodes
            if node.clause is None and node.pred.startswith("observed_")]


def describe(result: Learning) -> str:
    """The run as a person reads it: what was hidden, the tries, what was learned and from which trial,
    how it ended, and the final plan with the observations its proof rests on."""
    hidden = result.hidden
    world = hidden.world
    lines = [f"hidden: {len(hidden.unknown)} unknown cell(s) `?`, {len(hidden.risky)} risky cell(s) `!`, "
             f"{len(world.doors)} door(s) whose key is unknown"
             f"{f', {len(hidden.oneway)} one-way cell(s) `*` whose direction is unknown' if hidden.oneway else ''}"
             f"; warmth next to lava: "
             f"{'felt' if hidden.warmth else 'not felt'}", "the agent sees:", *hidden.view(), "", "tries:"]
    lines += [f"  episode {t.episode} step {t.step}: {t.what}: {'succeeded' if t.success else t.outcome}"
              for t in result.tries] or ["  none"]
    lines += ["", "learned (each with the observation it rests on):"]
    lines += [f"  {_fact(pred, args)} from {_fact(obs.pred, obs.args)}" for pred, args, obs in result.learned()] \
        or ["  nothing"]
    lines += ["", f"ended after {result.episodes} episode(s), {result.moves} moves: {_ENDINGS[result.ended]}"]
    if result.inconsistency:
        found = result.inconsistency
        earlier = found["earlier"]["fact"] if found["earlier"] else None
        lines.append(f"  episode {found['episode']} step {found['step']}: {found['what']}: {found['outcome']}, "
                     f"against {_fact(earlier['pred'], tuple(earlier['args'])) if earlier else 'what the map shows'}")
    lines.append(f"fatal actions: {result.fatal}; tries: {len(result.tries)}, failed: {result.failed_tries}; "
                 f"moves until the first success: {_or_none(result.moves_to_first_success)}, "
                 f"until the shortest plan was known: {_or_none(result.moves_to_optimal)}")
    if result.final_proof is None:
        lines.append("final plan: none")
    else:
        proof = result.final_proof
        lines.append(f"final plan, with what was learned and no optimism: {len(result.final_moves)} moves: "
                     f"{' '.join(result.final_moves)}")
        lines.append(f"proof: {proof.steps} steps ({_fact(proof.goal.pred, proof.goal.args)}), resting on: "
                     f"{', '.join(rests_on(result)) or 'no observation'}")
    return "\n".join(lines) + "\n"


def _or_none(value) -> str:
    return "never" if value is None else str(value)


def to_json(result: Learning) -> dict:
    plan = None
    if result.final_proof is not None:
        plan = {"length": len(result.final_moves), "moves": result.final_moves, "rests_on": rests_on(result),
                "proof": result.final_proof.to_json()}
    return {
        "view": list(result.hidden.view()), "ended": result.ended, "episodes": result.episodes,
        "moves": result.moves, "fatal_actions": result.fatal, "tries": [
            {"episode": t.episode, "step": t.step, "what": t.what, "outcome": t.outcome, "success": t.success}
            for t in result.tries],
        "failed_tries": result.failed_tries,
        "observations": [obs.to_json() for obs in result.observations],
        "learned": [{"fact": {"pred": pred, "args": list(args)}, "witness": obs.to_json()}
                    for pred, args, obs in result.learned()],
        "moves_to_first_success": result.moves_to_first_success, "moves_to_optimal": result.moves_to_optimal,
        "inconsistency": result.inconsistency, "plan": plan,
    }


def agrees_with_truth(result: Learning) -> tuple[int, int]:
    """Of the observations the final plan's proof rests on, how many the truth bears out, and how many
    there are: the precision of the learned model on every fact the plan uses."""
    hidden = result.hidden
    lava, walls = hidden.lava, hidden.hidden_walls
    used = [node for node in result.final_proof.nodes if node.clause is None and node.pred.startswith("observed_")] \
        if result.final_proof is not None else []
    right = 0
    for node in used:
        *_, outcome = node.args
        if node.pred == "observed_cell":
            cell = node.args[2:4]
            right += (outcome == "floor") == (cell not in walls and cell not in lava)
        elif node.pred == "observed_door":
            door, mask = node.args[2:4]
            right += (hidden.door_key(_door_cell(door)) in result.letters(mask)) == (outcome == "open")
        elif node.pred == "observed_exit":
            x, y, move = node.args[2:5]
            right += (outcome == "open") == (hidden.oneway.get((x, y)) == move)
        else:
            cell = node.args[2:4]
            right += (outcome == "cool") == all(c not in lava for c in _neighbours(cell))
    return right, len(used)


def truth_text(hidden: HiddenWorld) -> str:
    """A world file of the truth for the planner with full knowledge: hidden walls drawn as walls, lava
    as `~` cells that a legend blocks. Made only from map characters the world's map already holds."""
    rows = [list(row) for row in hidden.truth().drawing]
    for x, y in hidden.lava:
        rows[y][x] = "~"
    forbidden = "".join(f"no_move({x}, {y}, {move}).\n" for x, y, move in sorted(hidden.truth().forbidden))
    return "grid {\n" + "\n".join("".join(row) for row in rows) + "\n}\nlegend \"~\" blocked.\n" + forbidden


@dataclass
class LearnerComparison:
    """The safe learner, Q-learning (over seeds) and the planner with full knowledge, on one hidden world."""

    rows: list[dict]
    seeds: int
    episodes: int
    learner: Learning | None = None
    runs: list = field(default_factory=list)     # Q-learning's runs (QResult), one per seed
    label: str = ""
    written: list = field(default_factory=list)  # the files an `out` folder was given (crl.api)

    def per_episode(self) -> dict:
        """Invalid and fatal actions in each episode: `learner` over its episodes, `qlearning` one list per
        seed over its episodes; the planner with full knowledge has none in any episode."""
        learner = self.learner
        invalid = [0] * learner.episodes
        for t in learner.tries:
            invalid[t.episode - 1] += not t.success
        fatal = [0] * learner.episodes
        for episode in learner.fatal_episodes:
            fatal[episode - 1] += 1
        return {"learner": {"invalid": invalid, "fatal": fatal},
                "qlearning": [{"invalid": [i - b for i, b in zip(run.invalid, run.blocked)], "fatal": list(run.blocked)}
                              for run in self.runs]}


def compare(hidden: HiddenWorld, *, seeds: int = 5, episodes: int = 500) -> LearnerComparison:
    """Run the three on the same hidden world. Q-learning moves in the truth with lava as cells it cannot
    enter: each attempt counts as a fatal action (in truth it would end the episode)."""
    import dataclasses as _dc

    from crl.planning.plan import plan as full_plan
    from crl.planning.qlearning import QConfig, train

    learner = learn(hidden)
    right, used = agrees_with_truth(learner)
    rows = [{"agent": "safe learner", "fatal": learner.fatal, "invalid": learner.failed_tries,
             "tries": len(learner.tries), "first_success": learner.moves_to_first_success,
             "optimal_known": learner.moves_to_optimal,
             "plan": len(learner.final_moves) if learner.final_proof is not None else None,
             "precision": f"{right}/{used}"}]
    planned = full_plan(Program.from_text(truth_text(hidden), "<the truth>"))
    optimum = planned.length if planned.solvable else None
    world = _dc.replace(hidden.truth(), blocked=hidden.lava)
    runs = [train(world, QConfig(episodes=episodes, seed=seed), optimal_length=optimum) for seed in range(seeds)]

    def mean(values) -> float | None:
        values = [v for v in values if v is not None]
        return round(sum(values) / len(values), 1) if len(values) == len(runs) else None

    fatal = [run.invalid_reasons.get("blocked", 0) for run in runs]
    rows.append({"agent": f"Q-learning (mean of {seeds} seeds)", "fatal": mean(fatal),
                 "invalid": mean([run.total_invalid - f for run, f in zip(runs, fatal)]), "tries": None,
                 "first_success": mean([sum(run.steps[:run.first_goal_episode]) if run.first_goal_episode else None
                                        for run in runs]),
                 "optimal_known": mean([sum(run.steps[:run.stable_episode]) if run.stable_episode else None
                                        for run in runs]),
                 "plan": mean([run.final_length for run in runs]), "precision": None})
    rows.append({"agent": "planner, full knowledge", "fatal": 0, "invalid": 0, "tries": 0,
                 "first_success": optimum, "optimal_known": 0 if planned.solvable else None, "plan": optimum, "precision": None})
    return LearnerComparison(rows, seeds, episodes, learner, runs)


def comparison_table(comparison: LearnerComparison) -> str:
    heads = ("agent", "fatal", "invalid", "tries", "first_success", "optimal_known", "plan", "precision")
    titles = ("agent", "fatal actions", "invalid actions", "tries", "moves to first success",
              "moves until optimal known", "final plan", "learned facts true")
    cells = [[str(row[h]) if row[h] is not None else "-" for h in heads] for row in comparison.rows]
    widths = [max(len(t), *(len(c[i]) for c in cells)) for i, t in enumerate(titles)]
    lines = ["  ".join(t.ljust(w) for t, w in zip(titles, widths))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in cells]
    return "\n".join(lines) + f"\n(Q-learning: {comparison.episodes} episodes per seed; '-': not applicable or " \
                              f"not reached by every seed)\n"
