"""CADQN-ConflictFree-v0: one robot walks to its target on the context grid around masked nodes."""

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cadqn_sb3
from cadqn_sb3.core import MOVES, Action
from cadqn_sb3.envs import ConflictFreeEnv, shortest_path_length
from cadqn_sb3.envs.rendering import ROBOT_COLOURS

ENV_ID = cadqn_sb3.CONFLICT_FREE_ENV_ID

KWARGS = [
    {},
    {"grid_size": 5},
    {"grid_size": 2},
    {"grid_size": 3, "n_masked": 2},
    {"grid_size": (3, 7), "n_masked": 5},
    {"grid_size": (7, 3)},
    {"n_masked": 6},
    {"grid_size": 4, "n_masked": 14},  # every node but start and target masked
]
IDS = [",".join(f"{k}={v}" for k, v in kw.items()) or "default" for kw in KWARGS]


def shortest_step(env):
    """An action on a shortest path to the target."""
    here = env.shortest_path()
    for a in np.flatnonzero(env.action_masks()[:4]):
        nxt = (env.position[0] + int(MOVES[a, 0]), env.position[1] + int(MOVES[a, 1]))
        if shortest_path_length(nxt, env.target, env.width, env.height, env.blocked) == here - 1:
            return int(a)
    raise AssertionError("no action shortens the path")


# -- spaces and grid size --------------------------------------------------------------------


@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_state_space_is_2_numbers(kwargs):
    assert gym.make(ENV_ID, **kwargs).observation_space["state"].shape == (2,)


@pytest.mark.parametrize("grid_size, size", [(5, (5, 5)), ((3, 7), (3, 7)), ((7, 3), (7, 3)), (np.int64(4), (4, 4))])
def test_grid_size_is_width_by_height(grid_size, size):
    env = ConflictFreeEnv(grid_size=grid_size)
    assert (env.width, env.height) == size


# -- starting state -------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs", KWARGS, ids=IDS)
def test_reset_draws_distinct_start_target_and_masked_nodes_with_a_path(kwargs):
    env = ConflictFreeEnv(**kwargs)
    env.reset(seed=0)
    for _ in range(30):
        obs, info = env.reset()
        nodes = [env.position, env.target, *env.blocked]
        assert len(set(nodes)) == len(nodes) == 2 + env.n_masked
        assert all(0 <= x < env.width and 0 <= y < env.height for x, y in nodes)
        assert env.shortest_path() >= 1
        assert obs["state"].tolist() == list(np.sign(np.subtract(env.target, env.position)))
        assert info == {"is_success": False}


def test_start_and_target_cover_the_grid():
    env = ConflictFreeEnv(grid_size=3)
    env.reset(seed=0)
    starts, targets = set(), set()
    for _ in range(300):
        env.reset()
        starts.add(env.position)
        targets.add(env.target)
    assert starts == targets == {(x, y) for x in range(3) for y in range(3)}


# -- render modes ----------------------------------------------------------------------------


@pytest.mark.parametrize("grid_size", [5, (3, 7), (7, 3)])
def test_render_ansi_is_one_row_per_grid_row(grid_size):
    env = gym.make(ENV_ID, grid_size=grid_size, n_masked=2, render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert isinstance(text, str)
    u = env.unwrapped
    rows = text.splitlines()
    assert len(rows) == u.height
    assert all(len(r.split()) == u.width for r in rows)
    assert text.count("R") == 1 and text.count("T") == 1 and text.count("##") == 2
    x, y = u.position
    assert rows[y].split()[x] == "R"


@pytest.mark.parametrize("grid_size", [5, (3, 7), (7, 3)])
def test_render_rgb_array_is_a_uint8_image_of_the_grid(grid_size):
    env = gym.make(ENV_ID, grid_size=grid_size, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    u = env.unwrapped
    assert isinstance(image, np.ndarray) and image.dtype == np.uint8
    assert image.ndim == 3 and image.shape[2] == 3
    grid = image[: u.height * 64, : u.width * 64]  # 64 pixels a cell, the legend below
    assert image.shape[0] > u.height * 64 and image.shape[1] >= u.width * 64
    assert (grid[32::64, 32::64] == ROBOT_COLOURS[0]).all(axis=-1).sum() == 1  # the robot's cell centre


# -- reward and episode end ------------------------------------------------------------------


def test_reaching_the_target_earns_1_and_terminates():
    env = ConflictFreeEnv()
    env.reset(options={"start": (2, 2), "target": (3, 2)})
    _, reward, terminated, truncated, info = env.step(int(Action.RIGHT))
    assert reward == 1.0 and terminated and not truncated and info["is_success"]


@pytest.mark.parametrize("n_masked", [0, 3, 8])
@pytest.mark.parametrize("grid_size", [5, (4, 6)])
def test_a_shortest_path_walker_reaches_the_target_in_shortest_path_steps(grid_size, n_masked):
    env = ConflictFreeEnv(grid_size=grid_size, n_masked=n_masked)
    env.reset(seed=0)
    for _ in range(25):
        env.reset()
        k = env.shortest_path()
        total = 0.0
        for t in range(1, k + 1):
            _, reward, terminated, _, _ = env.step(shortest_step(env))
            total += reward
            assert terminated is (t == k)
        assert env.position == env.target
        assert total == pytest.approx(1.0 - 0.1 * (k - 1))


# -- actions, masks and masked nodes ---------------------------------------------------------


@pytest.mark.parametrize(
    "start, blocked, action",
    [
        ((0, 0), (), Action.LEFT),
        ((0, 0), (), Action.UP),
        ((4, 4), (), Action.RIGHT),
        ((4, 4), (), Action.DOWN),
        ((2, 2), [(1, 2)], Action.LEFT),
        ((2, 2), [(2, 1)], Action.UP),
    ],
)
def test_a_forbidden_action_acts_as_stay(start, blocked, action):
    env = ConflictFreeEnv()
    obs, _ = env.reset(options={"start": start, "target": (2, 4) if start != (2, 4) else (0, 4), "blocked": blocked})
    assert not env.action_masks()[action]
    obs2, reward, terminated, _, _ = env.step(int(action))
    assert env.position == start
    assert reward == pytest.approx(-0.1) and not terminated
    np.testing.assert_array_equal(obs["state"], obs2["state"])


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.sampled_from([(2, 2), (3, 3), (5, 5), (3, 6)]),
    st.integers(0, 6),
    st.lists(st.integers(0, 4), min_size=1, max_size=40),
)
def test_masked_nodes_are_never_entered_and_the_robot_stays_on_the_grid(seed, grid_size, n_masked, actions):
    env = ConflictFreeEnv(grid_size=grid_size, n_masked=min(n_masked, grid_size[0] * grid_size[1] - 2))
    env.reset(seed=seed)
    for a in actions:  # any action, available or not
        obs, reward, terminated, _, _ = env.step(a)
        x, y = env.position
        assert 0 <= x < env.width and 0 <= y < env.height
        assert env.position not in env.blocked
        assert reward in (-0.1, 1.0)
        assert obs["state"].tolist() == list(np.sign(np.subtract(env.target, env.position)))
        if terminated:
            break


# -- shortest paths --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "start, target, width, height, blocked, length",
    [
        ((0, 0), (2, 0), 3, 3, frozenset(), 2),
        ((0, 0), (2, 2), 3, 3, frozenset(), 4),
        ((0, 0), (0, 0), 3, 3, frozenset(), 0),
        # a wall in the middle column, open at the bottom: down, across, up
        ((0, 0), (2, 0), 3, 3, frozenset({(1, 0), (1, 1)}), 6),
        ((0, 0), (2, 0), 3, 3, frozenset({(1, 0), (1, 1), (1, 2)}), None),  # wall closed
        ((0, 0), (2, 2), 3, 3, frozenset({(1, 0), (0, 1)}), None),  # start boxed in
        ((0, 0), (1, 1), 3, 3, frozenset({(1, 1)}), None),  # target masked
        ((0, 0), (4, 0), 5, 2, frozenset({(2, 0)}), 6),
        ((0, 0), (4, 4), 5, 5, frozenset({(1, 0), (1, 1), (1, 2), (1, 3), (3, 1), (3, 2), (3, 3), (3, 4)}), 16),
    ],
)
def test_shortest_path_length_hand_worked_cases(start, target, width, height, blocked, length):
    assert shortest_path_length(start, target, width, height, blocked) == length


def test_shortest_path_without_masks_is_the_manhattan_distance():
    for start in [(0, 0), (2, 3), (4, 1)]:
        for target in [(4, 4), (0, 2), (3, 3)]:
            assert shortest_path_length(start, target, 5, 5) == abs(start[0] - target[0]) + abs(start[1] - target[1])


# -- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize("grid_size", [1, 0, -5, (1, 5), (5, 1), 2.5, (5, 2.0), True, "5"])
def test_bad_grid_size_is_rejected_by_name(grid_size):
    with pytest.raises(ValueError, match="grid_size"):
        ConflictFreeEnv(grid_size=grid_size)
    with pytest.raises(ValueError, match="grid_size"):
        gym.make(ENV_ID, grid_size=grid_size)


@pytest.mark.parametrize("grid_size", [(5, 5, 5), (5,), None])
def test_a_grid_size_that_is_not_an_int_or_pair_is_rejected_by_name(grid_size):
    with pytest.raises(ValueError, match="grid_size"):
        ConflictFreeEnv(grid_size=grid_size)


@pytest.mark.parametrize(
    "grid_size, n_masked", [(5, 24), (5, 100), (2, 3), ((3, 4), 11), (5, -1), (5, 2.5), (5, True), (5, "3")]
)
def test_bad_n_masked_is_rejected_by_name(grid_size, n_masked):
    with pytest.raises(ValueError, match="n_masked"):
        ConflictFreeEnv(grid_size=grid_size, n_masked=n_masked)


@pytest.mark.parametrize(
    "options",
    [
        {"start": (0, 0), "target": (0, 0)},  # already there
        {"start": (0, 0), "target": (5, 5)},  # target off the grid
        {"start": (0, 0), "target": (2, 2), "blocked": [(2, 2)]},  # target masked
        {"start": (0, 0), "target": (2, 2), "blocked": [(1, 0), (0, 1)]},  # no path
    ],
)
def test_reset_rejects_unsolvable_options(options):
    with pytest.raises(ValueError):
        ConflictFreeEnv().reset(options=options)


@pytest.mark.parametrize(
    "options",
    [
        pytest.param({"start": (-1, 0), "target": (0, 0)}, id="start-off-the-grid"),
        pytest.param({"start": (0, 0), "target": (2, 2), "blocked": [(0, 0)]}, id="start-masked"),
    ],
)
def test_reset_rejects_a_start_that_is_not_a_free_grid_node(options):
    with pytest.raises(ValueError, match="start"):
        ConflictFreeEnv().reset(options=options)


def test_reset_rejects_a_start_without_a_target():
    with pytest.raises(ValueError, match="target"):
        ConflictFreeEnv().reset(options={"start": (0, 0)})
