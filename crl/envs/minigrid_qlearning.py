"""The Q-learning baseline in a real MiniGrid env, against the constructive planner: `crl compare --minigrid`.

Owns: `QConfig`, `train` (one seeded run of tabular epsilon-greedy Q-learning in the env, through MiniGrid's
`FullyObsWrapper` and in its own action space), `Comparison` and its table.
Does not own: the env's dynamics (its `step` decides everything), the optimum (the planner's plan length, which the
tests hold equal to a breadth-first search over MiniGrid's state), the planner itself (crl.envs.minigrid).

The agent's state is the wrapper's full observation (the grid's encoding with the agent and its direction; a carried
object is the one missing from the grid). Rewards: the env's own reward minus `step_cost` per action, and
`fail_penalty` when an episode ends without a reward (lava, a wrong object, `done` or `toggle` where the mission
forbids them), so that with values starting at 0 the agent explores optimistically and cannot prefer dying to
walking. A run is a function of (env id, env seed, config): randomness comes from one `random.Random(config.seed)`.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass

from crl.envs import minigrid as mg
from crl.errors import UsageError
from crl.planning.qlearning import stable_episode


@dataclass(frozen=True)
class QConfig:
    """Hyper-parameters of one run. Epsilon for episode i (0-based) is max(epsilon_end, epsilon_start * decay**i)."""

    episodes: int = 300
    alpha: float = 1.0              # the env is deterministic once seeded
    gamma: float = 0.99
    epsilon_start: float = 0.1
    epsilon_end: float = 0.01
    epsilon_decay: float = 0.99
    step_cost: float = 1.0
    fail_penalty: float = 100.0
    seed: int = 0

    def epsilon(self, episode: int) -> float:
        return max(self.epsilon_end, self.epsilon_start * self.epsilon_decay ** episode)


@dataclass(frozen=True)
class QResult:
    """One run, episode by episode. `useless[i]` counts the actions of episode i + 1 that changed nothing or ended
    the episode without a reward; `greedy_optimal[i]` whether the greedy policy after it is rewarded in the optimal
    number of actions; `stable_episode` the first episode from which that holds to the end (None if not at the end).
    """

    config: QConfig
    optimal_length: int
    frames: tuple[int, ...]
    useless: tuple[int, ...]
    greedy_optimal: tuple[bool, ...]
    stable_episode: int | None
    final_success: bool
    final_length: int | None
    states: int
    seconds: float

    @property
    def frames_to_stable(self) -> int | None:
        return None if self.stable_episode is None else sum(self.frames[:self.stable_episode])


def _key(obs) -> bytes:
    return obs["image"].tobytes()


def train(env_id: str, env_seed: int, optimal_length: int, config: QConfig = QConfig()) -> QResult:
    """Q-learning in the env `env_id` reset with `env_seed` before every episode (one layout, learned by trial)."""
    from minigrid.wrappers import FullyObsWrapper

    began = time.perf_counter()
    env, probe = FullyObsWrapper(mg.make(env_id)), FullyObsWrapper(mg.make(env_id))
    rng = random.Random(config.seed)
    n = len(mg.ACTIONS)
    values: dict[bytes, list[float]] = {}
    frames, useless, greedy_ok = [], [], []

    def row(key: bytes) -> list[float]:
        found = values.get(key)
        if found is None:
            found = values[key] = [0.0] * n
        return found

    for episode in range(config.episodes):
        epsilon = config.epsilon(episode)
        obs, _ = env.reset(seed=env_seed)
        key, taken, wasted, done = _key(obs), 0, 0, False
        while not done:
            q = row(key)
            if rng.random() < epsilon:
                action = rng.randrange(n)
            else:
                best = max(q)
                action = rng.choice([a for a in range(n) if q[a] == best])
            obs, reward, terminated, truncated, _ = env.step(action)
            taken += 1
            following = _key(obs)
            failed = terminated and reward <= 0
            wasted += failed or (following == key and not terminated)
            target = reward - config.step_cost - (config.fail_penalty if failed else 0.0)
            if not terminated:
                target += config.gamma * max(row(following))
            q[action] += config.alpha * (target - q[action])
            key, done = following, terminated or truncated
        frames.append(taken)
        useless.append(wasted)
        success, length = _greedy(probe, env_seed, values, optimal_length)
        greedy_ok.append(success and length == optimal_length)
    success, length = _greedy(probe, env_seed, values, None)
    return QResult(config, optimal_length, tuple(frames), tuple(useless), tuple(greedy_ok), stable_episode(greedy_ok),
                   success, length if success else None, len(values), time.perf_counter() - began)


def _greedy(env, env_seed: int, values: dict, limit: int | None) -> tuple[bool, int]:
    """Follow the greedy policy (ties to the first action) until a reward, the episode's end, `limit` actions, or a
    repeated state (the policy then loops: env and policy are deterministic)."""
    obs, _ = env.reset(seed=env_seed)
    key, seen, taken = _key(obs), set(), 0
    while limit is None or taken < limit:
        seen.add(key)
        q = values.get(key)
        action = 0 if q is None else q.index(max(q))
        obs, reward, terminated, truncated, _ = env.step(action)
        taken += 1
        if terminated or truncated:
            return terminated and reward > 0, taken
        key = _key(obs)
        if key in seen:
            break
    return False, taken


@dataclass
class Comparison:
    env_id: str
    env_seed: int
    plan: mg.MinigridPlan
    episode: mg.Episode
    runs: list[QResult]

    def table(self) -> str:
        runs, k = self.runs, len(self.runs)
        stable = [r for r in runs if r.stable_episode is not None]

        def mean(values, digits: int = 0) -> str:
            values = list(values)
            return f"{sum(values) / len(values):.{digits}f}" if values else "-"

        rows = [
            ("actions that change nothing or end the episode unrewarded", str(len(self.episode.unchanged)),
             f"{mean(sum(r.useless) for r in runs)} per run"),
            ("episodes to a stable optimal policy", "0 (plans before acting)",
             f"{mean(r.stable_episode for r in stable)} ({len(stable)}/{k} runs stable)"),
            ("frames (env steps) to a stable optimal policy", "0",
             f"{mean(r.frames_to_stable for r in stable)}"),
            ("frames of experience in all", "0", f"{mean(sum(r.frames) for r in runs)} per run"),
            ("final policy rewarded", "yes" if self.episode.success else "no",
             f"{sum(r.final_success for r in runs)}/{k} runs"),
            ("actions of the final policy", f"{self.plan.length} (optimal)",
             ", ".join(str(r.final_length) if r.final_length is not None else "-" for r in runs)),
            ("states met", str(self.plan.derived) + " derived", f"{mean(r.states for r in runs)} per run"),
            ("wall time", f"{self.plan.seconds:.3f} s", f"{mean((r.seconds for r in runs), 2)} s per run"),
            ("each action justified", "yes, by a proof crl check accepts", "no"),
        ]
        header = ("measure", "constructive planner", f"Q-learning ({k} seeds x {runs[0].config.episodes} episodes)")
        widths = [max(len(r[i]) for r in rows + [header]) for i in range(3)]

        def line(cells) -> str:
            return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"

        title = (f"{self.env_id} seed {self.env_seed}: {self.plan.instance.mission_text!r}, "
                 f"optimum {self.plan.length} actions")
        rule = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
        return "\n".join([title, "", line(header), rule] + [line(r) for r in rows]) + "\n"


def compare(env_id: str, env_seed: int = 0, seeds: int = 3, config: QConfig = QConfig()) -> Comparison:
    """The planner once, and Q-learning with exploration seeds 0..seeds-1, in the env reset with `env_seed`."""
    env = mg.make(env_id)
    env.reset(seed=env_seed)
    result = mg.plan(env)
    if not result.solvable:
        raise UsageError(f"{env_id} seed {env_seed}: {result.explanation}", code="unsolvable")
    episode = mg.execute(env, result)
    runs = [train(env_id, env_seed, result.length, QConfig(**{**config.__dict__, "seed": s})) for s in range(seeds)]
    return Comparison(env_id, env_seed, result, episode, runs)
