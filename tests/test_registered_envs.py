"""The env contract every registered CADQN Gymnasium env keeps: checkers, same-seed determinism,
render modes, truncation, pickling, actions and masks. Each test runs over the table below."""

import contextlib
import io
import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import load_env_creator
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import cadqn_sb3
from cadqn_sb3.core import Action

CONFLICT = cadqn_sb3.CONFLICT_ENV_ID
FREE = cadqn_sb3.CONFLICT_FREE_ENV_ID
S = int(Action.STAY)

# (env id, constructor kwargs, registered step limit)
CASES = [
    (CONFLICT, {}, 20),
    (CONFLICT, {"n_robots": 2}, 20),
    (CONFLICT, {"n_robots": 3}, 20),
    (CONFLICT, {"n_robots": 4}, 20),
    (CONFLICT, {"n_robots": [2, 3, 4]}, 20),
    (CONFLICT, {"n_robots": 3, "obs_mode": "extended"}, 20),
    (CONFLICT, {"n_robots": [2, 3, 4], "obs_mode": "extended"}, 20),
    (CONFLICT, {"n_robots": 4, "obs_mode": "paper"}, 20),
    (FREE, {}, 40),
    (FREE, {"grid_size": 5}, 40),
    (FREE, {"grid_size": 2}, 40),
    (FREE, {"grid_size": 3, "n_masked": 2}, 40),
    (FREE, {"grid_size": (3, 7), "n_masked": 5}, 40),
    (FREE, {"grid_size": (7, 3)}, 40),
    (FREE, {"n_masked": 3}, 40),
    (FREE, {"n_masked": 4}, 40),
    (FREE, {"n_masked": 6}, 40),
    (FREE, {"grid_size": 4, "n_masked": 14}, 40),  # every node but start and target masked
]
ENV_IDS = sorted({env_id for env_id, _, _ in CASES})
LIMITS = {env_id: limit for env_id, _, limit in CASES}


def case_id(case):
    env_id, kwargs, _ = case
    return env_id.removeprefix("CADQN-") + ":" + (",".join(f"{k}={v}" for k, v in kwargs.items()) or "default")


def over(table):
    return pytest.mark.parametrize("env_id, kwargs, limit", table, ids=[case_id(c) for c in table])


cases = over(CASES)

# What one reset drew, per game: a different seed should usually draw something else.
LAYOUT = {
    CONFLICT: lambda u: (u.game.instance, u.robot),
    FREE: lambda u: (u.position, u.target, u.blocked),
}
# Make an env's own robot the only thing that moves (the conflict game's teammates stay put).
HOLD_OTHERS_STILL = {
    CONFLICT: lambda u: u.set_teammate_policy(lambda obs: np.full(len(obs["state"]), S)),
    FREE: lambda u: None,
}


def env_class(env_id):
    return load_env_creator(gym.spec(env_id).entry_point)


def first_available(env, t):
    """A fixed, valid action sequence: the t-th available action, cyclically."""
    available = np.flatnonzero(env.unwrapped.action_masks())
    return int(available[t % len(available)])


def run_episode(env, seed, policy=first_available):
    obs, info = env.reset(seed=seed)
    trace = [(obs, info)]
    for t in range(1000):
        obs, reward, terminated, truncated, info = env.step(policy(env, t))
        trace.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            return trace
    raise AssertionError("episode did not end")


def assert_same_trace(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert len(x) == len(y)
        for u, v in zip(x, y, strict=True):
            if isinstance(u, dict) and "state" in u:
                for k in u:
                    np.testing.assert_array_equal(u[k], v[k])
            else:
                assert u == v


# -- registration and checkers --------------------------------------------------------------


def test_importing_the_package_registers_every_game_and_the_mission():
    # the mission's own tests (test_swarm_mission_env.py) cover CADQN-Mission-v0
    assert {i for i in gym.registry if i.startswith("CADQN-")} == {*ENV_IDS, cadqn_sb3.MISSION_ENV_ID}


def test_registered_step_limits():
    assert LIMITS == {CONFLICT: cadqn_sb3.CONFLICT_MAX_STEPS, FREE: cadqn_sb3.CONFLICT_FREE_MAX_STEPS}
    for env_id, limit in LIMITS.items():
        assert gym.spec(env_id).max_episode_steps == limit


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@cases
def test_gymnasium_env_checker_passes(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped, skip_render_check=False)
    gym_check_env(env)  # warns (only) that the env is wrapped


@cases
def test_sb3_env_checker_passes(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped)
        sb3_check_env(env)


@cases
def test_spaces(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    assert env.observation_space["state"].dtype == np.float32
    assert len(env.observation_space["state"].shape) == 1
    assert env.observation_space["action_mask"].n == 5
    assert env.action_space == gym.spaces.Discrete(5)


# -- determinism ------------------------------------------------------------------------------


@cases
def test_same_seed_same_episode(env_id, kwargs, limit):
    for seed in range(5):
        assert_same_trace(run_episode(gym.make(env_id, **kwargs), seed), run_episode(gym.make(env_id, **kwargs), seed))


@cases
def test_same_seed_same_episode_after_other_episodes(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    first = run_episode(env, 3)
    run_episode(env, 4)
    assert_same_trace(first, run_episode(env, 3))


@over([c for c in CASES if c[1].get("grid_size") != 2])  # a 2x2 grid has only 12 layouts to draw
def test_different_seeds_give_different_episodes(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    layouts = set()
    for seed in range(20):
        env.reset(seed=seed)
        layouts.add(LAYOUT[env_id](env.unwrapped))
    assert len(layouts) > 10


EPISODES_SCRIPT = """
import gymnasium as gym, numpy as np, cadqn_sb3
env = gym.make({env_id!r}, **{kwargs!r})
obs, _ = env.reset(seed=123)
out = [obs["state"].tolist()]
for t in range(100):
    available = np.flatnonzero(env.unwrapped.action_masks())
    obs, reward, terminated, truncated, _ = env.step(int(available[t % len(available)]))
    out.append((obs["state"].tolist(), reward, terminated, truncated))
    if terminated or truncated:
        obs, _ = env.reset()
        out.append(obs["state"].tolist())
print(out)
"""


@cases
def test_same_seed_same_episodes_across_processes(env_id, kwargs, limit):
    script = EPISODES_SCRIPT.format(env_id=env_id, kwargs=kwargs)
    here = io.StringIO()
    with contextlib.redirect_stdout(here):
        exec(script, {})
    there = subprocess.run(
        [sys.executable, "-c", script],
        env={**os.environ, "PYTHONHASHSEED": "1"},  # a different str-hash seed from this process's
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert here.getvalue() == there
    assert len(there) > 100


# -- render modes -----------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_modes_are_ansi_and_rgb_array(env_id):
    assert env_class(env_id).metadata["render_modes"] == ["ansi", "rgb_array"]


@cases
@pytest.mark.parametrize("render_mode", ["ansi", "rgb_array"])
def test_each_render_mode_renders_every_step(env_id, kwargs, limit, render_mode):
    env = gym.make(env_id, **kwargs, render_mode=render_mode)
    env.reset(seed=0)
    for t in range(3):
        frame = env.render()
        if render_mode == "ansi":
            assert isinstance(frame, str) and frame
        else:
            assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
            assert frame.ndim == 3 and frame.shape[2] == 3 and min(frame.shape[:2]) > 0
        _, _, terminated, truncated, _ = env.step(first_available(env, t))
        if terminated or truncated:
            break


@cases
def test_render_without_mode_returns_none(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    assert env.unwrapped.render() is None


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("render_mode", ["human", "rgb"])
def test_bad_render_mode_is_rejected_by_name(env_id, render_mode):
    with pytest.raises(ValueError, match="render_mode"):
        env_class(env_id)(render_mode=render_mode)


# -- episode end ------------------------------------------------------------------------------


@cases
def test_truncation_at_the_registered_limit(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    HOLD_OTHERS_STILL[env_id](env.unwrapped)
    for seed in range(5):
        env.reset(seed=seed)
        for t in range(1, limit + 1):
            _, reward, terminated, truncated, _ = env.step(S)
            assert reward == pytest.approx(-0.1)
            assert not terminated
            assert truncated is (t == limit)


# -- pickling ---------------------------------------------------------------------------------


@cases
@pytest.mark.parametrize("wrapped", [False, True])
def test_a_pickled_env_continues_the_same_episode(env_id, kwargs, limit, wrapped):
    env = gym.make(env_id, **kwargs)
    env = env if wrapped else env.unwrapped
    for seed in (3, 5):
        env.reset(seed=seed)
        clone = pickle.loads(pickle.dumps(env))
        for t in range(5):
            a = first_available(env, t)
            out, out_clone = env.step(a), clone.step(a)
            assert_same_trace([out], [out_clone])
            if out[2] or out[3]:
                break


# -- actions and masks ------------------------------------------------------------------------


@cases
@pytest.mark.parametrize("action", [-1, 5, 2.5, "1", None])
def test_actions_outside_discrete_5_are_rejected(env_id, kwargs, limit, action):
    env = gym.make(env_id, **kwargs).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


@cases
def test_action_masks_are_bool_and_agree_with_the_observation(env_id, kwargs, limit):
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        mask = env.unwrapped.action_masks()
        assert mask.dtype == bool and mask.shape == (5,)
        assert mask[S]
        np.testing.assert_array_equal(mask, obs["action_mask"].astype(bool))
        assert obs["action_mask"].dtype == np.int8
        obs, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
        if terminated or truncated:
            obs, _ = env.reset()
