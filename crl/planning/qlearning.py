"""The Q-learning baseline: a tabular agent that learns a gridworld by trial and error.

Owns: `QConfig` (the hyper-parameters), `train` (one seeded run of epsilon-greedy Q-learning
in `crl.grid.Simulator`) and `QResult` (what the run did, episode by episode).
Does not own: the world's dynamics (the simulator decides what a move does and whether it was
valid), the optimal length (the caller passes it in, normally from the planner), or any
comparison or plotting (`experiment`, `figures`).

Invariant: a run is a pure function of (world, config, optimal_length). Randomness comes only
from one `random.Random(config.seed)`, states are numbered in the order they are met (never
by hash order), and ties are broken by that generator, so the same seed gives the same
`QResult` field for field, in any process (wall time excepted: it is not part of equality).

The agent's state is (position, keys held), exactly the simulator's `State`; its actions are
the four moves. An invalid move (wall, edge, locked door without its key, blocked cell, move
forbidden by the world's rules) leaves it in place, costs a step like any other move, and is
counted.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from crl.errors import UsageError
from crl.grid import MOVES, Simulator

MOVE_ORDER: tuple[str, ...] = tuple(MOVES)
"""The actions, in the order Q-value rows use and greedy ties prefer: up, down, left, right."""

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class QConfig:
    """Hyper-parameters of one Q-learning run; the defaults are the tuned baseline.

    Rewards: every move costs `step_cost`; an invalid move costs `step_cost +
    invalid_penalty`; entering a goal cell adds `goal_reward` and ends the episode.
    Epsilon for episode i (0-based) is `max(epsilon_end, epsilon_start * epsilon_decay**i)`.
    The greedy policy is evaluated from the start after every `eval_every`-th episode and
    after the last one. Visit counts are kept for the first `visit_episodes` episodes.

    >>> QConfig().episodes, QConfig(seed=3).seed
    (5000, 3)
    """

    episodes: int = 5000
    max_steps: int = 1000
    alpha: float = 1.0
    gamma: float = 0.99
    epsilon_start: float = 0.1
    epsilon_end: float = 0.01
    epsilon_decay: float = 0.99
    goal_reward: float = 0.0
    step_cost: float = 1.0
    invalid_penalty: float = 0.0
    initial_q: float = 0.0
    eval_every: int = 1
    visit_episodes: int = 100
    seed: int = 0

    def __post_init__(self) -> None:
        problems = []
        if self.episodes < 1:
            problems.append("episodes must be at least 1")
        if self.max_steps < 1:
            problems.append("max_steps must be at least 1")
        if not 0.0 < self.alpha <= 1.0:
            problems.append("alpha must be in (0, 1]")
        if not 0.0 <= self.gamma <= 1.0:
            problems.append("gamma must be in [0, 1]")
        for name in ("epsilon_start", "epsilon_end"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                problems.append(f"{name} must be in [0, 1]")
        if not 0.0 < self.epsilon_decay <= 1.0:
            problems.append("epsilon_decay must be in (0, 1]")
        if self.eval_every < 1:
            problems.append("eval_every must be at least 1")
        if self.visit_episodes < 0:
            problems.append("visit_episodes must not be negative")
        if problems:
            raise UsageError("bad Q-learning configuration: " + "; ".join(problems),
                             hint="see QConfig in crl/planning/qlearning.py", code="bad_config")

    def epsilon(self, episode: int) -> float:
        """Exploration rate of the 0-based `episode`.

        >>> QConfig(epsilon_start=1.0, epsilon_end=0.1, epsilon_decay=0.5).epsilon(2)
        0.25
        """
        return max(self.epsilon_end, self.epsilon_start * self.epsilon_decay ** episode)


@dataclass(frozen=True)
class QResult:
    """One run, episode by episode (index i is episode i + 1).

    `greedy_optimal[i]` says whether the greedy policy after episode i + 1 reached a goal from
    the start in exactly `optimal_length` moves (any length when that is None); it is None for
    episodes that were not evaluated. `stable_episode` is the first evaluated episode from which
    every evaluation up to the end succeeded (None if the last one failed): the number of
    episodes of experience the agent needed. `final_moves` is the greedy plan after training
    (cut at `max_steps` or at the first repeated state); `final_length` is its length if it
    reaches a goal, else None. `invalid_reasons` counts the run's invalid moves by the
    simulator's reason ("wall", "edge", "locked", ...). `visits` and `bumps` count, over the
    first `visit_episodes` episodes, the cells the agent stood on and the cells it tried an
    invalid move from. `states` is how many (position, keys) states the run met.
    """

    config: QConfig
    optimal_length: int | None
    steps: tuple[int, ...]
    invalid: tuple[int, ...]
    reached: tuple[bool, ...]
    greedy_optimal: tuple[bool | None, ...]
    stable_episode: int | None
    final_moves: tuple[str, ...]
    final_length: int | None
    final_invalid: int
    invalid_reasons: dict[str, int]
    visits: dict[tuple[int, int], int]
    bumps: dict[tuple[int, int], int]
    states: int
    seconds: float = field(compare=False)
    blocked: tuple[int, ...] = ()  # per episode, the invalid moves into cells the world blocks

    @property
    def total_invalid(self) -> int:
        return sum(self.invalid)

    @property
    def total_steps(self) -> int:
        return sum(self.steps)

    @property
    def first_goal_episode(self) -> int | None:
        """The first episode (1-based) in which exploration stumbled onto a goal."""
        return next((i + 1 for i, hit in enumerate(self.reached) if hit), None)


def train(world, config: QConfig = QConfig(), *, optimal_length: int | None = None,
          progress: Progress | None = None) -> QResult:
    """Run Q-learning on `world` for `config.episodes` episodes and report what happened.

    `progress(done, total)` is called after every episode.

    >>> from crl.grid import World
    >>> world = World(width=4, height=1, walls=frozenset(), start=(0, 0), goals=frozenset({(3, 0)}))
    >>> run = train(world, QConfig(episodes=50), optimal_length=3)
    >>> run.final_moves, run.final_length, run.stable_episode is not None
    (('right', 'right', 'right'), 3, True)
    """
    began = time.perf_counter()
    memo = _Transitions(Simulator(world), world.goals, config.initial_q)
    nexts, reasons, values_of, at_goal, where = memo.nexts, memo.reasons, memo.values, memo.at_goal, memo.pos
    learn = memo.learn
    rng = random.Random(config.seed)
    uniform, below, choice = rng.random, rng.randrange, rng.choice
    alpha, gamma, max_steps = config.alpha, config.gamma, config.max_steps
    move_reward = -config.step_cost
    invalid_reward = -(config.step_cost + config.invalid_penalty)
    goal_reward = config.goal_reward
    eval_limit = max_steps if optimal_length is None else optimal_length
    actions = range(len(MOVE_ORDER))

    steps, invalid, reached, greedy_ok, blocked = [], [], [], [], []
    visits: dict[tuple[int, int], int] = {}
    bumps: dict[tuple[int, int], int] = {}
    why_invalid: dict[str, int] = {}

    for episode in range(config.episodes):
        epsilon = config.epsilon(episode)
        watch = episode < config.visit_episodes
        state = memo.start
        if watch:
            visits[where[state]] = visits.get(where[state], 0) + 1
        taken = bumped = into_blocked = 0
        done = at_goal[state]
        while not done and taken < max_steps:
            values = values_of[state]
            if uniform() < epsilon:
                action = below(len(MOVE_ORDER))
            else:
                best = max(values)
                ties = [a for a in actions if values[a] == best]
                action = ties[0] if len(ties) == 1 else choice(ties)
            following = nexts[state][action]
            if following < 0:
                following = learn(state, action)
            taken += 1
            reason = reasons[state][action]
            if reason is None:
                reward = move_reward
            else:
                reward = invalid_reward
                bumped += 1
                why_invalid[reason] = why_invalid.get(reason, 0) + 1
                into_blocked += reason == "blocked"
                if watch:
                    bumps[where[state]] = bumps.get(where[state], 0) + 1
            if at_goal[following]:
                # Entering a goal ends the episode: the target has no future term.
                target = reward + goal_reward
                done = True
            else:
                target = reward + gamma * max(values_of[following])
            values[action] += alpha * (target - values[action])
            state = following
            if watch:
                visits[where[state]] = visits.get(where[state], 0) + 1
        steps.append(taken)
        invalid.append(bumped)
        blocked.append(into_blocked)
        reached.append(done)
        number = episode + 1
        if number % config.eval_every == 0 or number == config.episodes:
            moves, hit, _bad = memo.greedy(eval_limit)
            greedy_ok.append(hit and (optimal_length is None or len(moves) == optimal_length))
        else:
            greedy_ok.append(None)
        if progress is not None:
            progress(number, config.episodes)

    final_moves, final_hit, final_invalid = memo.greedy(max_steps)
    return QResult(
        config=config,
        optimal_length=optimal_length,
        steps=tuple(steps),
        invalid=tuple(invalid),
        reached=tuple(reached),
        greedy_optimal=tuple(greedy_ok),
        stable_episode=stable_episode(greedy_ok),
        final_moves=tuple(final_moves),
        final_length=len(final_moves) if final_hit else None,
        final_invalid=final_invalid,
        invalid_reasons=dict(sorted(why_invalid.items())),
        visits=visits,
        bumps=bumps,
        states=len(memo.states),
        seconds=time.perf_counter() - began,
        blocked=tuple(blocked),
    )


class _Transitions:
    """The Q-table and the simulator's answers so far, over states numbered as first met.

    The simulator is deterministic, so its answer to (state, move) is asked once and kept:
    `nexts[s][a]` is the number of the state move `a` leads to from state `s` (-1 until
    tried) and `reasons[s][a]` why that move was invalid (None if it was valid). The agent still takes, pays for
    and counts every step; only the repeated question to the simulator is saved.
    `values[s]` is the row of Q-values of state `s`, all `initial` when it is first met.
    """

    def __init__(self, simulator, goals, initial: float):
        self.simulator = simulator
        self.goals = goals
        self.initial = initial
        self.number: dict = {}
        self.states: list = []
        self.pos: list[tuple[int, int]] = []
        self.at_goal: list[bool] = []
        self.values: list[list[float]] = []
        self.nexts: list[list[int]] = []
        self.reasons: list[list[str | None]] = []
        self.start = self.intern(simulator.reset())

    def intern(self, state) -> int:
        known = self.number.get(state)
        if known is not None:
            return known
        index = self.number[state] = len(self.states)
        self.states.append(state)
        self.pos.append(state.pos)
        self.at_goal.append(state.pos in self.goals)
        self.values.append([self.initial] * len(MOVE_ORDER))
        self.nexts.append([-1] * len(MOVE_ORDER))
        self.reasons.append([None] * len(MOVE_ORDER))
        return index

    def learn(self, state: int, action: int) -> int:
        """Ask the simulator where `action` leads from `state`, and remember the answer."""
        following, valid, reason = self.simulator.step(self.states[state], MOVE_ORDER[action])
        index = self.intern(following)
        self.nexts[state][action] = index
        self.reasons[state][action] = None if valid else (reason or "invalid")
        return index

    def greedy(self, limit: int) -> tuple[list[str], bool, int]:
        """Follow the greedy policy from the start: (moves, reached a goal, invalid moves).

        Ties go to the first move in `MOVE_ORDER` order, so no randomness is used. The run stops
        at a goal, after `limit` moves, or when a state repeats: policy and world are both
        deterministic, so a repeated state means the policy loops forever.
        """
        state = self.start
        seen = {state}
        moves: list[str] = []
        bad = 0
        while len(moves) < limit and not self.at_goal[state]:
            values = self.values[state]
            action = values.index(max(values))
            following = self.nexts[state][action]
            if following < 0:
                following = self.learn(state, action)
            moves.append(MOVE_ORDER[action])
            bad += self.reasons[state][action] is not None
            state = following
            if state in seen:
                break
            seen.add(state)
        return moves, self.at_goal[state], bad


def stable_episode(greedy_optimal: list[bool | None] | tuple[bool | None, ...]) -> int | None:
    """The first evaluated episode (1-based) from which every evaluation succeeds, or None.

    >>> stable_episode([False, True, None, False, True, None, True])
    5
    >>> stable_episode([True, False]) is None
    True
    """
    first = None
    for index in range(len(greedy_optimal) - 1, -1, -1):
        verdict = greedy_optimal[index]
        if verdict is None:
            continue
        if not verdict:
            break
        first = index + 1
    return first
