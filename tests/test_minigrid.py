"""MiniGrid planned by crl, against the real env: plans execute, are optimal, and their proofs check.

The optimum is an independent breadth-first search written here over MiniGrid's own state (agent position and
direction, carried object, the grid's encoding: door states and objects' places), driven by the env's own `step`
on deep copies of the env; it knows nothing of crl's rules or of its encoding of states.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import pytest

import crl
from crl import checker
from crl.envs import minigrid as mg
from crl.errors import CrlError

try:
    import gymnasium  # noqa: F401
    import minigrid  # noqa: F401
    HAVE_EXTRA = True
except ImportError:
    HAVE_EXTRA = False
needs_extra = pytest.mark.skipif(not HAVE_EXTRA, reason="the minigrid extra is not installed: "
                                                        "pip install 'crl[minigrid]'")

IMMUTABLE = ("wall", "goal", "lava", "floor")


def env_of(env_id: str, seed: int, **kwargs):
    env = mg.make(env_id, **kwargs)
    env.reset(seed=seed)
    return env


def state_key(u) -> tuple:
    carrying = None if u.carrying is None else (u.carrying.type, u.carrying.color)
    return tuple(int(v) for v in u.agent_pos), int(u.agent_dir), carrying, u.grid.encode().tobytes()


def bfs_optimum(env, limit: int = 200) -> int | None:
    """The fewest actions after which the env's own `step` ends the episode with a reward, or None.

    Every action is tried from every state on a deep copy of the env. The copies share what `step` never changes
    (spaces, the random generator, walls, goals, lava), and the observation is not generated: neither affects the
    next state.
    """
    u = env.unwrapped
    memo = {id(v): v for k, v in vars(u).items() if k not in ("grid", "carrying", "agent_pos", "agent_dir", "obj",
                                                              "door", "step_count", "target_pos")}
    for obj in u.grid.grid:
        if obj is not None and obj.type in IMMUTABLE:
            memo[id(obj)] = obj
    root = copy.deepcopy(u, dict(memo))
    root.gen_obs = lambda: None
    seen = {state_key(root)}
    frontier = [root]
    for depth in range(1, limit + 1):
        following = []
        for state in frontier:
            for action in range(len(mg.ACTIONS)):
                child = copy.deepcopy(state, dict(memo))
                _, reward, terminated, _, _ = child.step(action)
                if terminated:
                    if reward > 0:
                        return depth
                    continue
                key = state_key(child)
                if key not in seen:
                    seen.add(key)
                    following.append(child)
        if not following:
            return None
        frontier = following
    return None


CASES = ([("MiniGrid-DoorKey-5x5-v0", s) for s in range(20)]
         + [("MiniGrid-Unlock-v0", s) for s in range(8)]
         + [("MiniGrid-GoToObject-6x6-N2-v0", s) for s in range(10)]
         + [("MiniGrid-GoToDoor-5x5-v0", s) for s in range(8)]
         + [("MiniGrid-Fetch-5x5-N2-v0", s) for s in range(10)]
         + [("MiniGrid-SimpleCrossingS9N1-v0", s) for s in range(10)]
         + [("MiniGrid-LavaCrossingS9N1-v0", s) for s in range(10)]
         + [("MiniGrid-MultiRoom-N2-S4-v0", s) for s in range(10)]
         + [("MiniGrid-KeyCorridorS3R1-v0", s) for s in range(10)]
         + [("MiniGrid-UnlockPickup-v0", s) for s in range(3)])


@needs_extra
@pytest.mark.parametrize("env_id, seed", CASES, ids=[f"{e[9:]}-{s}" for e, s in CASES])
def test_plan_is_optimal_executes_and_checks(env_id, seed):
    env = env_of(env_id, seed)
    optimum = bfs_optimum(env)
    result = mg.plan(env)
    assert result.solvable == (optimum is not None)
    if optimum is None:
        return
    assert result.length == optimum
    episode = mg.execute(env, result)
    assert episode.terminated and episode.reward > 0, mg.describe(episode, seed)
    assert episode.unchanged == []
    assert len(result.steps) == len(result.states)      # one state before each action
    verdict = checker.check(json.dumps(result.proof.to_json()))
    assert verdict.valid and verdict.constructive, verdict.message


MIDWAY = [(env_id, s) for env_id in ("MiniGrid-DoorKey-5x5-v0", "MiniGrid-KeyCorridorS3R1-v0", "MiniGrid-Unlock-v0",
                                     "MiniGrid-BlockedUnlockPickup-v0") for s in range(4)]


def walk(env, seed: int, changes: int = 40) -> None:
    """Random actions that change the state and do not end the episode (`done` excluded), so that a plan starts
    holding an object, with doors open or closed again and objects moved."""
    import random

    u = env.unwrapped
    rng = random.Random(seed)
    changed = 0
    while changed < changes:
        action = rng.choice([a for a in range(len(mg.ACTIONS)) if mg.ACTIONS[a] != "done"])
        trial = copy.deepcopy(u)
        before = state_key(trial)
        if not trial.step(action)[2] and state_key(trial) != before:
            u.step(action)
            changed += 1


@needs_extra
@pytest.mark.parametrize("env_id, seed", MIDWAY, ids=[f"{e[9:]}-{s}" for e, s in MIDWAY])
def test_plans_from_midway_states_are_optimal_and_execute(env_id, seed):
    env = env_of(env_id, seed)
    walk(env, seed)
    optimum = bfs_optimum(env) if env_id != "MiniGrid-BlockedUnlockPickup-v0" else None  # too slow to search
    result = mg.plan(env)
    assert result.solvable
    if optimum is not None:
        assert result.length == optimum
    episode = mg.execute(env, result)
    assert episode.success and episode.unchanged == []


@needs_extra
def test_the_midway_states_hold_objects_and_have_doors_open():
    starts, moved = [], 0
    for env_id, seed in MIDWAY:
        env = env_of(env_id, seed)
        fresh = mg.read(env).start
        walk(env, seed)
        starts.append(mg.read(env).start)
        moved += starts[-1][4] != fresh[4]
    assert any(start[3] for start in starts)                         # carrying
    assert any(start[5] & 3 == 3 for start in starts)                # a door open
    assert any(start[5] & 3 == 2 for start in starts)                # a door unlocked and closed again
    assert moved >= len(MIDWAY) // 2                                 # objects moved


@needs_extra
def test_an_unsolvable_state_is_reported_as_such():
    env = env_of("MiniGrid-DoorKey-5x5-v0", 0)
    u = env.unwrapped
    key = next(i for i, obj in enumerate(u.grid.grid) if obj is not None and obj.type == "key")
    u.grid.set(key % u.width, key // u.width, None)
    assert bfs_optimum(env) is None
    result = mg.plan(env)
    assert not result.solvable and "no sequence of actions accomplishes the mission" in result.explanation


def test_crl_imports_without_the_extra_and_names_it_when_used():
    code = ("import sys; sys.modules['minigrid'] = None; import crl, crl.envs.minigrid as mg\n"
            "try:\n    mg.make('MiniGrid-DoorKey-5x5-v0')\nexcept crl.CrlError as exc:\n    print(exc.code, exc.hint)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split()[0] == "missing_extra" and "pip install 'crl[minigrid]'" in out


@needs_extra
@pytest.mark.parametrize("env_id, name", [("MiniGrid-Dynamic-Obstacles-5x5-v0", "DynamicObstaclesEnv"),
                                          ("MiniGrid-ObstructedMaze-1Dlh-v0", "ObstructedMaze_1Dlhb"),
                                          ("MiniGrid-RedBlueDoors-6x6-v0", "RedBlueDoorEnv")])
def test_an_unsupported_mission_is_a_clear_error_naming_it(env_id, name):
    with pytest.raises(CrlError) as info:
        mg.plan(env_of(env_id, 0))
    assert info.value.code == "unsupported_mission" and name in str(info.value)


@needs_extra
def test_an_unknown_env_id_is_a_clear_error():
    with pytest.raises(CrlError) as info:
        mg.make("MiniGrid-NoSuchThing-v0")
    assert info.value.code == "unknown_env" and "MiniGrid-NoSuchThing-v0" in str(info.value)


@needs_extra
def test_env_strings_enter_as_facts_never_as_rules():
    programs = [mg.read(env_of(env_id, 1)).program()
                for env_id in ("MiniGrid-DoorKey-5x5-v0", "MiniGrid-Fetch-5x5-N2-v0")]
    shipped = crl.parse(mg.dynamics_source(), mg.DYNAMICS_NAME)
    assert {_digest(p) for p in programs} == {_digest(shipped)}
    assert programs[1].facts["target"] and programs[0].facts.get("target", set()) == set()


def _digest(program) -> str:
    from crl.proof import program_digest

    return program_digest(program)


@needs_extra
def test_toggle_names_the_key_and_the_action_that_picked_it_up():
    result = mg.plan(env_of("MiniGrid-DoorKey-5x5-v0", 2))
    toggle = next(s for s in result.steps if s.action == "toggle")
    assert toggle.reason.startswith("the yellow door ahead is locked; carrying the yellow key since action ")
    since = int(toggle.reason.split("since action ")[1].split(":")[0])
    assert result.steps[since - 1].action == "pickup" and "yellow key" in result.steps[since - 1].reason
    assert all(s.rule.endswith(")") and "crl/envs/minigrid.crl:" in s.rule for s in result.steps)


@needs_extra
@pytest.mark.parametrize("env_id", ["MiniGrid-DoorKey-6x6-v0", "MiniGrid-KeyCorridorS3R1-v0"])
def test_the_agent_in_a_gymnasium_loop_solves_episodes_and_replans_after_a_detour(env_id):
    env = mg.make(env_id)
    agent = mg.ConstructiveAgent(env)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for t in range(env.unwrapped.max_steps):
            action = agent.act(obs)
            if seed == 2 and t == 1:
                action = mg.ACTIONS.index("left") if agent.plan.actions[1] != "left" else mg.ACTIONS.index("right")
            obs, reward, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        assert terminated and reward > 0
    assert agent.plans_made == 4  # one per episode, and one after the detour


@needs_extra
def test_the_report_of_one_seed_writes_a_proof_that_checks_and_a_gif(tmp_path):
    proof, gif = tmp_path / "proof.json", tmp_path / "plan.gif"
    text, ok = crl.api.minigrid("MiniGrid-DoorKey-5x5-v0", [1], proof=str(proof), render=str(gif), optimum=True)
    assert ok and "terminated True" in text and "WG" in text.splitlines()[0]
    length = int(text.split("total: ")[1].split(" actions")[0])
    assert f"optimum by breadth-first search over MiniGrid's state: {length} actions" in text
    assert crl.check(proof.read_text()).valid
    from PIL import Image

    assert Image.open(gif).n_frames == length + 1


@needs_extra
def test_the_report_of_many_seeds_counts_successes_and_optima():
    text, ok = crl.api.minigrid("MiniGrid-GoToDoor-5x5-v0", "0-4", optimum=True)
    assert ok and "solved 5/5 (100%)" in text
    assert "optimal (equal to a breadth-first search over MiniGrid's state): 5/5" in text


@pytest.mark.parametrize("text, seeds", [("7", [7]), ("0-3", [0, 1, 2, 3]), ("1,4,9-10", [1, 4, 9, 10])])
def test_seeds_are_read_from_ranges_and_lists(text, seeds):
    assert mg.parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["", "a", "3-1", "1-", "-2"])
def test_bad_seeds_are_a_usage_error(text):
    with pytest.raises(CrlError, match="bad seeds"):
        mg.parse_seeds(text)


@needs_extra
def test_q_learning_in_the_real_env_learns_no_shorter_plan_than_the_planner_and_wastes_actions():
    from crl.envs import minigrid_qlearning as q

    comparison = q.compare("MiniGrid-Empty-5x5-v0", 0, seeds=1, config=q.QConfig(episodes=60))
    run = comparison.runs[0]
    optimum = bfs_optimum(env_of("MiniGrid-Empty-5x5-v0", 0))
    assert run.final_success and run.final_length == comparison.plan.length == optimum
    assert run.stable_episode is not None and run.frames_to_stable == sum(run.frames[:run.stable_episode])
    assert sum(run.useless) > 0 and comparison.episode.unchanged == []
    table = comparison.table()
    assert f"optimum {comparison.plan.length} actions" in table and "1/1 runs stable" in table


@needs_extra
def test_the_command_plans_executes_and_writes_a_proof_crl_check_accepts(tmp_path, capsys):
    from crl.cli import main

    proof = tmp_path / "proof.json"
    assert main(["minigrid", "MiniGrid-Unlock-v0", "--seed", "3", "-o", str(proof)]) == 0
    out = capsys.readouterr().out
    assert "terminated True" in out and "toggle: the" in out
    assert main(["check", str(proof)]) == 0 and capsys.readouterr().out.startswith("valid")
    assert main(["minigrid", "MiniGrid-Dynamic-Obstacles-5x5-v0"]) == 2
    assert "unsupported_mission" in capsys.readouterr().err
    assert main(["compare", "--minigrid", "MiniGrid-Empty-5x5-v0", "--seeds", "1", "--episodes", "20"]) == 0
    assert "| each action justified" in capsys.readouterr().out
