"""The swarm mission as a PettingZoo env (SwarmMission) and its Gymnasium view (CADQN-Mission-v0)."""

import itertools
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import cadqn_sb3
from cadqn_sb3.cli import main as cadqn_main
from cadqn_sb3.core import Action
from cadqn_sb3.envs.mission_rollout import fly, summarise
from cadqn_sb3.envs.swarm_mission import (
    CadqnMoves,
    SwarmMission,
    cadqn_actions,
    observation_fields,
)
from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.mission import run_mission
from cadqn_sb3.runtime.policies import load_policy_pair
from cadqn_sb3.runtime.trace import load_trace

ROOT = Path(__file__).resolve().parents[1]
SHORT = dict(n_robots=3, time_limit=30.0)


@pytest.fixture(scope="module")
def policies():
    return load_policy_pair()


def fly_cadqn(env: SwarmMission, policies, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    while env.agents:
        obs, *_ = env.step(cadqn_actions(policies, obs, env.config.grid_size))


# -- the PettingZoo API -----------------------------------------------------------------


def test_parallel_api():
    parallel_api_test(SwarmMission(**SHORT), num_cycles=100)


def test_parallel_seed():
    parallel_seed_test(lambda: SwarmMission(**SHORT), num_cycles=100)


def test_render_modes():
    render_test(lambda render_mode=None: parallel_to_aec(SwarmMission(n_robots=3, time_limit=10.0, render_mode=render_mode)))


def test_rgb_array_is_the_mission_picture():
    env = SwarmMission(**SHORT, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8 and frame.std() > 0


# -- CA-DQN through the env is `cadqn mission` -------------------------------------------


@pytest.mark.parametrize(
    "options, seed",
    [
        (dict(n_robots=3, safety=False), 1),
        (dict(n_robots=6, fail=((1, 8.0),)), 2),
        (dict(n_robots=4, noise=3.0, miss_prob=0.3), 5),
    ],
)
def test_cadqn_through_the_env_is_the_runtime_mission(policies, options, seed):
    cfg = MissionConfig(time_limit=60.0, **options)
    expected = run_mission(cfg, make_planner("cadqn", policies), seed)
    env = SwarmMission(cfg)
    fly_cadqn(env, policies, seed)
    got = env.mission.result()
    for name in ("t", "robots", "headings", "alive", "hale", "need"):
        np.testing.assert_array_equal(getattr(got.trace, name), getattr(expected.trace, name), err_msg=name)
    assert (got.success, got.completion_time, got.collisions, got.decisions) == (
        expected.success,
        expected.completion_time,
        expected.collisions,
        expected.decisions,
    )
    assert got.diagnostics == expected.diagnostics


def test_cadqn_through_the_env_reproduces_the_cadqn_mission_command(policies, tmp_path):
    trace_file = tmp_path / "mission.npz"
    assert cadqn_main(
        ["mission", "--robots", "3", "--seed", "4", "--time-limit", "40", "--safety", "off", "--trace", str(trace_file)]
    ) in (0, None)
    env = SwarmMission(n_robots=3, time_limit=40.0, safety=False)
    fly_cadqn(env, policies, 4)
    command, ours = load_trace(trace_file), env.mission.recorder.trace()
    np.testing.assert_array_equal(ours.robots, command.robots)
    np.testing.assert_array_equal(ours.alive, command.alive)


# -- actions, agents, rewards ------------------------------------------------------------


def first_masked(env: SwarmMission, infos: dict) -> tuple[str, int] | None:
    for agent, info in infos.items():
        unavailable = np.flatnonzero(info["action_mask"] == 0)
        if unavailable.size:
            return agent, int(unavailable[0])
    return None


def test_a_masked_move_is_a_stay():
    played, stayed = SwarmMission(**SHORT), SwarmMission(**SHORT)
    _, infos = played.reset(seed=3)
    stayed.reset(seed=3)
    found = None
    for _ in range(30):
        found = first_masked(played, infos)
        if found:
            break
        moves = {a: int(Action.STAY) for a in played.agents}
        _, _, _, _, infos = played.step(moves)
        stayed.step(moves)
    assert found is not None, "no masked move in 30 decisions"
    agent, move = found
    moves = {a: int(Action.STAY) for a in played.agents}
    played.step(moves | {agent: move})
    stayed.step(moves)
    np.testing.assert_array_equal(played.mission.robots.position, stayed.mission.robots.position)


@pytest.mark.parametrize("bad", [5, -1, 2.5, "LEFT", None])
def test_an_action_outside_the_space_is_refused(bad):
    env = SwarmMission(**SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="robot_0 must be in Discrete"):
        env.step({a: (bad if a == "robot_0" else 4) for a in env.agents})


def test_missing_actions_step_before_reset_and_after_the_end_are_refused():
    env = SwarmMission(n_robots=3, time_limit=2.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        env.step({"robot_0": 4})
    while env.agents:
        env.step({a: 4 for a in env.agents})
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({a: 4 for a in env.possible_agents})


def test_a_failed_robot_leaves_the_agents():
    env = SwarmMission(n_robots=3, time_limit=10.0, fail=((1, 2.0),))
    env.reset(seed=0)
    ended = None
    while env.agents:
        _, _, terms, _truncs, _ = env.step({a: 4 for a in env.agents})
        if "robot_1" in terms and terms["robot_1"] and ended is None:
            ended = env.mission.time
        if ended is not None:
            assert "robot_1" not in env.agents
    assert ended == pytest.approx(2.0)


def test_rewards_count_visits_close_approaches_and_time(policies):
    env = SwarmMission(n_robots=3, time_limit=60.0, safety=False)
    obs, _ = env.reset(seed=1)
    total = 0.0
    while env.agents:
        obs, rewards, *_ = env.step(cadqn_actions(policies, obs, 5))
        total += sum(rewards.values())
    m = env.mission
    expected = len(m.targets.visits) - 2 * m.collisions - 0.01 * 3 * m.time
    assert total == pytest.approx(expected)


def test_the_shared_reward_is_the_teams(policies):
    env = SwarmMission(n_robots=3, time_limit=60.0, safety=False, shared_reward=True)
    obs, _ = env.reset(seed=1)
    total = 0.0
    while env.agents:
        obs, rewards, *_ = env.step(cadqn_actions(policies, obs, 5))
        assert len(set(rewards.values())) == 1
        total += next(iter(rewards.values()))
    m = env.mission
    assert total == pytest.approx(len(m.targets.visits) - m.collisions - 0.01 * m.time)


def test_the_mission_ends_with_every_agent_terminated_on_success(policies):
    env = SwarmMission(n_robots=3, n_targets=3, area=(40.0, 40.0))
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, _, terms, truncs, _ = env.step(cadqn_actions(policies, obs, 5))
    assert env.mission.completion is not None
    assert all(terms.values()) and not any(truncs.values())


# -- the observation ---------------------------------------------------------------------


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), moves=st.lists(st.integers(0, 4), min_size=1, max_size=8))
def test_observations_hold_the_robot_its_mask_and_one_state(seed, moves):
    env = SwarmMission(n_robots=4, time_limit=20.0)
    f = env.fields
    obs, infos = env.reset(seed=seed)
    for move in moves:
        for agent, vec in obs.items():
            assert env.observation_space(agent).contains(vec)
            np.testing.assert_array_equal(vec[f["action_mask"]], infos[agent]["action_mask"])
            assert not np.any(infos[agent]["allowed"] & ~infos[agent]["action_mask"].astype(bool))
            assert vec[f["action_mask"]][Action.STAY] == 1
            assert vec[f["grid_own"]].sum() in (0, 1)
            conflict = vec[f["conflict"]][0] == 1
            assert conflict == infos[agent]["conflict"]
            assert not (conflict and np.any(vec[f["free_state"]])) and not (not conflict and np.any(vec[f["conflict_state"]]))
        if not env.agents:
            break
        obs, _, _, _, infos = env.step({a: move for a in env.agents})


def test_observation_fields_tile_the_vector():
    f = observation_fields(5)
    spans = sorted((s.start, s.stop) for s in f.values())
    assert spans[0][0] == 0 and all(a[1] == b[0] for a, b in itertools.pairwise(spans))
    assert spans[-1][1] == 5 * 25 + 1 + 12 + 2 + 5 == SwarmMission(n_robots=2).observation_space("robot_0").shape[0]


def test_cadqn_moves_hold_a_robot_without_a_node(policies):
    empty = np.zeros((1, observation_fields(5)["action_mask"].stop), dtype=np.float32)
    assert CadqnMoves(policies, 5)(empty).tolist() == [int(Action.STAY)]


# -- bad constructor arguments -----------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n_robots=0), "n_robots"),
        (dict(robots=3), "unknown mission option"),
        (dict(safety="yes"), "safety"),
        (dict(planner="coalition"), "planner must be 'cadqn'"),
        (dict(render_mode="ansi"), "render_mode"),
        (dict(shared_reward=1), "shared_reward"),
        (dict(config="small"), "config must be a MissionConfig"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SwarmMission(**kwargs)


# -- the Gymnasium view ------------------------------------------------------------------


def test_the_single_agent_view_passes_both_checkers():
    gym_check_env(gym.make(cadqn_sb3.MISSION_ENV_ID, **SHORT).unwrapped)
    sb3_check_env(gym.make(cadqn_sb3.MISSION_ENV_ID, **SHORT))


def test_the_single_agent_view_drives_teammates_with_the_settable_policy():
    seen = []

    def stay(observations):
        seen.append(observations.shape)
        return np.full(len(observations), int(Action.STAY))

    env = gym.make(cadqn_sb3.MISSION_ENV_ID, robot=1, teammates=stay, n_robots=3, time_limit=5.0)
    _, info = env.reset(seed=0)
    assert info["robot"] == 1
    done = False
    while not done:
        mask = env.unwrapped.action_masks()
        _, reward, term, trunc, info = env.step(int(np.flatnonzero(mask)[-1]))
        assert isinstance(reward, float)
        done = term or trunc
    assert trunc and info["is_success"] is False
    assert seen and all(shape == (2, env.observation_space.shape[0]) for shape in seen)


def test_the_single_agent_view_refuses_bad_arguments():
    with pytest.raises(ValueError, match=r"robot must be an integer in 0\.\.2"):
        gym.make(cadqn_sb3.MISSION_ENV_ID, robot=3, n_robots=3)
    with pytest.raises(ValueError, match="teammates must be a callable"):
        gym.make(cadqn_sb3.MISSION_ENV_ID, teammates="cadqn", n_robots=3)
    env = gym.make(cadqn_sb3.MISSION_ENV_ID, **SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="Discrete"):
        env.step(7)


# -- rollouts and the worked examples ----------------------------------------------------


def test_fly_and_summarise(policies):
    env = SwarmMission(n_robots=3, n_targets=3, area=(40.0, 40.0))
    rows = [fly(env, lambda obs: cadqn_actions(policies, obs, 5), s) for s in (0, 1)]
    summary = summarise(rows)
    assert summary["missions"] == 2 and summary["complete"] == 1.0
    assert summary["mean_time_s"] == pytest.approx(np.mean([r["time_s"] for r in rows]))
    assert summarise([])["complete"] is None


@pytest.mark.slow
def test_the_supersuit_ppo_example_trains_and_scores(tmp_path):
    out = tmp_path / "ppo"
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "ppo_swarm_mission.py"),
            "--steps",
            "600",
            "--envs",
            "2",
            "--eval-seeds",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"},
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert "cadqn  complete" in run.stdout and (out / "ppo.zip").is_file() and (out / "summary.json").is_file()
    assert len((out / "missions.csv").read_text().splitlines()) == 3  # header + one mission per planner


def test_maskable_ppo_trains_through_rl_zoo(tmp_path):
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "cadqn_sb3.training.zoo",
            "train",
            "--algo",
            "ppo_mask",
            "--env",
            cadqn_sb3.MISSION_ENV_ID,
            "--gym-packages",
            "cadqn_sb3",
            "-conf",
            str(ROOT / "zoo_configs" / "ppo_mask.yml"),
            "--env-kwargs",
            "n_robots:3",
            "time_limit:20.0",
            "-n",
            "512",
            "-f",
            str(tmp_path / "logs"),
            "--num-threads",
            "1",
            "--eval-freq",
            "-1",
            "-params",
            "n_steps:128",
            "batch_size:64",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"},
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert (tmp_path / "logs" / "ppo_mask" / f"{cadqn_sb3.MISSION_ENV_ID}_1" / f"{cadqn_sb3.MISSION_ENV_ID}.zip").is_file()


def test_the_zoo_entry_point_names_its_commands():
    run = subprocess.run([sys.executable, "-m", "cadqn_sb3.training.zoo", "fly"], capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and "train|enjoy" in run.stderr


def supersuit_vec_env(env):
    """``env`` as SB3 trains it through SuperSuit, failed robots given zeros (black_death_v3)."""
    import supersuit as ss

    vec = ss.pettingzoo_env_to_vec_env_v1(ss.black_death_v3(env))
    return ss.concat_vec_envs_v1(vec, 1, num_cpus=0, base_class="stable_baselines3")


class EndRecordingMission(SwarmMission):
    """A SwarmMission that records how each of its missions ended (time, completion)."""

    def __init__(self, **options):
        super().__init__(**options)
        self.ends: list[tuple[float, float | None]] = []

    def step(self, actions):
        out = super().step(actions)
        if actions and self.mission.done:
            self.ends.append((self.mission.time, self.mission.completion))
        return out


@pytest.mark.parametrize("end", ["time limit", "every target neutralised"])
def test_supersuit_with_a_failing_robot_runs_missions_to_their_end_and_resets(end, policies):
    options = {"time_limit": 8.0} if end == "time limit" else {"n_targets": 1, "time_limit": 120.0}
    vec = supersuit_vec_env(EndRecordingMission(n_robots=3, area=(30.0, 30.0), fail=((1, 2.0),), **options))
    env = vec.venv.vec_envs[0].par_env.unwrapped  # SuperSuit steps a copy of it
    moves = CadqnMoves(policies, env.config.grid_size)
    obs, steps = vec.reset(), 0
    while len(env.ends) < 2:
        obs, rewards, dones, infos = vec.step(moves(obs))
        steps += 1
        assert steps < 2000, "the episode never ended"
        if dones.all():
            assert all("terminal_observation" in info for info in infos)
            time, completion = env.ends[-1]
            assert (completion is None and time == pytest.approx(8.0)) if end == "time limit" else completion is not None
        elif env.mission.time > 2.0:
            assert not obs[1].any() and rewards[1] == 0.0  # the failed robot's zeros
    assert dones.all() or vec.step(moves(obs))[2].all()  # the episode ended there (SuperSuit 3.11: one step later)


def test_a_mission_without_agents_steps_on_nothing_and_refuses_actions():
    env = SwarmMission(n_robots=3, time_limit=2.0)
    env.reset(seed=0)
    while env.agents:
        env.step({a: 4 for a in env.agents})
    assert env.step({}) == ({}, {}, {}, {}, {})
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({"robot_0": 4})
