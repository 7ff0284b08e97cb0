"""Distinct goal nodes on the conflict board (``core.distinct_targets``): what a robot
tells its conflict policy when it infers one goal node for two robots."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.core import CLOCKWISE, distinct_targets


def goal_nodes(targets, origin):
    o = np.asarray(origin)
    return [tuple(g) for g in np.clip(np.asarray(targets), o, o + 1).tolist()]


def test_two_robots_in_a_row_heading_the_same_way_get_distinct_goal_nodes():
    # R0 top-left, R1 top-right, both searching two nodes to the right: one goal node (top-right)
    positions, targets = np.array([(0, 0), (1, 0)]), np.array([(2, 0), (3, 0)])
    out = distinct_targets(positions, targets, (0, 0), np.array([0, 1]))
    assert out[1].tolist() == [3, 0]  # R1 is on its goal node: keeps its target
    assert out[0].tolist() == [1, 1]  # R0: the free board node nearest its target


def test_distinct_goal_nodes_are_left_alone():
    positions, targets = np.array([(0, 0), (1, 1)]), np.array([(2, -1), (-1, 2)])
    assert np.array_equal(distinct_targets(positions, targets, (0, 0), np.array([4, 2])), targets)


def test_five_robots_on_a_board_after_a_collision_keep_what_they_cannot_change():
    # two robots on one node (a collision): five on four nodes, all heading for one corner
    positions = np.array([(0, 0), (1, 0), (1, 1), (0, 1), (0, 1)])
    targets = np.array([(2, 0)] * 5)
    out = distinct_targets(positions, targets, (0, 0), np.arange(5))
    nodes = goal_nodes(out, (0, 0))
    assert sorted(set(nodes)) == [(0, 0), (0, 1), (1, 0), (1, 1)]  # every board node used
    assert nodes.count((1, 0)) == 2  # the one left without a free node keeps its target


boards = st.integers(2, 4).flatmap(
    lambda n: st.tuples(
        st.permutations(range(4)).map(lambda p: p[:n]),
        st.lists(st.tuples(st.integers(-3, 4), st.integers(-3, 4)), min_size=n, max_size=n),
        st.permutations(range(10)).map(lambda p: p[:n]),
        st.tuples(st.integers(0, 3), st.integers(0, 3)),
        st.randoms(use_true_random=False),
    )
)


@settings(max_examples=300, deadline=None)
@given(boards)
def test_every_robot_on_the_board_gets_a_distinct_goal_node_whoever_computes_it(case):
    """Goal nodes come out distinct; robots whose goal node nobody else had keep their
    target; and the result does not depend on the order the robots are listed in (each
    robot lists itself first), so board mates with one picture build one instance."""
    slots, targets, ids, origin, rnd = case
    positions = np.asarray(origin) + CLOCKWISE[list(slots)]
    targets = np.asarray(targets) + np.asarray(origin)
    ids = np.asarray(ids)
    out = distinct_targets(positions, targets, origin, ids)
    nodes = goal_nodes(out, origin)
    assert len(set(nodes)) == len(nodes)
    before = goal_nodes(targets, origin)
    for r, g in enumerate(before):
        if before.count(g) == 1:
            assert out[r].tolist() == targets[r].tolist()
    order = list(range(len(ids)))
    rnd.shuffle(order)
    shuffled = distinct_targets(positions[order], targets[order], origin, ids[order])
    assert np.array_equal(shuffled, out[order])
