"""CADQN-Conflict-v0: the single-agent Gymnasium view of the conflict game that SB3 trains on."""

from collections import Counter

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import cadqn_sb3
from cadqn_sb3.core import Action
from cadqn_sb3.envs import ConflictEnv, ConflictInstance, optimal_return
from cadqn_sb3.envs.conflict_board import optimal_joint_action

ENV_ID = cadqn_sb3.CONFLICT_ENV_ID
S = int(Action.STAY)

PAPER_EXAMPLE = ConflictInstance(start=(0, 1), targets=((1, -1), (0, 1)))
CORNERS = [(0, 0), (1, 0), (1, 1), (0, 1)]  # board nodes in clockwise order


def stay(obs):
    return np.full(len(obs["state"]), S)


def first_available(env, t):
    """A fixed, valid action sequence: the t-th available action, cyclically."""
    available = np.flatnonzero(env.unwrapped.action_masks())
    return int(available[t % len(available)])


# -- spaces -----------------------------------------------------------------------------------


@pytest.mark.parametrize("obs_mode, d", [(None, 12), ("paper", 12), ("extended", 17)])
@pytest.mark.parametrize("n_robots", [None, 2, 3, 4, [2, 3, 4]])
def test_state_space_is_12_numbers_or_17_in_extended_mode(n_robots, obs_mode, d):
    kwargs = {k: v for k, v in {"n_robots": n_robots, "obs_mode": obs_mode}.items() if v is not None}
    assert gym.make(ENV_ID, **kwargs).observation_space["state"].shape == (d,)


# -- render modes -----------------------------------------------------------------------------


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
        assert image.ndim == 3 and image.shape[2] == 3 and image.shape[0] > image.shape[1] > 0  # legend below


def test_render_changes_when_a_robot_moves():
    env = gym.make(ENV_ID, n_robots=2, render_mode="rgb_array")
    env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    before = env.render()
    env.step(int(Action.DOWN))
    assert not np.array_equal(before, env.render())


# -- episode end ------------------------------------------------------------------------------


def test_stepping_a_finished_episode_raises():
    env = ConflictEnv(n_robots=2)
    env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
    env.set_teammate_policy(lambda obs: np.array([int(Action.LEFT)]))
    _, reward, terminated, _, info = env.step(int(Action.RIGHT))  # swap
    assert terminated and info["collision"] and reward == -1.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(S)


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
        expected_states = [
            np.concatenate([x, m.astype(np.float32)]) for x, m in zip(expected_states, expected_masks, strict=True)
        ]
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
        _, info = env.reset(seed=seed)
        inst, total = env.game.instance, 0.0
        for _ in range(20):
            plan = optimal_joint_action(env.game.config, inst.goals)
            _obs, reward, terminated, _truncated, info = env.step(plan[info["robot"]])
            total += reward
            if terminated:
                break
        assert info["is_success"] and not info["collision"]
        assert total == pytest.approx(optimal_return(inst))


def test_set_teammate_policy_none_restores_the_solver():
    env = ConflictEnv(n_robots=2)
    env.set_teammate_policy(stay)
    env.set_teammate_policy(None)
    _, _info = env.reset(options={"instance": PAPER_EXAMPLE, "robot": 0})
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
    _obs, info = env.reset(options={"instance": PAPER_EXAMPLE, "robot": 1})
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


@pytest.mark.parametrize("robot", [2, -1, 5])
def test_reset_rejects_a_robot_index_out_of_range(robot):
    with pytest.raises(ValueError, match="robot"):
        ConflictEnv(n_robots=2).reset(options={"instance": PAPER_EXAMPLE, "robot": robot})


def test_reset_rejects_an_instance_with_a_robot_count_the_env_was_not_made_for():
    inst = ConflictInstance(start=(0, 1, 2), targets=((1, 0), (1, 1), (0, 1)))
    with pytest.raises(ValueError, match="n_robots"):
        ConflictEnv(n_robots=[2, 4]).reset(options={"instance": inst})
