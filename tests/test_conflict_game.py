"""The conflict game's multi-agent core (PettingZoo ParallelEnv): the paper's worked
example, the collision rules, rewards and episode ends, masks, API conformance, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test

from cadqn_sb3.core import CLOCKWISE, Action
from cadqn_sb3.envs.conflict_game import (
    COLLISION_REWARD,
    DEFAULT_MAX_STEPS,
    STEP_REWARD,
    SUCCESS_REWARD,
    ConflictGame,
)
from cadqn_sb3.envs.conflict_instances import ConflictInstance

L, U, R, D, S = (int(a) for a in Action)
ROBOT_COUNTS = (2, 3, 4)

# A target for each board node that makes it the goal node (the node itself).
ON = [tuple(int(c) for c in xy) for xy in CLOCKWISE]


def play(game, actions):
    """One step with ``actions`` in agent order; returns robot_0's view of the outcome."""
    obs, rewards, terms, truncs, infos = game.step(dict(zip(game.possible_agents, actions, strict=True)))
    assert len(set(rewards.values())) == 1, "the reward is shared"
    assert len(set(terms.values())) == 1 and len(set(truncs.values())) == 1
    return obs, rewards["robot_0"], terms["robot_0"], truncs["robot_0"], infos["robot_0"]


def game_with(start, goals, max_steps=DEFAULT_MAX_STEPS):
    game = ConflictGame(len(start), max_steps=max_steps)
    game.reset(options={"instance": ConflictInstance(start=tuple(start), targets=tuple(ON[g] for g in goals))})
    return game


# -- the paper's worked example -------------------------------------------------------------


@pytest.mark.parametrize("r2_target", [(0, 1), (-1, 2)])
def test_paper_worked_example(r2_target):
    # R1 top-left (node 0), R2 top-right (node 1); R1's target up-right, R2's down-left.
    game = ConflictGame(2)
    obs, _infos = game.reset(options={"instance": ConflictInstance(start=(0, 1), targets=((1, -1), r2_target))})
    assert obs["robot_0"].tolist() == [1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0]
    assert obs["robot_1"].tolist() == [-1, 1, 1, 0, 0, 0, 0, 0, 0, 1, -1, 0]


def test_observations_are_float32_in_the_observation_space():
    game = ConflictGame(4)
    obs, _ = game.reset(seed=0)
    for agent, o in obs.items():
        assert o.dtype == np.float32
        assert game.observation_space(agent).contains(o)


# -- collision rules -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "start, actions, collision, after",
    [
        pytest.param((0, 2), (R, U), True, None, id="vertex"),
        pytest.param((0, 1), (S, L), True, None, id="vertex-into-a-robot-that-stays"),
        pytest.param((0, 1), (U, L), True, None, id="vertex-with-an-off-board-move-as-stay"),
        pytest.param((0, 1), (R, L), True, None, id="swap"),
        pytest.param((0, 1), (R, D), False, (1, 2), id="follow-into-vacated-node"),
        pytest.param((0, 1, 2, 3), (R, D, L, U), False, (1, 2, 3, 0), id="4-robot-rotation"),
        pytest.param((0, 1, 2, 3), (D, L, U, R), False, (3, 0, 1, 2), id="4-robot-rotation-anticlockwise"),
        pytest.param((0, 1, 2), (R, D, L), False, (1, 2, 3), id="3-robot-rotation"),
        pytest.param((0, 1, 2, 3), (R, D, L, S), True, None, id="4-robots-one-blocks-the-rotation"),
        pytest.param((0, 2), (D, U), False, (3, 1), id="diagonal-robots-pass-by"),
    ],
)
def test_collision_rules(start, actions, collision, after):
    goals = tuple(reversed(start)) if len(start) == 2 else tuple(start[1:] + start[:1])
    game = game_with(start, goals)
    _, reward, terminated, truncated, info = play(game, actions)
    assert info["collision"] is collision
    assert terminated == (collision or info["solved"])
    assert not truncated
    if collision:
        assert reward == COLLISION_REWARD
    else:
        assert game.config == after


# -- reward and episode end ------------------------------------------------------------------


def test_reward_constants():
    assert STEP_REWARD == pytest.approx(-0.1)
    assert SUCCESS_REWARD == pytest.approx(0.9)
    assert COLLISION_REWARD == -1.0


def test_a_step_that_ends_neither_way_costs_a_tenth_and_continues():
    game = game_with((0, 1), (3, 2))
    _, reward, terminated, truncated, info = play(game, (S, S))
    assert reward == pytest.approx(-0.1)
    assert (terminated, truncated, info["collision"], info["solved"]) == (False, False, False, False)
    assert game.agents == game.possible_agents


def test_the_step_that_puts_every_robot_on_its_goal_earns_0_9_and_terminates():
    game = game_with((0, 1), (3, 2))
    _, reward, terminated, truncated, info = play(game, (D, D))
    assert reward == pytest.approx(0.9)
    assert (terminated, truncated, info["collision"], info["solved"]) == (True, False, False, True)
    assert game.agents == []


def test_a_robot_reaching_its_goal_alone_is_not_success():
    game = game_with((0, 1), (3, 2))
    _, reward, terminated, _, info = play(game, (D, S))
    assert reward == pytest.approx(-0.1)
    assert not terminated and not info["solved"]


def test_a_collision_costs_one_and_terminates():
    game = game_with((0, 2), (3, 1))
    _, reward, terminated, truncated, info = play(game, (R, U))
    assert reward == -1.0
    assert (terminated, truncated, info["collision"], info["solved"]) == (True, False, True, False)
    assert game.agents == []


def test_a_collision_takes_precedence_over_success():
    # Swapping puts both robots on their goals, but a swap is a collision.
    game = game_with((0, 1), (1, 0))
    _, reward, terminated, _, info = play(game, (R, L))
    assert game.config == (1, 0) == game.instance.goals
    assert reward == -1.0
    assert terminated and info["collision"] and not info["solved"]


@pytest.mark.parametrize("max_steps", [1, 3, DEFAULT_MAX_STEPS])
def test_truncation_at_max_steps(max_steps):
    game = game_with((0, 1), (3, 2), max_steps=max_steps)
    for t in range(1, max_steps + 1):
        _, reward, terminated, truncated, _ = play(game, (S, S))
        assert reward == pytest.approx(-0.1)
        assert not terminated
        assert truncated is (t == max_steps)
    assert game.agents == []


def test_success_on_the_last_step_terminates_without_truncating():
    game = game_with((0, 1), (3, 2), max_steps=1)
    _, reward, terminated, truncated, _ = play(game, (D, D))
    assert reward == pytest.approx(0.9)
    assert terminated and not truncated


def test_no_step_limit_with_max_steps_none():
    game = game_with((0, 1), (3, 2), max_steps=None)
    for _ in range(3 * DEFAULT_MAX_STEPS):
        _, _, terminated, truncated, _ = play(game, (S, S))
        assert not terminated and not truncated


def test_default_step_limit_is_20():
    assert DEFAULT_MAX_STEPS == 20 == ConflictGame(2).max_steps


# -- masks -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "node, mask",
    [
        (0, [False, False, True, True, True]),
        (1, [True, False, False, True, True]),
        (2, [True, True, False, False, True]),
        (3, [False, True, True, False, True]),
    ],
)
def test_masks_on_every_corner(node, mask):
    others = [k for k in range(4) if k != node]
    game = game_with((node, others[0]), (others[1], others[2]))
    assert game.action_mask(0).dtype == bool
    assert game.action_mask(0).tolist() == mask
    _, infos = game.reset(options={"instance": game.instance})
    assert infos["robot_0"]["action_mask"].dtype == np.int8
    assert infos["robot_0"]["action_mask"].tolist() == [int(m) for m in mask]


def test_an_unavailable_move_is_a_stay():
    game = game_with((0, 2), (1, 3))
    _, reward, terminated, _, _ = play(game, (U, R))
    assert game.config == (0, 2)
    assert reward == pytest.approx(-0.1) and not terminated


# -- properties ------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from(ROBOT_COUNTS),
    st.integers(0, 2**31 - 1),
    st.lists(st.lists(st.integers(0, 4), min_size=4, max_size=4), max_size=25),
)
def test_random_play_keeps_the_rules(n, seed, joint_actions):
    game = ConflictGame(n)
    obs, _infos = game.reset(seed=seed)
    steps = 0
    for actions in joint_actions:
        if not game.agents:
            break
        obs, reward, terminated, truncated, info = play(game, actions[:n])
        steps += 1
        assert reward in (STEP_REWARD, SUCCESS_REWARD, COLLISION_REWARD)
        assert (reward == COLLISION_REWARD) == info["collision"]
        assert (reward == SUCCESS_REWARD) == info["solved"]
        assert terminated == (info["collision"] or info["solved"])
        assert truncated == (not terminated and steps == game.max_steps)
        if not info["collision"]:
            assert len(set(game.config)) == n, "robots share a node without a collision"
        for i in range(n):
            blocks = obs[f"robot_{i}"].reshape(4, 3)
            assert blocks[:, 2].tolist().count(1) == 1
            assert blocks[0, 2] == 1
    assert steps <= game.max_steps


# -- PettingZoo conformance ------------------------------------------------------------------


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_parallel_api(n):
    parallel_api_test(ConflictGame(n), num_cycles=200)


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_parallel_seed(n):
    parallel_seed_test(lambda: ConflictGame(n), num_cycles=200)


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_agents_and_spaces_are_fixed(n):
    game = ConflictGame(n)
    assert game.possible_agents == [f"robot_{i}" for i in range(n)]
    for agent in game.possible_agents:
        assert game.observation_space(agent) is game.observation_space(agent)
        assert game.action_space(agent) is game.action_space(agent)
        assert game.observation_space(agent).shape == (12,)
        assert game.action_space(agent).n == 5


def test_same_seed_same_instance_and_different_seeds_differ():
    first = [ConflictGame(3) for _ in range(2)]
    for g in first:
        g.reset(seed=11)
    assert first[0].instance == first[1].instance
    instances = set()
    for seed in range(20):
        g = ConflictGame(3)
        g.reset(seed=seed)
        instances.add(g.instance)
    assert len(instances) > 10


# -- rendering -------------------------------------------------------------------------------


def test_render_ansi_draws_the_4x4_neighbourhood():
    game = ConflictGame(2, render_mode="ansi")
    game.reset(options={"instance": ConflictInstance(start=(0, 1), targets=((1, -1), (0, 1)))})
    text = game.render()
    assert isinstance(text, str)
    rows = text.splitlines()
    assert len(rows) == 4
    assert "R0" in rows[1] and "R1" in rows[1]  # board's top row is the neighbourhood's second
    assert "t0" in rows[0] and "t1" in rows[2]


def test_render_rgb_array_is_an_image():
    game = ConflictGame(4, render_mode="rgb_array")
    game.reset(seed=0)
    image = game.render()
    assert image.dtype == np.uint8
    assert image.ndim == 3 and image.shape[2] == 3
    assert image.shape[:2] == (4 * 64 + 96, 4 * 64)  # the 4x4 neighbourhood above a legend band


def test_render_without_mode_returns_none():
    game = ConflictGame(2)
    game.reset(seed=0)
    assert game.render() is None


# -- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize("n_robots", [1, 5, 0, -3, 2.5, 3.0, True, "3", None])
def test_bad_n_robots_is_rejected_by_name(n_robots):
    with pytest.raises(ValueError, match="n_robots"):
        ConflictGame(n_robots)


@pytest.mark.parametrize("n_robots", [2, 3, 4, np.int64(3)])
def test_good_n_robots_are_accepted(n_robots):
    assert ConflictGame(n_robots).n_robots == int(n_robots)


@pytest.mark.parametrize("max_steps", [0, -1, 2.5, "20"])
def test_bad_max_steps_is_rejected_by_name(max_steps):
    with pytest.raises(ValueError, match="max_steps"):
        ConflictGame(2, max_steps=max_steps)


def test_bool_max_steps_is_rejected_by_name():
    with pytest.raises(ValueError, match="max_steps"):
        ConflictGame(2, max_steps=True)


@pytest.mark.parametrize("render_mode", ["humans", "rgb", ""])
def test_bad_render_mode_is_rejected_by_name(render_mode):
    with pytest.raises(ValueError, match="render_mode"):
        ConflictGame(2, render_mode=render_mode)


@pytest.mark.parametrize("action", [-1, 5, 2.5, "1", None, np.array([1])])
def test_actions_outside_discrete_5_are_rejected(action):
    game = game_with((0, 1), (3, 2))
    with pytest.raises(ValueError, match="action"):
        game.step({"robot_0": action, "robot_1": S})
    assert game.config == (0, 1) and game.steps == 0


def test_numpy_integer_actions_are_accepted():
    game = game_with((0, 1), (3, 2))
    game.step({"robot_0": np.int64(D), "robot_1": np.int32(D)})
    assert game.config == (3, 2)


def test_a_missing_agent_action_is_rejected():
    game = game_with((0, 1), (3, 2))
    with pytest.raises(ValueError, match="robot_1"):
        game.step({"robot_0": S})


@pytest.mark.parametrize("ending", ["success", "collision", "truncation"])
def test_stepping_a_finished_game_raises(ending):
    game = game_with((0, 1), (3, 2), max_steps=1)
    play(game, {"success": (D, D), "collision": (R, L), "truncation": (S, S)}[ending])
    with pytest.raises(RuntimeError, match="reset"):
        game.step({"robot_0": S, "robot_1": S})


def test_after_a_vertex_collision_every_robot_still_sees_its_own_node():
    game = game_with((0, 2), (3, 1))
    obs, *_ = play(game, (R, U))  # both into node 1
    for agent in game.possible_agents:
        assert obs[agent][2] == 1


def test_stepping_before_reset_raises():
    with pytest.raises(RuntimeError, match="reset"):
        ConflictGame(2).step({"robot_0": S, "robot_1": S})


@pytest.mark.parametrize(
    "instance, match",
    [
        (ConflictInstance(start=(0, 1, 2), targets=((1, 0), (1, 1), (0, 1))), "n_robots"),
        (ConflictInstance(start=(0, 0), targets=((1, 0), (1, 1))), "start"),
        (ConflictInstance(start=(0, 1), targets=((0, 0), (-1, -1))), "goal"),
    ],
)
def test_reset_rejects_a_bad_instance(instance, match):
    with pytest.raises(ValueError, match=match):
        ConflictGame(2).reset(options={"instance": instance})
