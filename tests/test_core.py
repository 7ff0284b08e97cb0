"""cadqn_sb3.core: the action table, sign, the 12- and 2-number states, masks, collisions,
and what a network reads (observation modes)."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.core import (
    ACTION_NAMES,
    CLOCKWISE,
    CONFLICT_STATE_SIZE,
    FREE_STATE_SIZE,
    MOVES,
    N_ACTIONS,
    Action,
    collide,
    collision_pairs,
    conflict_free_state,
    conflict_state,
    has_collision,
    move_mask,
    sign,
)
from cadqn_sb3.core.observation import OBS_MODES, check_obs_mode, network_input, network_input_size

L, U, R, D, S = Action.LEFT, Action.UP, Action.RIGHT, Action.DOWN, Action.STAY

# -- actions -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "action, index, move",
    [
        (Action.LEFT, 0, (-1, 0)),
        (Action.UP, 1, (0, -1)),
        (Action.RIGHT, 2, (1, 0)),
        (Action.DOWN, 3, (0, 1)),
        (Action.STAY, 4, (0, 0)),
    ],
)
def test_action_index_and_move_follow_the_paper_order(action, index, move):
    assert int(action) == index
    assert tuple(MOVES[action]) == move
    assert ACTION_NAMES[index] == action.name


def test_there_are_five_actions():
    assert N_ACTIONS == 5 == len(MOVES) == len(ACTION_NAMES)
    assert ACTION_NAMES == ("LEFT", "UP", "RIGHT", "DOWN", "STAY")


def test_up_decreases_y_because_the_origin_is_top_left():
    assert MOVES[Action.UP][1] == -1
    assert MOVES[Action.DOWN][1] == 1


@pytest.mark.parametrize("a, b", [(Action.LEFT, Action.RIGHT), (Action.UP, Action.DOWN)])
def test_opposite_moves_cancel(a, b):
    assert tuple(MOVES[a] + MOVES[b]) == (0, 0)


@pytest.mark.parametrize("table", [MOVES, CLOCKWISE], ids=["MOVES", "CLOCKWISE"])
def test_shared_tables_are_read_only(table):
    with pytest.raises(ValueError):
        table[0, 0] = 7


def test_clockwise_is_top_left_top_right_bottom_right_bottom_left():
    assert CLOCKWISE.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_clockwise_neighbours_are_one_move_apart():
    moves = {tuple(m) for m in MOVES[:4]}
    for k in range(4):
        assert tuple(CLOCKWISE[(k + 1) % 4] - CLOCKWISE[k]) in moves


def test_core_imports_neither_torch_nor_sb3():
    code = "import sys, cadqn_sb3.core; print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# -- sign ----------------------------------------------------------------------------


@pytest.mark.parametrize("v, expected", [(3, 1), (1, 1), (0.5, 1), (0, 0), (0.0, 0), (-0.0, 0), (-0.25, -1), (-7, -1)])
def test_sign_is_floor_of_v_over_abs_v_with_zero_at_zero(v, expected):
    assert sign(v) == expected


def test_sign_is_elementwise_float32():
    out = sign(np.array([[-3, 0, 2], [5, -1, 0]]))
    assert out.dtype == np.float32
    assert out.tolist() == [[-1, 0, 1], [1, -1, 0]]


# -- conflict-free state --------------------------------------------------------------


@pytest.mark.parametrize(
    "position, target, expected",
    [
        ((2, 2), (4, 0), [1, -1]),
        ((2, 2), (0, 4), [-1, 1]),
        ((2, 2), (2, 3), [0, 1]),
        ((3, 1), (0, 1), [-1, 0]),
        ((1, 1), (1, 1), [0, 0]),
    ],
)
def test_conflict_free_state_is_sign_of_target_minus_position(position, target, expected):
    state = conflict_free_state(np.array(position), np.array(target))
    assert state.shape == (FREE_STATE_SIZE,)
    assert state.dtype == np.float32
    assert state.tolist() == expected


# -- conflict state -------------------------------------------------------------------


def test_conflict_state_paper_worked_example():
    # R1 top-left with its target up-right; R2 top-right with its target down-left.
    positions = np.array([(0, 0), (1, 0)])
    targets = np.array([(1, -1), (0, 1)])
    assert conflict_state(0, positions, targets).tolist() == [1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0]
    assert conflict_state(1, positions, targets).tolist() == [-1, 1, 1, 0, 0, 0, 0, 0, 0, 1, -1, 0]


def test_conflict_state_is_float32_of_twelve_numbers():
    state = conflict_state(0, np.array([(0, 0)]), np.array([(2, 2)]))
    assert state.shape == (CONFLICT_STATE_SIZE,) == (12,)
    assert state.dtype == np.float32
    assert state.tolist() == [1, 1, 1] + [0] * 9


@pytest.mark.parametrize(
    "own_node, expected_first_block", [(0, [1, 1, 1]), (1, [-1, 1, 1]), (2, [-1, -1, 1]), (3, [1, -1, 1])]
)
def test_conflict_state_reads_clockwise_from_own_node(own_node, expected_first_block):
    # The robot's target is always the opposite corner; a teammate with a target on its
    # own node sits on the next clockwise node, so it must appear in the second block.
    me, mate = CLOCKWISE[own_node], CLOCKWISE[(own_node + 1) % 4]
    opposite = CLOCKWISE[(own_node + 2) % 4]
    state = conflict_state(0, np.array([me, mate]), np.array([opposite, mate + (0, 5)]))
    assert state[:3].tolist() == expected_first_block
    assert state[3:6].tolist() == [0, 1, 0]
    assert state[6:].tolist() == [0] * 6


def test_conflict_state_robot_on_its_target_reads_like_an_empty_node():
    # The paper's encoding flaw the spec asks us to keep: [0, 0, 0] for both.
    with_mate = conflict_state(0, np.array([(0, 0), (1, 0)]), np.array([(1, 1), (1, 0)]))
    alone = conflict_state(0, np.array([(0, 0)]), np.array([(1, 1)]))
    assert with_mate.tolist() == alone.tolist()


def test_conflict_state_uses_the_region_origin():
    positions = np.array([(5, 7), (6, 8)])
    targets = np.array([(9, 7), (6, 8)])
    # Own node (5, 7) is the region's top-left; the mate is on the bottom-right (third block).
    state = conflict_state(0, positions, targets, origin=(5, 7))
    assert state.tolist() == [1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    state_1 = conflict_state(1, positions, targets, origin=np.array([5, 7]))
    assert state_1.tolist() == [0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0]


def test_conflict_state_ignores_robots_outside_the_region():
    inside = conflict_state(0, np.array([(0, 0), (1, 1)]), np.array([(1, 0), (0, 1)]))
    with_outsider = conflict_state(0, np.array([(0, 0), (1, 1), (2, 0)]), np.array([(1, 0), (0, 1), (-1, -1)]))
    assert inside.tolist() == with_outsider.tolist()


@pytest.mark.parametrize("own_position, origin", [((2, 0), (0, 0)), ((0, 0), (1, 0)), ((-1, 1), (0, 0))])
def test_conflict_state_rejects_a_robot_outside_its_region(own_position, origin):
    with pytest.raises(ValueError, match="not in the 2x2 region"):
        conflict_state(0, np.array([own_position]), np.array([(0, 0)]), origin=origin)


placements = st.integers(1, 4).flatmap(
    lambda n: st.tuples(
        st.permutations(range(4)).map(lambda p: p[:n]),
        st.lists(st.tuples(st.integers(-3, 4), st.integers(-3, 4)), min_size=n, max_size=n),
        st.integers(0, n - 1),
        st.tuples(st.integers(-5, 5), st.integers(-5, 5)),
    )
)


@settings(max_examples=300, deadline=None)
@given(placements)
def test_conflict_state_has_exactly_one_own_node_and_it_comes_first(case):
    nodes, targets, own, origin = case
    positions = CLOCKWISE[list(nodes)] + np.array(origin)
    targets = np.array(targets) + np.array(origin)
    blocks = conflict_state(own, positions, targets, origin=origin).reshape(4, 3)
    assert blocks[:, 2].tolist().count(1) == 1
    assert blocks[0, 2] == 1
    assert set(blocks.ravel().tolist()) <= {-1.0, 0.0, 1.0}
    for k in range(4):
        node = (nodes[own] + k) % 4
        if node in nodes:
            r = nodes.index(node)
            expected = list(np.sign(targets[r] - positions[r])) + [1 if r == own else 0]
        else:
            expected = [0, 0, 0]
        assert blocks[k].tolist() == expected


# -- masks ----------------------------------------------------------------------------

#        L      U      R      D      S
ALL = [True, True, True, True, True]


@pytest.mark.parametrize(
    "position, width, height, blocked, expected",
    [
        ((0, 0), 5, 5, (), [False, False, True, True, True]),
        ((4, 0), 5, 5, (), [True, False, False, True, True]),
        ((4, 4), 5, 5, (), [True, True, False, False, True]),
        ((0, 4), 5, 5, (), [False, True, True, False, True]),
        ((2, 2), 5, 5, (), ALL),
        ((2, 0), 3, 2, (), [True, False, False, True, True]),
        ((2, 2), 5, 5, [(1, 2), (2, 3)], [False, True, True, False, True]),
        ((2, 2), 5, 5, [(1, 2), (2, 1), (3, 2), (2, 3)], [False, False, False, False, True]),
        ((2, 2), 5, 5, [(2, 2)], ALL),  # STAY stays available even on a masked node
        ((0, 0), 1, 1, (), [False, False, False, False, True]),
        ((0, 0), 5, 5, [np.array([1, 0])], [False, False, False, True, True]),
    ],
)
def test_move_mask_allows_moves_on_the_grid_into_unmasked_nodes(position, width, height, blocked, expected):
    mask = move_mask(position, width, height, blocked)
    assert mask.dtype == bool
    assert mask.shape == (N_ACTIONS,)
    assert mask.tolist() == expected


@settings(max_examples=300, deadline=None)
@given(
    st.integers(1, 7).flatmap(
        lambda w: st.integers(1, 7).flatmap(
            lambda h: st.tuples(
                st.just(w),
                st.just(h),
                st.tuples(st.integers(0, w - 1), st.integers(0, h - 1)),
                st.sets(st.tuples(st.integers(0, w - 1), st.integers(0, h - 1)), max_size=w * h),
            )
        )
    )
)
def test_move_mask_never_leaves_the_grid_or_enters_a_blocked_node(case):
    width, height, position, blocked = case
    mask = move_mask(position, width, height, blocked)
    assert mask[Action.STAY]
    for a in range(4):
        x, y = np.array(position) + MOVES[a]
        on_grid = 0 <= x < width and 0 <= y < height
        assert mask[a] == (on_grid and (int(x), int(y)) not in blocked)


# -- collisions -----------------------------------------------------------------------


def step(before, actions):
    return np.array(before) + MOVES[list(actions)]


@pytest.mark.parametrize(
    "before, actions, pairs",
    [
        pytest.param([(0, 0), (1, 1)], (R, U), [(0, 1)], id="vertex-both-move-in"),
        pytest.param([(0, 0), (1, 0)], (S, L), [(0, 1)], id="vertex-into-a-robot-that-stays"),
        pytest.param([(0, 0), (1, 0)], (R, L), [(0, 1)], id="swap"),
        pytest.param([(0, 0), (1, 0)], (R, D), [], id="follow-into-vacated-node"),
        pytest.param([(0, 0), (1, 0), (1, 1), (0, 1)], (R, D, L, U), [], id="rotation-4-robots"),
        pytest.param([(0, 0), (1, 0), (1, 1)], (R, D, L), [], id="rotation-3-robots"),
        pytest.param([(0, 0), (1, 0)], (S, S), [], id="all-stay"),
        pytest.param([(0, 0), (2, 0), (1, 1)], (R, L, U), [(0, 1), (0, 2), (1, 2)], id="three-into-one-node"),
        pytest.param([(0, 0), (1, 0), (5, 5), (6, 5)], (S, S, R, L), [(2, 3)], id="only-the-swapping-pair"),
    ],
)
def test_collision_pairs(before, actions, pairs):
    after = step(before, actions)
    assert collision_pairs(np.array(before), after) == pairs
    assert has_collision(np.array(before), after) is bool(pairs)


@settings(max_examples=200, deadline=None)
@given(
    st.integers(2, 4).flatmap(
        lambda n: st.tuples(
            st.lists(st.lists(st.integers(0, 3), min_size=n, max_size=n, unique=True), min_size=1, max_size=6),
            st.lists(st.lists(st.integers(0, 3), min_size=n, max_size=n), min_size=6, max_size=6),
        )
    )
)
def test_the_batched_collision_rule_is_the_scalar_one(steps):
    befores, afters = steps
    before, after = np.array(befores), np.array(afters[: len(befores)])
    expected = [has_collision(b.tolist(), a.tolist()) for b, a in zip(before, after, strict=True)]
    assert collide(before, after).tolist() == expected


def test_collision_pairs_accept_lists():
    assert collision_pairs([(0, 0), (1, 0)], [(1, 0), (0, 0)]) == [(0, 1)]


# -- observation modes ----------------------------------------------------------------


def test_obs_modes_are_paper_and_extended():
    assert OBS_MODES == ("paper", "extended")
    for mode in OBS_MODES:
        assert check_obs_mode(mode) == mode


@pytest.mark.parametrize("bad", ["foo", "Paper", "", None, 12])
def test_check_obs_mode_rejects_unknown_modes_naming_them(bad):
    with pytest.raises(ValueError, match="obs_mode"):
        check_obs_mode(bad)


@pytest.mark.parametrize(
    "state_size, obs_mode, expected",
    [
        (CONFLICT_STATE_SIZE, "paper", 12),
        (CONFLICT_STATE_SIZE, "extended", 17),
        (FREE_STATE_SIZE, "paper", 2),
        (FREE_STATE_SIZE, "extended", 7),
    ],
)
def test_network_input_size(state_size, obs_mode, expected):
    assert network_input_size(state_size, obs_mode) == expected


@pytest.mark.parametrize("batch_shape", [(), (3,), (2, 4)])
def test_network_input_paper_is_the_state_and_extended_appends_mask_bits(batch_shape):
    rng = np.random.default_rng(0)
    states = rng.integers(-1, 2, size=batch_shape + (12,))
    masks = rng.integers(0, 2, size=batch_shape + (5,)).astype(np.int8)
    paper = network_input(states, masks, "paper")
    extended = network_input(states, masks, "extended")
    assert paper.dtype == extended.dtype == np.float32
    assert paper.shape == batch_shape + (12,)
    assert extended.shape == batch_shape + (17,)
    np.testing.assert_array_equal(paper, states)
    np.testing.assert_array_equal(extended[..., :12], states)
    np.testing.assert_array_equal(extended[..., 12:], masks)


def test_network_input_accepts_bool_masks():
    out = network_input(np.zeros(12), np.array([True, False, True, False, True]), "extended")
    assert out[12:].tolist() == [1, 0, 1, 0, 1]


def test_network_input_rejects_an_unknown_mode():
    with pytest.raises(ValueError, match="obs_mode"):
        network_input(np.zeros(12), np.ones(5), "foo")


def test_conflict_state_own_node_comes_first_even_when_shared():
    positions = np.array([(1, 0), (1, 0)])
    targets = np.array([(0, 0), (1, 1)])
    assert conflict_state(1, positions, targets)[:3].tolist() == [0, 1, 1]
