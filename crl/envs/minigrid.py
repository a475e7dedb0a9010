"""MiniGrid (Farama's `minigrid`, gymnasium API) as a crl world: plans in MiniGrid's action space, read off proofs.

Owns: reading an env's full state (`env.unwrapped`: grid, agent_pos, agent_dir, carrying, mission) into input facts
for the shipped dynamics `minigrid.crl` (`read(env) -> Instance`), the mission registry (which env classes crl
supports and what their mission string makes the goal), `plan(env) -> MinigridPlan` (the engine's breadth-first fixpoint
over states, stopped at the first `accomplished` fact, whose proof is the plan), the justification of each action,
`execute` (the plan stepped in the real env), `ConstructiveAgent` (an `act(obs)` agent for a gymnasium loop), and
`survey` over many seeds.
Does not own: the dynamics (they are rules in minigrid.crl), the search (it is the engine's evaluation), checking
proofs (crl.checker).

Invariant: env strings never reach rule text; they enter as fact values through `Program.add_facts`. A plan is
only ever read off a proof, and the `minigrid` and `gymnasium` packages are imported only when an env is used, so
crl imports without the extra.
"""

from __future__ import annotations

import functools
import re
import time
from dataclasses import dataclass, field
from importlib import resources

from crl.engine import evaluate
from crl.errors import UsageError, WorldError
from crl.program import Program
from crl.proof import Proof, extract

ACTIONS = ("left", "right", "forward", "pickup", "drop", "toggle", "done")
"""MiniGrid's action space, in the order of `minigrid.core.actions.Actions` (left = 0 ... done = 6)."""

DIRECTIONS = ("east", "south", "west", "north")
"""MiniGrid's agent_dir 0..3; `DIR_TO_VEC` makes 0 point to +x and 1 to +y."""

DIR_VEC = ((1, 0), (0, 1), (-1, 0), (0, -1))
MOVABLE = ("key", "ball", "box")
SLOTS = 3          # the dynamics pack three object fields into P
FIELD_BITS = 10    # ... of 10 bits each, so a cell code is below 1024
DYNAMICS_NAME = "crl/envs/minigrid.crl"
"""How the shipped dynamics are named in spans and proofs, the same on every machine (stable program digests)."""

INSTALL_HINT = "install the extra: pip install 'crl[minigrid]'"


def require_minigrid():
    """The `minigrid` package (which registers its envs with gymnasium), or a clear error naming the extra."""
    try:
        import gymnasium
        import minigrid
    except ImportError as exc:
        raise UsageError(f"MiniGrid support needs the packages minigrid and gymnasium ({exc.name} is missing)",
                         hint=INSTALL_HINT, code="missing_extra") from None
    return minigrid, gymnasium


def dynamics_source() -> str:
    """The text of the shipped MiniGrid dynamics."""
    return resources.files(__package__).joinpath("minigrid.crl").read_text(encoding="utf-8")


@functools.cache
def _base_program() -> Program:
    return Program.from_text(dynamics_source(), DYNAMICS_NAME)


@dataclass(frozen=True)
class Mission:
    """What an env class rewards, as its `step` says: the pattern of its mission string and the goal it names.

    `kind` is `goal` (enter a goal square), `open` (open the one door), `pickup` (pick up the env's `obj`), `fetch`
    (pick up any object the mission describes) or `goto` (`done` beside the env's `target_pos`).
    """

    kind: str
    pattern: str
    pickup_ends: bool = False   # any pickup ends the episode (Fetch)
    toggle_ends: bool = False   # any toggle ends the episode (GoTo)


_COLOUR = r"(?P<colour>red|green|blue|purple|yellow|grey)"
_GOAL_SQUARE = Mission("goal", r"use the key to open the door and then get to the goal|"
                               r"avoid the lava and get to the green goal square|"
                               r"find the opening and get to the green goal square|get to the green goal square|"
                               r"traverse the rooms to get to the goal|reach the goal|"
                               rf"get the {_COLOUR} key from the \w+ room, unlock the \w+ door and go to the goal")
_PICKUP = Mission("pickup", rf"pick up the {_COLOUR} (?P<type>key|ball|box)")

MISSIONS: dict[str, Mission] = {
    "DoorKeyEnv": _GOAL_SQUARE,
    "EmptyEnv": _GOAL_SQUARE,
    "CrossingEnv": _GOAL_SQUARE,
    "MultiRoomEnv": _GOAL_SQUARE,
    "LockedRoomEnv": _GOAL_SQUARE,
    "FourRoomsEnv": _GOAL_SQUARE,
    "LavaGapEnv": _GOAL_SQUARE,
    "DistShiftEnv": _GOAL_SQUARE,
    "UnlockEnv": Mission("open", r"open the door"),
    "UnlockPickupEnv": _PICKUP,
    "BlockedUnlockPickupEnv": _PICKUP,
    "KeyCorridorEnv": _PICKUP,
    "FetchEnv": Mission("fetch", rf"(?:get a|go get a|fetch a|go fetch a|you must fetch a) {_COLOUR} "
                                 rf"(?P<type>key|ball)", pickup_ends=True),
    "GoToObjectEnv": Mission("goto", rf"go to the {_COLOUR} (?P<type>key|ball|box)", toggle_ends=True),
    "GoToDoorEnv": Mission("goto", rf"go to the {_COLOUR} (?P<type>door)", toggle_ends=True),
}
"""The env classes whose `step` and mission crl models, by class name (each checked to live in minigrid.envs).
Their `step` adds to MiniGridEnv.step only what the mission's kind says (read in minigrid/envs/*.py)."""


def supported() -> list[str]:
    return sorted(MISSIONS)


@dataclass(frozen=True)
class Thing:
    """A movable object (key, ball, box) and its slot (1..3) in the state's field P."""

    slot: int
    type: str
    colour: str
    cell: tuple[int, int] | None   # where it starts; None when carried

    def __str__(self) -> str:
        return f"{self.colour} {self.type}"


@dataclass
class Instance:
    """An env's full state as crl facts, and what the facts' numbers mean."""

    env_name: str
    mission_text: str
    mission: Mission
    width: int
    height: int
    things: list[Thing]                              # the slots' objects, slot i at index i - 1
    doors: list[tuple[int, int, str]]                # door i has the open bit 1 bshl 2i, unlocked bit 1 bshl (2i+1)
    start: tuple[int, int, int, int, int, int]
    facts: dict[str, list[tuple]] = field(default_factory=dict)
    objects: list = field(default_factory=list)      # the WorldObj of each slot, to follow them in the env
    goal_text: str = ""                              # the goal in words
    target_text: str = ""                            # what a `done` must be beside (goto missions)

    def code(self, x: int, y: int) -> int:
        return y * self.width + x + 1

    def cell_of(self, code: int) -> tuple[int, int]:
        return (code - 1) % self.width, (code - 1) // self.width

    def door_at(self, x: int, y: int) -> int | None:
        return next((i for i, (dx, dy, _) in enumerate(self.doors) if (dx, dy) == (x, y)), None)

    def program(self) -> Program:
        """The shipped dynamics with this instance's facts (the rules are parsed once per process)."""
        program = _base_program().with_facts({})
        program.arities = dict(program.arities)  # the cached rules' arities stay as parsed
        for pred, rows in self.facts.items():
            program.add_facts(pred, rows)
        return program

    def state_of(self, env) -> tuple[int, int, int, int, int, int]:
        """The env's current state in this instance's terms (objects followed by identity)."""
        u = env.unwrapped
        places = {id(obj): (i % u.width, i // u.width) for i, obj in enumerate(u.grid.grid) if obj is not None}
        carried, packed = 0, 0
        for slot, obj in enumerate(self.objects, start=1):
            if u.carrying is obj:
                carried = slot
            elif id(obj) in places:
                packed |= self.code(*places[id(obj)]) << (FIELD_BITS * (slot - 1))
        doors = 0
        for i, (x, y, _) in enumerate(self.doors):
            door = u.grid.get(x, y)
            if door is not None and door.type == "door":
                doors |= (int(door.is_open) | (0 if door.is_locked else 2)) << (2 * i)
        return int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir), carried, packed, doors


def read(env) -> Instance:
    """The full state of a MiniGrid env (reset already) as facts for minigrid.crl.

    Raises `UsageError` (code `unsupported_mission`) for an env class or mission crl does not model.
    """
    require_minigrid()
    u = env.unwrapped
    name = type(u).__name__
    mission = MISSIONS.get(name) if type(u).__module__.startswith("minigrid.envs") else None
    text = str(getattr(u, "mission", ""))
    if mission is None:
        raise UsageError(f"the MiniGrid env {name} (mission {text!r}) is not supported",
                         hint=f"crl models the missions of {', '.join(supported())}", code="unsupported_mission")
    match = re.fullmatch(mission.pattern, text)
    if match is None:
        raise UsageError(f"{name}: the mission {text!r} is not one crl understands",
                         hint=f"crl reads missions like {mission.pattern!r}", code="unsupported_mission")
    if getattr(u, "agent_pos", None) is None or u.grid is None:
        raise UsageError(f"{name} has not been reset", hint="call env.reset(seed=...) before planning")
    width, height = u.grid.width, u.grid.height
    if width * height + 1 >= 1 << FIELD_BITS:
        raise UsageError(f"{name} is {width} x {height}: the dynamics pack cells in {FIELD_BITS} bits, so a grid "
                         f"has fewer than {(1 << FIELD_BITS) - 1} cells", code="unsupported_mission")
    instance = Instance(name, text, mission, width, height, [], [], (0, 0, 0, 0, 0, 0))
    facts: dict[str, list[tuple]] = {pred: [] for pred in ("ground", "walkable", "goal", "door", "slot")}
    facts["dir"] = [(d, dx, dy) for d, (dx, dy) in enumerate(DIR_VEC)]
    packed, doors = 0, 0
    for y in range(height):
        for x in range(width):
            obj = u.grid.get(x, y)
            kind = None if obj is None else obj.type
            if kind is None or kind in MOVABLE:
                facts["ground"].append((x, y, instance.code(x, y)))
            if kind in MOVABLE:
                slot = _new_slot(instance, obj, (x, y), name)
                packed |= instance.code(x, y) << (FIELD_BITS * (slot - 1))
            elif kind == "floor":
                facts["walkable"].append((x, y))
            elif kind == "goal":
                facts["goal"].append((x, y))
            elif kind == "door":
                i = len(instance.doors)
                instance.doors.append((x, y, obj.color))
                facts["door"].append((x, y, obj.color, 1 << (2 * i)))
                doors |= (int(obj.is_open) | (0 if obj.is_locked else 2)) << (2 * i)
            elif kind not in (None, "wall", "lava"):
                raise UsageError(f"{name}: crl does not model the object {kind!r} at ({x},{y})",
                                 code="unsupported_mission")
    carried = _new_slot(instance, u.carrying, None, name) if u.carrying is not None else 0
    facts["slot"] = [(t.slot, FIELD_BITS * (t.slot - 1), t.type, t.colour) for t in instance.things]
    instance.start = (int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir), carried, packed, doors)
    facts["start"] = [instance.start]
    _mission_facts(instance, u, match, facts)
    instance.facts = facts
    return instance


def _new_slot(instance: Instance, obj, cell, name: str) -> int:
    if obj.type == "box" and obj.contains is not None:
        raise UsageError(f"{name}: a box that holds an object is not modelled (toggling it would reveal the "
                         f"{obj.contains.color} {obj.contains.type})", code="unsupported_mission")
    if obj.type not in MOVABLE:
        raise UsageError(f"{name}: the agent carries a {obj.type}, which crl does not model",
                         code="unsupported_mission")
    if len(instance.things) == SLOTS:
        raise UsageError(f"{name}: more than {SLOTS} movable objects (keys, balls, boxes); the dynamics track "
                         f"{SLOTS}", code="unsupported_mission")
    slot = len(instance.things) + 1
    instance.things.append(Thing(slot, obj.type, obj.color, cell))
    instance.objects.append(obj)
    return slot


def _mission_facts(instance: Instance, u, match: re.Match, facts: dict[str, list[tuple]]) -> None:
    """The mission's goal as facts: what `accomplished` needs, and which actions end the episode."""
    mission, name = instance.mission, instance.env_name
    if mission.pickup_ends:
        facts["pickup_ends"] = [()]
    if mission.toggle_ends:
        facts["toggle_ends"] = [()]
    wanted = match.groupdict()
    described = [t for t in instance.things if t.colour == wanted.get("colour") and t.type == wanted.get("type")]
    if mission.kind == "goal":
        if not facts["goal"]:
            raise UsageError(f"{name}: the mission {instance.mission_text!r} needs a goal square and the grid has none",
                             code="unsupported_mission")
        instance.goal_text = "reach a goal square"
    elif mission.kind == "open":
        if len(instance.doors) != 1:
            raise UsageError(f"{name}: 'open the door' names one door and the grid has {len(instance.doors)}",
                             code="unsupported_mission")
        x, y, colour = instance.doors[0]
        facts["target_door"] = [(x, y)]
        instance.goal_text = f"open the {colour} door at ({x},{y})"
    elif mission.kind == "pickup":
        # The env rewards carrying its own `obj` (an identity test), which the mission string describes.
        slot = next((s for s, obj in enumerate(instance.objects, start=1) if obj is getattr(u, "obj", None)), None)
        if slot is None or slot not in {t.slot for t in described}:
            raise UsageError(f"{name}: no object on the grid is the {wanted['colour']} {wanted['type']} of the mission",
                             code="unsupported_mission")
        facts["target"] = [(slot,)]
        instance.goal_text = f"pick up the {instance.things[slot - 1]}"
    elif mission.kind == "fetch":
        if not described:
            raise UsageError(f"{name}: no {wanted['colour']} {wanted['type']} on the grid", code="unsupported_mission")
        facts["target"] = [(t.slot,) for t in described]
        instance.goal_text = (f"pick up a {wanted['colour']} {wanted['type']} "
                              f"(picking up anything else ends the episode)")
    else:  # goto: the env rewards `done` beside its target_pos
        cell = tuple(int(v) for v in getattr(u, "target_pos", ()))
        thing = next((t for t in described if t.cell == cell), None)
        door = instance.door_at(*cell) if len(cell) == 2 else None
        if thing is None and not (door is not None and instance.doors[door][2] == wanted["colour"]
                                  and wanted["type"] == "door"):
            raise UsageError(f"{name}: the env's target {cell} is not the {wanted['colour']} {wanted['type']}",
                             code="unsupported_mission")
        facts["target_cell"] = [cell]
        instance.target_text = f"the {wanted['colour']} {wanted['type']} at ({cell[0]},{cell[1]})"
        instance.goal_text = f"go beside {instance.target_text} and do done"


State = tuple[int, int, int, int, int, int]


@dataclass(frozen=True)
class MinigridStep:
    """One action of a plan, why it is allowed, and the proof node that derives the state after it."""

    number: int
    action: str
    reason: str
    node: int
    rule: str

    def __str__(self) -> str:
        return f"{self.number}. {self.action}: {self.reason}"


@dataclass
class MinigridPlan:
    instance: Instance
    solvable: bool
    steps: list[MinigridStep] = field(default_factory=list)
    states: list[State] = field(default_factory=list)   # the start, then the state after each action but the last
    proof: Proof | None = None
    explanation: str = ""
    seconds: float = 0.0
    derived: int = 0                                     # states derived before the search stopped

    @property
    def actions(self) -> list[str]:
        return [s.action for s in self.steps]

    @property
    def action_ids(self) -> list[int]:
        return [ACTIONS.index(a) for a in self.actions]

    @property
    def length(self) -> int:
        return len(self.steps)


def plan(env) -> MinigridPlan:
    """The shortest plan (fewest MiniGrid actions) that accomplishes the env's mission from its current state."""
    started = time.perf_counter()
    instance = read(env)
    return plan_instance(instance, started)


def plan_instance(instance: Instance, started: float | None = None) -> MinigridPlan:
    started = time.perf_counter() if started is None else started
    model = evaluate(instance.program(), stop_when="accomplished")
    ends = sorted(model.facts("accomplished"), key=str)
    if not ends:
        result = MinigridPlan(instance, False, explanation=f"no sequence of actions accomplishes the mission "
                                                   f"({instance.goal_text}): all {model.count('at')} reachable "
                                                   f"states were derived and none accomplishes it")
    else:
        proofs = [extract(model, "accomplished", row) for row in ends]
        best = min(proofs, key=lambda proof: (proof.height, str(proof.goal.args)))
        result = read_plan(instance, best)
    result.derived = model.count("at")
    result.seconds = time.perf_counter() - started
    return result


def read_plan(instance: Instance, proof: Proof) -> MinigridPlan:
    """The actions, and their reasons, from the chain of `at` states in an `accomplished` proof."""
    nodes = proof.nodes
    chain: list[int] = []
    i = next(p for p in nodes[-1].premises if nodes[p].pred == "at")
    while True:
        chain.append(i)
        i = next((p for p in nodes[i].premises if nodes[p].pred == "at"), None)
        if i is None:
            break
    chain.reverse()
    states = [nodes[i].args for i in chain]
    justify = _Justifier(instance)
    steps = []
    for number, (i, before, after) in enumerate(zip(chain[1:], states, states[1:]), start=1):
        action = action_between(before, after)
        steps.append(MinigridStep(number, action, justify(number, action, before, after), i, _rule(nodes[i])))
    final = nodes[-1]
    action = final.args[6]
    steps.append(MinigridStep(len(steps) + 1, action, justify.final(len(steps) + 1, action, states[-1]), len(nodes) - 1,
                      _rule(final)))
    return MinigridPlan(instance, True, steps=steps, states=states, proof=proof)


def _rule(node) -> str:
    return f"{node.clause.text.strip()} ({node.clause.where})" if node.clause else "axiom"


def action_between(before: State, after: State) -> str:
    """The one action that turns state `before` into `after` (each rule of the dynamics changes one thing)."""
    (x, y, d, c, p, s), (x2, y2, d2, c2, p2, s2) = before, after
    if (x, y) != (x2, y2):
        return "forward"
    if d != d2:
        return "right" if d2 == (d + 1) % 4 else "left"
    if c != c2:
        return "pickup" if c == 0 else "drop"
    if s != s2 or p != p2:
        return "toggle"
    raise WorldError(f"the proof has a step that changes nothing: {before} -> {after}")


class _Justifier:
    """Reasons for actions in words, with the action number at which the carried object was picked up."""

    def __init__(self, instance: Instance):
        self.instance = instance
        self.since: dict[int, int] = {}
        if instance.start[3]:
            self.since[instance.start[3]] = 0

    def _ahead(self, state: State) -> tuple[int, int]:
        x, y, d = state[:3]
        return x + DIR_VEC[d][0], y + DIR_VEC[d][1]

    def _carrying(self, slot: int) -> str:
        since = self.since.get(slot)
        when = "since the start" if since == 0 else f"since action {since}"
        return f"carrying the {self.instance.things[slot - 1]} {when}"

    def _object_ahead(self, state: State) -> str:
        code = self.instance.code(*self._ahead(state))
        for thing in self.instance.things:
            if (state[4] >> (FIELD_BITS * (thing.slot - 1))) & ((1 << FIELD_BITS) - 1) == code:
                return str(thing)
        return "object"

    def _door_ahead(self, state: State) -> tuple[str, bool, bool]:
        i = self.instance.door_at(*self._ahead(state))
        colour = self.instance.doors[i][2]
        return colour, bool(state[5] >> (2 * i) & 1), not state[5] >> (2 * i + 1) & 1

    def __call__(self, number: int, action: str, before: State, after: State) -> str:
        if action in ("left", "right"):
            return f"turns to face {DIRECTIONS[after[2]]}"
        ahead = self._ahead(before)
        at = f"({ahead[0]},{ahead[1]})"
        if action == "forward":
            door = self.instance.door_at(*ahead)
            if door is not None:
                return f"the {self.instance.doors[door][2]} door ahead at {at} is open"
            return f"the cell ahead {at} is free"
        if action == "pickup":
            self.since[after[3]] = number
            return f"the {self.instance.things[after[3] - 1]} lies ahead at {at} and the hands are empty"
        if action == "drop":
            return f"the cell ahead {at} is free; puts down the {self.instance.things[before[3] - 1]} " \
                   f"(picked up at action {self.since.get(before[3], 0)})"
        if self.instance.door_at(*ahead) is None:
            return f"the {self._object_ahead(before)} ahead at {at} is a box: it opens, empty, and is gone"
        colour, is_open, locked = self._door_ahead(before)
        if locked:
            return f"the {colour} door ahead is locked; {self._carrying(before[3])}: it opens"
        return f"the {colour} door ahead is {'open: it closes' if is_open else 'closed: it opens'}"

    def final(self, number: int, action: str, state: State) -> str:
        ahead = self._ahead(state)
        done = "the mission is accomplished"
        if action == "forward":
            return f"the goal square ahead at ({ahead[0]},{ahead[1]}) is free to enter: {done}"
        if action == "pickup":
            return f"the {self._object_ahead(state)} of the mission lies ahead and the hands are empty: {done}"
        if action == "toggle":
            colour, _, locked = self._door_ahead(state)
            if locked:
                return f"the {colour} door ahead is locked; {self._carrying(state[3])}: it opens, {done}"
            return f"the {colour} door ahead is closed: it opens, {done}"
        return f"the agent is beside {self.instance.target_text}: {done}"


def snapshot(env) -> tuple:
    """MiniGrid's own state, independent of crl's encoding: agent, carried object and the grid's encoding."""
    u = env.unwrapped
    carrying = None if u.carrying is None else (u.carrying.type, u.carrying.color)
    return tuple(int(v) for v in u.agent_pos), int(u.agent_dir), carrying, u.grid.encode().tobytes()


@dataclass
class Episode:
    """A plan stepped in the real env."""

    plan: MinigridPlan
    reward: float = 0.0
    terminated: bool = False
    truncated: bool = False
    unchanged: list[int] = field(default_factory=list)   # numbers of actions that left the state as it was
    frames: list = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.terminated and self.reward > 0


def execute(env, result: MinigridPlan, frames: bool = False) -> Episode:
    """Step the plan's actions in the env (from the state it was planned in); count those that change nothing."""
    episode = Episode(result)
    if frames:
        episode.frames.append(env.unwrapped.get_frame())
    for step in result.steps:
        before = snapshot(env)
        _, reward, terminated, truncated, _ = env.step(ACTIONS.index(step.action))
        if frames:
            episode.frames.append(env.unwrapped.get_frame())
        episode.reward += float(reward)
        if snapshot(env) == before and not terminated:
            episode.unchanged.append(step.number)
        if terminated or truncated:
            episode.terminated, episode.truncated = bool(terminated), bool(truncated)
            break
    return episode


class ConstructiveAgent:
    """A drop-in for a learned policy in a gymnasium loop: it plans from the env's full state, then acts.

    It plans when an episode starts (the env's step count is 0) and whenever the env is not in the state the plan
    expects; `obs` is accepted for the gymnasium interface and not needed.

    >>> import gymnasium as gym                          # doctest: +SKIP
    >>> env = gym.make("MiniGrid-DoorKey-5x5-v0"); obs, _ = env.reset(seed=1)   # doctest: +SKIP
    >>> agent = ConstructiveAgent(env)                   # doctest: +SKIP
    >>> obs, reward, terminated, truncated, _ = env.step(agent.act(obs))   # doctest: +SKIP
    """

    def __init__(self, env):
        require_minigrid()
        self.env = env
        self.plan: MinigridPlan | None = None
        self.next = 0
        self.plans_made = 0

    def reset(self) -> MinigridPlan:
        self.plan = plan(self.env)
        self.next = 0
        self.plans_made += 1
        if not self.plan.solvable:
            raise WorldError(f"{self.plan.instance.env_name}: {self.plan.explanation}", code="unsolvable")
        return self.plan

    def act(self, obs=None) -> int:
        fresh = self.plan is None or self.env.unwrapped.step_count == 0 or self.next >= len(self.plan.steps)
        if fresh or self.plan.instance.state_of(self.env) != self.plan.states[self.next]:
            self.reset()
        action = self.plan.steps[self.next].action
        self.next += 1
        return ACTIONS.index(action)


def make(env_id: str, **kwargs):
    """A gymnasium env of MiniGrid's by id, or a clear error naming the unknown id."""
    _, gymnasium = require_minigrid()
    try:
        return gymnasium.make(env_id, **kwargs)
    except gymnasium.error.Error as exc:
        raise UsageError(f"unknown env {env_id!r}: {exc}", hint="MiniGrid's ids look like MiniGrid-DoorKey-8x8-v0",
                         code="unknown_env") from None


def run(env_id: str, seed: int, frames: bool = False) -> Episode:
    """Reset the env with the seed, plan, and execute the plan in it."""
    env = make(env_id, render_mode="rgb_array") if frames else make(env_id)
    env.reset(seed=seed)
    result = plan(env)
    if not result.solvable:
        return Episode(result)
    return execute(env, result, frames=frames)


def describe(episode: Episode, seed: int | None = None) -> str:
    """The map, the justified actions, the reward and whether the episode terminated."""
    result = episode.plan
    instance = result.instance
    lines = [f"{instance.env_name}{f' seed {seed}' if seed is not None else ''}: {instance.mission_text!r} "
             f"-> {instance.goal_text}"]
    if not result.solvable:
        return "\n".join(lines + [result.explanation]) + "\n"
    lines += [str(step) for step in result.steps]
    lines.append(f"total: {result.length} actions, {result.derived} states derived in {result.seconds:.3f} s; "
                 f"proof: {result.proof.steps} steps; executed: reward {episode.reward:.3f}, "
                 f"terminated {episode.terminated}, truncated {episode.truncated}, "
                 f"{len(episode.unchanged)} actions that changed nothing")
    return "\n".join(lines) + "\n"


@dataclass
class Survey:
    env_id: str
    seeds: list[int]
    episodes: list[Episode]

    @property
    def solved(self) -> int:
        return sum(e.success for e in self.episodes)

    def summary(self) -> str:
        n = len(self.episodes)
        lengths = [e.plan.length for e in self.episodes if e.plan.solvable]
        seconds = [e.plan.seconds for e in self.episodes]
        unchanged = sum(len(e.unchanged) for e in self.episodes)
        mean = sum(lengths) / len(lengths) if lengths else 0.0
        return (f"{self.env_id}, {n} seeds ({self.seeds[0]}-{self.seeds[-1]}): solved {self.solved}/{n} "
                f"({100 * self.solved / n:.0f}%), mean {mean:.1f} actions, plan time mean "
                f"{sum(seconds) / n:.3f} s max {max(seconds):.3f} s, "
                f"mean states {sum(e.plan.derived for e in self.episodes) / n:.0f}, "
                f"{unchanged} actions that changed nothing")


def survey(env_id: str, seeds: list[int]) -> Survey:
    return Survey(env_id, list(seeds), [run(env_id, seed) for seed in seeds])


def render_map(env) -> str:
    """MiniGrid's own text picture of the grid (two characters a cell, the agent as >>, VV, << or ^^)."""
    return env.unwrapped.pprint_grid()


def reference_optimum(env, limit: int = 200_000) -> int | None:
    """The fewest actions to a reward by a breadth-first search over MiniGrid's own state, stepping deep copies
    of the env with its own `step`: a check on the planner, which never uses it. None when no action sequence
    is rewarded; raises `UsageError` past `limit` states.
    """
    import copy

    u = env.unwrapped
    memo = {id(v): v for k, v in vars(u).items() if k not in ("grid", "carrying", "agent_pos", "agent_dir", "obj",
                                                              "door", "step_count", "target_pos")}
    memo.update((id(obj), obj) for obj in u.grid.grid if obj is not None and obj.type in ("wall", "goal", "lava"))
    root = copy.deepcopy(u, dict(memo))
    root.gen_obs = lambda: None      # observations do not change the next state; they cost most of a step
    seen, frontier, depth = {snapshot(root)}, [root], 0
    while frontier:
        depth += 1
        following = []
        for state in frontier:
            for action in range(len(ACTIONS)):
                child = copy.deepcopy(state, dict(memo))
                _, reward, terminated, _, _ = child.step(action)
                if terminated:
                    if reward > 0:
                        return depth
                    continue
                key = snapshot(child)
                if key not in seen:
                    seen.add(key)
                    following.append(child)
        if len(seen) > limit:
            raise UsageError(f"the reference search passed {limit} states", hint="check the optimum on smaller envs")
        frontier = following
    return None


def parse_seeds(text: str) -> list[int]:
    """Seeds from `7`, `0-99` or `1,4,9-12`.

    >>> parse_seeds("1,4,9-11")
    [1, 4, 9, 10, 11]
    """
    seeds: list[int] = []
    for part in text.split(","):
        low, dash, high = part.strip().partition("-")
        if not low.isdigit() or (dash and (not high.isdigit() or int(high) < int(low))):
            raise UsageError(f"bad seeds {text!r}", hint="give a seed, a range like 0-99, or a list like 1,4,9-12")
        seeds.extend(range(int(low), int(high or low) + 1))
    return seeds


def save_frames(frames: list, path: str) -> None:
    """The env's own rgb_array frames as a PNG (the last frame) or an animated GIF."""
    try:
        from PIL import Image
    except ImportError:
        raise UsageError("saving pictures needs Pillow", hint="pip install pillow") from None
    import io

    from crl.output import write

    images = [Image.fromarray(frame) for frame in frames]
    buffer = io.BytesIO()
    if path.endswith(".gif"):
        images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:], duration=250, loop=0)
    elif path.endswith(".png"):
        images[-1].save(buffer, format="PNG")
    else:
        raise UsageError(f"cannot render to {path!r}", hint="name a .png or a .gif file")
    write(path, buffer.getvalue())  # atomically, with the umask, like every other output


def command(env_id: str, seeds: list[int], *, proof_path: str | None = None, render_path: str | None = None,
            optimum: bool = False) -> tuple[str, bool]:
    """What `crl minigrid` prints, and whether every episode was solved (and, with `optimum`, optimal).

    One seed: the map, the justified actions, the reward and `terminated`; many: one summary line.
    """
    import json

    if proof_path or render_path:
        if len(seeds) != 1:
            raise UsageError("-o and --render take one seed", hint="use --seed N")
    lines: list[str] = []
    episodes, optimal = [], 0
    for seed in seeds:
        env = make(env_id, render_mode="rgb_array") if render_path else make(env_id)
        env.reset(seed=seed)
        picture = render_map(env)
        best = reference_optimum(env) if optimum else None
        result = plan(env)
        episode = execute(env, result, frames=bool(render_path)) if result.solvable else Episode(result)
        episodes.append(episode)
        optimal += optimum and best == (result.length if result.solvable else None)
        if len(seeds) == 1:
            lines += [picture, "", describe(episode, seed).rstrip("\n")]
            if optimum:
                lines.append(f"optimum by breadth-first search over MiniGrid's state: {best} actions")
    if len(seeds) > 1:
        lines.append(Survey(env_id, seeds, episodes).summary())
        if optimum:
            lines.append(f"optimal (equal to a breadth-first search over MiniGrid's state): {optimal}/{len(seeds)}")
    if proof_path and episodes[0].plan.solvable:
        from crl.output import write

        write(proof_path, json.dumps(episodes[0].plan.proof.to_json(), indent=1, ensure_ascii=False) + "\n")
    if render_path and episodes[0].frames:
        save_frames(episodes[0].frames, render_path)
    ok = all(e.success for e in episodes) and (not optimum or optimal == len(seeds))
    return "\n".join(lines) + "\n", ok


__all__ = ["ACTIONS", "ConstructiveAgent", "Episode", "Instance", "MISSIONS", "MinigridPlan", "MinigridStep", "Survey",
           "command", "describe", "execute", "make", "parse_seeds", "plan", "read", "reference_optimum", "run",
           "snapshot", "survey"]
