"""The conflict game's board: the 2x2 region as a 4-cycle and its joint-move graph.

The reference sets here are derived independently of the library: a forward BFS on
coordinates with the core move table, and the cyclic order of the robots around the board.
"""

from collections import deque
from itertools import permutations, product

import numpy as np
import pytest

from cadqn_sb3.core import CLOCKWISE, MOVES, Action
from cadqn_sb3.envs.conflict_board import (
    NEXT_NODE,
    NODE_MASK,
    apply_joint_action,
    collides,
    configurations,
    distances_from,
    node_index,
    optimal_joint_action,
    steps_to_goal,
    successors,
)

ROBOT_COUNTS = (2, 3, 4)
BOARD_NODES = {tuple(int(c) for c in xy) for xy in CLOCKWISE}
node_of = {xy: k for k, xy in enumerate(tuple(int(c) for c in xy) for xy in CLOCKWISE)}


def reference_successors(config):
    """Collision-free joint moves on coordinates, straight from the spec's rules."""
    here = [tuple(int(c) for c in CLOCKWISE[k]) for k in config]
    options = []
    for xy in here:
        dests = [(xy[0] + int(dx), xy[1] + int(dy)) for dx, dy in MOVES]
        options.append([d for d in dests if d in BOARD_NODES])
    out = set()
    for after in product(*options):
        vertex = len(set(after)) < len(after)
        swap = any(after[i] == here[j] and after[j] == here[i] for i in range(len(here)) for j in range(i + 1, len(here)))
        if not (vertex or swap):
            out.add(tuple(node_of[xy] for xy in after))
    return out


def reference_distances(config):
    dist = {config: 0}
    queue = deque([config])
    while queue:
        c = queue.popleft()
        for nxt in reference_successors(c):
            if nxt not in dist:
                dist[nxt] = dist[c] + 1
                queue.append(nxt)
    return dist


def cyclic_order(config):
    """The robots read clockwise around the board from node 0, rotated to start at robot 0."""
    order = [config.index(k) for k in range(4) if k in config]
    r = order.index(0)
    return tuple(order[r:] + order[:r])


def all_configs(n):
    return list(permutations(range(4), n))


# -- nodes ------------------------------------------------------------------------------


@pytest.mark.parametrize("k", range(4))
def test_node_index_inverts_clockwise(k):
    assert node_index(CLOCKWISE[k]) == k
    assert node_index(tuple(CLOCKWISE[k])) == k


@pytest.mark.parametrize("xy", [(2, 0), (-1, 0), (0, -1), (1, 2), (5, 5)])
def test_node_index_is_minus_one_off_the_board(xy):
    assert node_index(xy) == -1


@pytest.mark.parametrize(
    "node, mask",
    [
        (0, [False, False, True, True, True]),  # top-left: RIGHT, DOWN
        (1, [True, False, False, True, True]),  # top-right: LEFT, DOWN
        (2, [True, True, False, False, True]),  # bottom-right: LEFT, UP
        (3, [False, True, True, False, True]),  # bottom-left: UP, RIGHT
    ],
)
def test_node_mask_on_every_corner(node, mask):
    assert NODE_MASK[node].tolist() == mask


@pytest.mark.parametrize("node, action", [(k, a) for k in range(4) for a in Action])
def test_next_node_follows_the_move_table(node, action):
    dest = tuple(int(c) for c in CLOCKWISE[node] + MOVES[action])
    assert NEXT_NODE[node, action] == node_of.get(dest, -1)


def test_a_move_off_the_board_is_a_stay():
    assert apply_joint_action((0, 2), (Action.UP, Action.RIGHT)) == (0, 2)
    assert apply_joint_action((0, 2), (Action.RIGHT, Action.LEFT)) == (1, 3)


def test_configurations_are_all_placements_on_distinct_nodes():
    for n in ROBOT_COUNTS:
        configs = configurations(n)
        assert len(configs) == len(set(configs)) == {2: 12, 3: 24, 4: 24}[n]
        assert set(configs) == set(all_configs(n))


# -- the joint-move graph ----------------------------------------------------------------


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_successors_are_exactly_the_collision_free_joint_moves(n):
    for config in all_configs(n):
        assert {nxt for _, nxt in successors(config)} == reference_successors(config)


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_successors_never_collide_and_stay_on_the_board(n):
    for config in all_configs(n):
        for actions, nxt in successors(config):
            assert all(NODE_MASK[k, a] for k, a in zip(config, actions, strict=True))
            assert apply_joint_action(config, actions) == nxt
            assert len(set(nxt)) == n
            assert all(0 <= k < 4 for k in nxt)
            assert not collides(config, nxt)


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_successors_are_in_lexicographic_joint_action_order(n):
    for config in all_configs(n):
        actions = [a for a, _ in successors(config)]
        assert actions == sorted(actions)
        assert len(actions) == len(set(actions))


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_every_collision_free_joint_step_can_be_reversed(n):
    # The claim steps_to_goal relies on: the move graph is undirected.
    for config in all_configs(n):
        for _, nxt in successors(config):
            assert config in {back for _, back in successors(nxt)}, (config, nxt)


def test_four_robots_can_only_rotate_or_stay():
    nxt = {c for _, c in successors((0, 1, 2, 3))}
    assert nxt == {(0, 1, 2, 3), (1, 2, 3, 0), (3, 0, 1, 2)}


# -- reachability -------------------------------------------------------------------------


def test_with_two_robots_every_placement_is_reachable():
    for config in all_configs(2):
        assert set(distances_from(config)) == set(all_configs(2))


@pytest.mark.parametrize("n", [3, 4])
def test_with_three_or_four_robots_exactly_the_cyclic_order_preserving_placements_are_reachable(n):
    for config in all_configs(n):
        same_order = {c for c in all_configs(n) if cyclic_order(c) == cyclic_order(config)}
        assert set(distances_from(config)) == same_order
        assert len(same_order) == {3: 12, 4: 4}[n]


def test_four_robot_reachable_set_is_the_rotations():
    start = (0, 2, 1, 3)
    rotations = {tuple((k + r) % 4 for k in start) for r in range(4)}
    assert set(distances_from(start)) == rotations


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_steps_to_goal_is_the_forward_shortest_path_length(n):
    for start in all_configs(n):
        forward = reference_distances(start)
        for goals in all_configs(n):
            assert steps_to_goal(start, goals) == forward.get(goals)


@pytest.mark.parametrize(
    "start, goals, steps",
    [
        ((0, 1), (0, 1), 0),
        ((0, 1), (1, 2), 1),  # both step clockwise, R0 following into the node R1 leaves
        ((0, 1), (1, 0), 3),  # swapping places means going round: 3 joint steps
        ((0, 2), (2, 0), 2),
        ((0, 1, 2), (0, 2, 1), None),  # reverses the cyclic order
        ((0, 1, 2, 3), (2, 3, 0, 1), 2),
        ((0, 1, 2, 3), (1, 0, 2, 3), None),
    ],
)
def test_steps_to_goal_hand_worked_cases(start, goals, steps):
    assert steps_to_goal(start, goals) == steps


# -- the exact solver ---------------------------------------------------------------------


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_optimal_joint_action_leads_along_a_shortest_path(n):
    for goals in all_configs(n):
        for start in distances_from(goals):
            config, k = start, steps_to_goal(start, goals)
            for _ in range(k):
                actions = optimal_joint_action(config, goals)
                nxt = apply_joint_action(config, actions)
                assert not collides(config, nxt)
                assert all(NODE_MASK[c, a] for c, a in zip(config, actions, strict=True))
                assert steps_to_goal(nxt, goals) == steps_to_goal(config, goals) - 1
                config = nxt
            assert config == goals


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_optimal_joint_action_at_the_goal_is_all_stay(n):
    for goals in all_configs(n):
        assert optimal_joint_action(goals, goals) == (Action.STAY,) * n


@pytest.mark.parametrize("start, goals", [((0, 1, 2), (0, 2, 1)), ((0, 1, 2, 3), (1, 0, 2, 3))])
def test_optimal_joint_action_rejects_unreachable_goals(start, goals):
    with pytest.raises(ValueError, match="unreachable"):
        optimal_joint_action(start, goals)


def test_optimal_joint_action_accepts_lists_and_numpy_ints():
    assert optimal_joint_action([0, 1], np.array([1, 2])) == optimal_joint_action((0, 1), (1, 2))
