"""CADQN-Conflict-v0: the single-agent Gymnasium view of the conflict game that SB3 trains on."""

import contextlib
import io
import os
import pickle
import subprocess
import sys
import warnings
from collections import Counter

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from scipy import stats
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import cadqn_sb3
from cadqn_sb3.core import Action
from cadqn_sb3.envs import ConflictEnv, ConflictInstance, optimal_return
from cadqn_sb3.envs.conflict_board import optimal_joint_action

ENV_ID = cadqn_sb3.CONFLICT_ENV_ID
S = int(Action.STAY)

KWARGS = [
    {},
    {"n_robots": 2},
    {"n_robots": 3},
    {"n_robots": 4},
    {"n_robots": [2, 3, 4]},
    {"n_robots": 3, "obs_mode": "extended"},
    {"n_robots": [2, 3, 4], "obs_mode": "extended"},
    {"n_robots": 4, "obs_mode": "paper"},
]
IDS = [",".join(f"{k}={v}" for k, v in kw.items()) or "default" for kw in KWARGS]
PAPER_EXAMPLE = ConflictInstance(start=(0, 1), targets=((1, -1), (0, 1)))
CORNERS = [(0, 0), (1, 0), (1, 1), (0, 1)]  # board nodes in clockwise order


def stay(obs):
    return np.full(len(obs["state"]), S)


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
    for x, y in zip(a, b):
        assert len(x) == len(y)
        for u, v in zip(x, y):
            if isinstance(u, dict) and "state" in u:
                for k in u:
                    np.testing.assert_array_equal(u[k], v[k])
            else:
                assert u == v


# -- registration and checkers --------------------------------------------------------------


def test_importing_the_package_registers_both_games():
    ids = {i for i in gym.registry if i.startswith("CADQN-")}
    assert ids == {cadqn_sb3.CONFLICT_ENV_ID, cadqn_sb3.CONFLICT_FREE_ENV_ID}
    assert gym.spec(ENV_ID).max_episode_steps == cadqn_sb3.CONFLICT_MAX_STEPS == 20


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_gymnasium_env_checker_passes(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped, skip_render_check=False)
    gym_check_env(env)  # warns (only) that the env is wrapped


@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_sb3_env_checker_passes(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped)
        sb3_check_env(env)


@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_spaces(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    d = 17 if kwargs.get("obs_mode") == "extended" else 12
    assert env.observation_space["state"].shape == (d,)
    assert env.observation_space["state"].dtype == np.float32
    assert env.observation_space["action_mask"].n == 5
    assert env.action_space == gym.spaces.Discrete(5)


# -- determinism ------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_same_seed_same_episode(kwargs):
    for seed in range(5):
        assert_same_trace(run_episode(gym.make(ENV_ID, **kwargs), seed), run_episode(gym.make(ENV_ID, **kwargs), seed))


def test_same_seed_same_episode_after_other_episodes():
    env = gym.make(ENV_ID, n_robots=[2, 3, 4])
    first = run_episode(env, 3)
    run_episode(env, 4)
    assert_same_trace(first, run_episode(env, 3))


def test_different_seeds_give_different_episodes():
    env = gym.make(ENV_ID, n_robots=3)
    games = set()
    for seed in range(20):
        env.reset(seed=seed)
        games.add((env.unwrapped.game.instance, env.unwrapped.robot))
    assert len(games) > 10


EPISODES_SCRIPT = """
import gymnasium as gym, numpy as np, cadqn_sb3
env = gym.make("CADQN-Conflict-v0", **{"n_robots": [2, 3, 4], "obs_mode": "extended"})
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


def test_same_seed_same_episodes_across_processes():
    here = io.StringIO()
    with contextlib.redirect_stdout(here):
        exec(EPISODES_SCRIPT, {})
    there = subprocess.run(
        [sys.executable, "-c", EPISODES_SCRIPT],
        env={**os.environ, "PYTHONHASHSEED": "1"},  # a different str-hash seed from this process's
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert here.getvalue() == there
    assert len(there) > 100


# -- render modes -----------------------------------------------------------------------------


def test_render_modes_are_ansi_and_rgb_array():
    assert ConflictEnv.metadata["render_modes"] == ["ansi", "rgb_array"]


def test_render_ansi_is_a_text_picture_of_the_neighbourhood():
    env = gym.make(ENV_ID, n_robots=2, render_mode="ansi")
    env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    text = env.render()
    assert isinstance(text, str)
    assert len(text.splitlines()) == 4
    assert "R0" in text and "R1" in text


@pytest.mark.parametrize("n", [2, 3, 4])
def test_render_rgb_array_is_a_uint8_image(n):
    env = gym.make(ENV_ID, n_robots=n, render_mode="rgb_array")
    env.reset(seed=0)
    for step in range(2):
        if step:
            env.step(first_available(env, 0))
        image = env.render()
        assert isinstance(image, np.ndarray)
        assert image.dtype == np.uint8
        assert image.ndim == 3 and image.shape[2] == 3 and image.shape[0] == image.shape[1] > 0


def test_render_changes_when_a_robot_moves():
    env = gym.make(ENV_ID, n_robots=2, render_mode="rgb_array")
    env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    before = env.render()
    env.step(int(Action.DOWN))
    assert not np.array_equal(before, env.render())


def test_render_without_mode_returns_none():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    assert env.unwrapped.render() is None


# -- episode end ------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 4])
def test_truncation_at_the_registered_limit_of_20_steps(n):
    env = gym.make(ENV_ID, n_robots=n)
    env.unwrapped.set_teammate_policy(stay)
    env.reset(seed=n)
    for t in range(1, 21):
        _, reward, terminated, truncated, _ = env.step(S)
        assert reward == pytest.approx(-0.1)
        assert not terminated
        assert truncated is (t == 20)


def test_stepping_a_finished_episode_raises():
    env = ConflictEnv(n_robots=2)
    env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    env.set_teammate_policy(lambda obs: np.array([int(Action.LEFT)]))
    _, reward, terminated, _, info = env.step(int(Action.RIGHT))  # swap
    assert terminated and info["collision"] and reward == -1.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(S)


# -- pickling ---------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs", [{"n_robots": 2}, {"n_robots": [2, 3, 4], "obs_mode": "extended"}])
@pytest.mark.parametrize("wrapped", [False, True])
def test_a_pickled_env_continues_the_same_episode(kwargs, wrapped):
    env = gym.make(ENV_ID, **kwargs)
    env = env if wrapped else env.unwrapped
    env.reset(seed=5)
    clone = pickle.loads(pickle.dumps(env))
    for t in range(3):
        a = first_available(env, t)
        out, out_clone = env.step(a), clone.step(a)
        assert_same_trace([out], [out_clone])
        if out[2] or out[3]:
            break


# -- actions and masks ------------------------------------------------------------------------


@pytest.mark.parametrize("node, forbidden", [(0, [0, 1]), (1, [1, 2]), (2, [2, 3]), (3, [0, 3])])
def test_a_forbidden_action_acts_as_stay(node, forbidden):
    env = ConflictEnv(n_robots=2)
    env.set_teammate_policy(stay)
    other = (node + 2) % 4  # diagonal teammate; the two robots must trade corners
    inst = ConflictInstance(start=(node, other), targets=(CORNERS[other], CORNERS[node]))
    for action in forbidden:
        obs_before, _ = env.reset(options={"instance": inst, "robot": 0})
        assert not env.action_masks()[action]
        obs, reward, terminated, _, info = env.step(action)
        assert env.game.config == (node, other)
        assert reward == pytest.approx(-0.1) and not terminated and not info["collision"]
        np.testing.assert_array_equal(obs["state"], obs_before["state"])


@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_action_masks_are_bool_and_agree_with_the_observation(kwargs):
    env = gym.make(ENV_ID, **kwargs)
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


@pytest.mark.parametrize("obs_mode", ["paper", "extended"])
def test_state_is_the_presented_robots_12_numbers_plus_mask_bits_in_extended_mode(obs_mode):
    env = ConflictEnv(n_robots=[2, 3, 4], obs_mode=obs_mode)
    for seed in range(30):
        obs, info = env.reset(seed=seed)
        own = env.game.observe(info["robot"])
        mask = env.game.action_mask(info["robot"])
        if obs_mode == "paper":
            np.testing.assert_array_equal(obs["state"], own)
        else:
            assert obs["state"].shape == (17,)
            np.testing.assert_array_equal(obs["state"][:12], own)
            np.testing.assert_array_equal(obs["state"][12:], mask.astype(np.float32))


def test_paper_worked_example_through_the_env():
    env = ConflictEnv(n_robots=2)
    obs, _ = env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    assert obs["state"].tolist() == [1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0]
    obs, _ = env.reset(options={"instance": PAPER_EXAMPLE, "robot": 1})
    assert obs["state"].tolist() == [-1, 1, 1, 0, 0, 0, 0, 0, 0, 1, -1, 0]


def test_numpy_integer_actions_are_accepted():
    env = ConflictEnv(n_robots=2)
    env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    env.step(np.int64(S))


@pytest.mark.parametrize("action", [-1, 5, 2.5, "1", None])
def test_actions_outside_discrete_5_are_rejected(action):
    env = ConflictEnv(n_robots=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


# -- teammates --------------------------------------------------------------------------------


@pytest.mark.parametrize("obs_mode, d", [("paper", 12), ("extended", 17)])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_teammate_policy_gets_the_teammates_observations_as_a_batch(n, obs_mode, d):
    env = ConflictEnv(n_robots=n, obs_mode=obs_mode)
    seen = []

    def policy(obs):
        seen.append({k: v.copy() for k, v in obs.items()})
        return np.full(len(obs["state"]), S)

    env.set_teammate_policy(policy)
    _, info = env.reset(seed=n)
    me = info["robot"]
    mates = [i for i in range(n) if i != me]
    expected_masks = [env.game.action_mask(i) for i in mates]
    expected_states = [env.game.observe(i) for i in mates]
    if obs_mode == "extended":
        expected_states = [np.concatenate([x, m.astype(np.float32)]) for x, m in zip(expected_states, expected_masks)]
    config = env.game.config
    env.step(S)
    assert len(seen) == 1
    batch = seen[0]
    assert set(batch) == {"state", "action_mask"}
    assert batch["state"].shape == (n - 1, d) and batch["state"].dtype == np.float32
    assert batch["action_mask"].shape == (n - 1, 5)
    np.testing.assert_array_equal(batch["state"], np.stack(expected_states))
    np.testing.assert_array_equal(batch["action_mask"].astype(bool), np.stack(expected_masks))
    assert env.game.config == config  # everyone stayed


def test_teammate_actions_are_played_in_teammate_index_order():
    # Robot 1 presented; robot 0 and robot 2 are teammates, in that order.
    env = ConflictEnv(n_robots=3)
    inst = ConflictInstance(start=(0, 1, 2), targets=((1, 0), (1, 1), (0, 1)))  # goals: everyone one step clockwise
    env.set_teammate_policy(lambda obs: np.array([int(Action.RIGHT), int(Action.LEFT)]))
    env.reset(options={"instance": inst, "robot": 1})
    _, reward, terminated, _, info = env.step(int(Action.DOWN))
    assert env.game.config == (1, 2, 3) == inst.goals
    assert reward == pytest.approx(0.9) and terminated and info["is_success"]


@pytest.mark.parametrize("n", [2, 3, 4])
def test_default_teammates_follow_the_solver_plan(n):
    env = ConflictEnv(n_robots=n)
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        inst, total = env.game.instance, 0.0
        for _ in range(20):
            plan = optimal_joint_action(env.game.config, inst.goals)
            obs, reward, terminated, truncated, info = env.step(plan[info["robot"]])
            total += reward
            if terminated:
                break
        assert info["is_success"] and not info["collision"]
        assert total == pytest.approx(optimal_return(inst))


def test_set_teammate_policy_none_restores_the_solver():
    env = ConflictEnv(n_robots=2)
    env.set_teammate_policy(stay)
    env.set_teammate_policy(None)
    _, info = env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    # The solver moves R2 clockwise out of R1's way while R1 follows into its node.
    env.step(int(Action.RIGHT))
    assert env.game.config == (1, 2)


# -- presented robot and robot counts ---------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 4])
def test_presented_robot_is_drawn_uniformly_over_all_indices(n):
    env = ConflictEnv(n_robots=n)
    env.reset(seed=0)
    counts = Counter(env.reset()[1]["robot"] for _ in range(400))
    assert set(counts) == set(range(n))
    assert stats.chisquare([counts[i] for i in range(n)]).pvalue > 1e-4


def test_robot_count_is_drawn_from_the_list():
    env = ConflictEnv(n_robots=[2, 3, 4])
    env.reset(seed=0)
    counts = Counter()
    for _ in range(300):
        _, info = env.reset()
        counts[info["n_robots"]] += 1
        assert env.game.n_robots == info["n_robots"] == env.game.instance.n_robots
        assert 0 <= info["robot"] < info["n_robots"]
    assert set(counts) == {2, 3, 4}
    assert stats.chisquare([counts[n] for n in (2, 3, 4)]).pvalue > 1e-4


def test_reset_options_fix_instance_and_robot():
    env = ConflictEnv(n_robots=[2, 3])
    obs, info = env.reset(options={"instance": PAPER_EXAMPLE, "robot": 1})
    assert env.game.instance == PAPER_EXAMPLE
    assert info == {"n_robots": 2, "robot": 1, "collision": False, "is_success": False}


# -- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize("n_robots", [1, 5, 0, 2.5, True, "3", [], [2, 5], [1], (3, 3.5)])
def test_bad_n_robots_is_rejected_by_name(n_robots):
    with pytest.raises(ValueError, match="n_robots"):
        ConflictEnv(n_robots=n_robots)
    with pytest.raises(ValueError, match="n_robots"):
        gym.make(ENV_ID, n_robots=n_robots)


def test_n_robots_none_is_rejected_by_name():
    with pytest.raises(ValueError, match="n_robots"):
        ConflictEnv(n_robots=None)


@pytest.mark.parametrize("n_robots", [(4, 2, 2), np.int64(3), np.array([2, 4])])
def test_good_n_robots_are_accepted(n_robots):
    env = ConflictEnv(n_robots=n_robots)
    assert set(env.robot_counts) <= {2, 3, 4}


@pytest.mark.parametrize("obs_mode", ["foo", "Paper", "", None])
def test_bad_obs_mode_is_rejected_by_name(obs_mode):
    with pytest.raises(ValueError, match="obs_mode"):
        ConflictEnv(obs_mode=obs_mode)


@pytest.mark.parametrize("render_mode", ["human", "rgb"])
def test_bad_render_mode_is_rejected_by_name(render_mode):
    with pytest.raises(ValueError, match="render_mode"):
        ConflictEnv(render_mode=render_mode)


@pytest.mark.parametrize("robot", [2, -1, 5])
def test_reset_rejects_a_robot_index_out_of_range(robot):
    with pytest.raises(ValueError, match="robot"):
        ConflictEnv(n_robots=2).reset(options={"instance": PAPER_EXAMPLE, "robot": robot})


def test_reset_rejects_an_instance_with_a_robot_count_the_env_was_not_made_for():
    inst = ConflictInstance(start=(0, 1, 2), targets=((1, 0), (1, 1), (0, 1)))
    with pytest.raises(ValueError, match="n_robots"):
        ConflictEnv(n_robots=[2, 4]).reset(options={"instance": inst})
