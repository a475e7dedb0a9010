"""The multi-agent baseline: independent tabular Q-learners, one per agent, with a joint reward.

Owns: `train_team` (one seeded run in `crl.grid.team.TeamSimulator`, collisions resolved by
leaving the colliding agents in place), `TeamQResult`, and `compare_team`, which sets the
centralised planner against runs over several seeds, with its table.
Does not own: the dynamics (the simulator's), the optimal makespan (the planner's).

Each agent learns its own table over its own state (cell, keys held, codes known) and its
own actions: the four moves, `wait`, and `tell N c` for every other agent N and code c of the
world. All agents get the joint reward: `-step_cost` per joint step (plus `invalid_penalty`
per invalid action and per collision), until every agent stands on a goal, which ends the
episode. The configuration is `QConfig` (crl/planning/qlearning.py), read the same way.
Invariant: a run is a pure function of (world, codes, goals, config, optimal makespan).
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass, field

from crl.grid import MOVES
from crl.grid.team import TeamSimulator
from crl.planning.qlearning import QConfig, stable_episode


@dataclass(frozen=True)
class TeamQResult:
    """One run; index i is episode i + 1. `greedy_optimal[i]`: whether the joint greedy policy
    after episode i + 1 brought every agent to a goal in the optimal makespan (None: not evaluated)."""

    config: QConfig
    optimal_makespan: int | None
    steps: tuple[int, ...]
    invalid: tuple[int, ...]
    collisions: tuple[int, ...]
    reached: tuple[bool, ...]
    greedy_optimal: tuple[bool | None, ...]
    stable_episode: int | None
    final_makespan: int | None
    seconds: float = field(compare=False)

    @property
    def total_invalid(self) -> int:
        return sum(self.invalid)

    @property
    def total_collisions(self) -> int:
        return sum(self.collisions)


def actions_of(agents: list[int], codes) -> tuple[str, ...]:
    """The actions every learner has: moves, wait, and a tell of each code to each other agent.

    >>> actions_of([1, 2], {"c"})[-2:]
    ('tell 1 c', 'tell 2 c')
    """
    return (*MOVES, "wait", *(f"tell {b} {c}" for b in agents for c in sorted(codes)))


def train_team(sim: TeamSimulator, config: QConfig = QConfig(), *, optimal_makespan: int | None = None) -> TeamQResult:
    started = time.perf_counter()
    rng = random.Random(config.seed)
    agents = sorted(sim.world.agents)
    actions = actions_of(agents, sim.codes)
    mine = {a: [i for i, act in enumerate(actions) if not act.startswith(f"tell {a} ")] for a in agents}
    tables: list[dict] = [{} for _ in agents]

    def row(i: int, key) -> list[float]:
        table = tables[i]
        if key not in table:
            table[key] = [config.initial_q] * len(actions)
        return table[key]

    def local(state, i: int):
        return state.positions[i], state.keys[i], state.known[i]

    def greedy(i: int, key, explore: float) -> int:
        choices = mine[agents[i]]
        if explore and rng.random() < explore:
            return rng.choice(choices)
        values = row(i, key)
        best = max(values[c] for c in choices)
        return rng.choice([c for c in choices if values[c] == best])

    steps, invalid, collisions, reached, verdicts = [], [], [], [], []
    for episode in range(config.episodes):
        epsilon = config.epsilon(episode)
        state = sim.reset()
        bad = crashes = 0
        done = False
        for step in range(config.max_steps):
            keys = [local(state, i) for i in range(len(agents))]
            chosen = [greedy(i, keys[i], epsilon) for i in range(len(agents))]
            state, wrong, crashed, _ = sim.step(state, {a: actions[c] for a, c in zip(agents, chosen)}, resolve=True)
            bad += len(wrong)
            crashes += len(crashed)
            done = sim.at_goals(state)
            reward = -config.step_cost - config.invalid_penalty * (len(wrong) + len(crashed)) \
                + (config.goal_reward if done else 0.0)
            for i in range(len(agents)):
                values = row(i, keys[i])
                future = 0.0 if done else config.gamma * max(row(i, local(state, i))[c] for c in mine[agents[i]])
                values[chosen[i]] += config.alpha * (reward + future - values[chosen[i]])
            if done:
                break
        steps.append(step + 1)
        invalid.append(bad)
        collisions.append(crashes)
        reached.append(done)
        if (episode + 1) % config.eval_every == 0 or episode + 1 == config.episodes:
            makespan = _greedy_makespan(sim, agents, actions, tables, mine, config.max_steps, local)
            verdicts.append(makespan is not None and (optimal_makespan is None or makespan == optimal_makespan))
        else:
            verdicts.append(None)
    final = _greedy_makespan(sim, agents, actions, tables, mine, config.max_steps, local)
    return TeamQResult(config, optimal_makespan, tuple(steps), tuple(invalid), tuple(collisions), tuple(reached),
                       tuple(verdicts), stable_episode(verdicts), final, time.perf_counter() - started)


def _greedy_makespan(sim, agents, actions, tables, mine, max_steps, local) -> int | None:
    """The makespan of the joint greedy policy from the start (ties: first action), or None."""
    state = sim.reset()
    seen = set()
    for step in range(max_steps):
        if sim.at_goals(state):
            return step
        if state in seen:
            return None
        seen.add(state)
        joint = {}
        for i, a in enumerate(agents):
            values = tables[i].get(local(state, i))
            choice = max(mine[a], key=lambda c: values[c]) if values else mine[a][0]
            joint[a] = actions[choice]
        state, *_ = sim.step(state, joint, resolve=True)
    return step + 1 if sim.at_goals(state) else None


@dataclass
class TeamComparison:
    label: str
    makespan: int | None
    sum_of_costs: int | None
    planner_seconds: float
    runs: list[TeamQResult]


def compare_team(plan, config: QConfig = QConfig(), seeds=(0, 1, 2, 3, 4), label: str = "") -> TeamComparison:
    """A solved TeamPlan against Q-learning runs, one per seed, in the simulator it was replayed in."""
    runs = [train_team(plan.simulator, _with_seed(config, seed), optimal_makespan=plan.makespan) for seed in seeds]
    return TeamComparison(label, plan.makespan, plan.sum_of_costs, plan.seconds, runs)


def _with_seed(config: QConfig, seed: int) -> QConfig:
    import dataclasses

    return dataclasses.replace(config, seed=seed)


def render_team_table(comparison: TeamComparison) -> str:
    runs = comparison.runs
    stable = [r.stable_episode for r in runs]
    finals = [r.final_makespan for r in runs]
    lines = [f"{comparison.label}: centralised planner against independent Q-learners ({len(runs)} seeds, "
             f"{runs[0].config.episodes} episodes each)",
             f"{'':28} {'planner':>12} {'Q-learning':>24}",
             f"{'invalid actions':28} {0:>12} {_spread([r.total_invalid for r in runs]):>24}",
             f"{'collisions':28} {0:>12} {_spread([r.total_collisions for r in runs]):>24}",
             f"{'episodes to a stable policy':28} {'0':>12} "
             f"{_spread([s for s in stable if s is not None]) + f' ({stable.count(None)} never)':>24}",
             f"{'makespan':28} {comparison.makespan:>12} "
             f"{', '.join('-' if f is None else str(f) for f in finals):>24}",
             f"{'seconds':28} {comparison.planner_seconds:>12.2f} {_spread([r.seconds for r in runs], 2):>24}"]
    return "\n".join(lines) + "\n"


def _spread(values, digits: int = 0) -> str:
    if not values:
        return "-"
    low, high = min(values), max(values)
    mean = sum(values) / len(values)
    return f"{mean:.{digits}f} ({low:.{digits}f}-{high:.{digits}f})"


def team_to_json(comparison: TeamComparison) -> dict:
    return {"label": comparison.label, "makespan": comparison.makespan, "sum_of_costs": comparison.sum_of_costs,
            "planner": {"invalid_actions": 0, "collisions": 0, "seconds": comparison.planner_seconds},
            "runs": [{"seed": run.config.seed, "episodes": run.config.episodes, "invalid_actions": run.total_invalid,
                      "collisions": run.total_collisions, "stable_episode": run.stable_episode,
                      "final_makespan": run.final_makespan, "seconds": run.seconds} for run in comparison.runs]}
