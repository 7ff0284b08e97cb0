"""The context-aware grid: lattice clipping, deformation onto sensed objects (the paper's
d_x / d_y example), distinct nodes and boundaries."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.runtime.context_grid import (
    assign_nodes,
    build_lattice,
    deformation_matrices,
    deformed_positions,
    full_grid,
)

D = 7.5
FAR = 1e4  # boundaries that clip nothing


def node_xy(lattice, row, col):
    return lattice.positions[lattice.index[row, col]]


def test_deformation_matches_the_papers_dx_dy_example():
    """Paper Sec. II-B, grid B of Fig. 'Context-aware grid': three objects near nodes
    (row 0, col 1), (row 2, col 3), (row 3, col 1) of a 4x4 grid. The paper draws theta_1
    and theta_3 from the object to its node and theta_2 from the node to the object."""
    hale = np.array([500.0, 500.0])
    lattice = build_lattice(hale, 4, D, FAR, (FAR, FAR))
    off = {3: np.array([-0.8, 0.6]), 1: np.array([0.9, -1.2]), 2: np.array([1.5, 2.0])}  # object - node
    nodes = {3: (0, 1), 1: (2, 3), 2: (3, 1)}
    objects = np.array([node_xy(lattice, *nodes[k]) + off[k] for k in (1, 2, 3)])
    node_of = assign_nodes(lattice, objects, np.array([1, 2, 3]))
    grid = full_grid(lattice, deformed_positions(lattice, objects, node_of))
    d_x, d_y = deformation_matrices(grid)
    c1, s1 = -off[1]  # d_1 cos(theta_1), d_1 sin(theta_1): object -> node
    c2, s2 = off[2]  # node -> object
    c3, s3 = -off[3]  # object -> node
    paper_dx = np.array([[D - c3, D + c3, D], [D, D, D], [D, D, D - c1], [D + c2, D - c2, D]])
    paper_dy = np.array([[D, D - s3, D, D], [D, D, D, D + s1], [D, D - s2, D, D - s1]])
    np.testing.assert_allclose(d_x, paper_dx)
    np.testing.assert_allclose(d_y, paper_dy)
    for k, (row, col) in zip((1, 2, 3), (nodes[1], nodes[2], nodes[3]), strict=True):
        np.testing.assert_allclose(grid[row, col], objects[k - 1])


def test_lattice_is_centred_on_the_hale_with_row_zero_on_top():
    lattice = build_lattice(np.array([45.0, 45.0]), 5, D, 15.0, (90.0, 90.0))
    assert len(lattice.positions) == 25
    np.testing.assert_allclose(node_xy(lattice, 2, 2), [45, 45])
    np.testing.assert_allclose(node_xy(lattice, 0, 4), [60, 60])  # top right
    np.testing.assert_allclose(node_xy(lattice, 4, 0), [30, 30])  # bottom left


def test_nodes_beyond_the_area_are_not_generated():
    lattice = build_lattice(np.array([5.0, 80.0]), 5, D, 15.0, (90.0, 90.0))
    assert (lattice.index[:, :2] == -1).all()  # columns at x = -10 and -2.5 lie outside
    assert (lattice.index[0, :] == -1).all()  # the row at y = 95 lies outside
    assert (lattice.index[1:, 2:] >= 0).all()


def test_nodes_beyond_the_swarm_boundary_are_not_generated():
    lattice = build_lattice(np.array([45.0, 45.0]), 5, 10.0, 15.0, (90.0, 90.0))
    assert len(lattice.positions) == 9  # offsets +-20 m lie beyond the 15 m swarm box
    assert np.all(np.abs(lattice.positions - 45.0) <= 15.0)


def test_equidistant_objects_go_by_id():
    lattice = build_lattice(np.array([50.0, 50.0]), 2, 10.0, FAR, (FAR, FAR))
    target = node_xy(lattice, 0, 0)
    objects = np.array([target + (0.0, 3.0), target + (-3.0, 0.0)])  # both 3 m from node (0, 0)
    node_of = assign_nodes(lattice, objects, np.array([7, 4]))
    assert node_of[1] == lattice.index[0, 0]  # id 4 wins the node
    assert node_of[0] != node_of[1]


def test_more_objects_than_nodes_leaves_the_furthest_without_one():
    lattice = build_lattice(np.array([50.0, 50.0]), 2, 10.0, FAR, (FAR, FAR))
    objects = lattice.positions.copy()
    extra = np.vstack([objects, [[200.0, 200.0]]])
    node_of = assign_nodes(lattice, extra, np.arange(5))
    assert node_of[:4].tolist() == [0, 1, 2, 3] and node_of[4] == -1


@settings(max_examples=150, deadline=None)
@given(
    hale=st.tuples(st.floats(0, 90), st.floats(0, 90)),
    objects=st.lists(st.tuples(st.floats(-20, 110), st.floats(-20, 110)), min_size=1, max_size=12),
    size=st.integers(2, 6),
    reserve_own=st.booleans(),
)
def test_every_sensed_object_gets_its_own_node_and_no_node_leaves_the_boundaries(hale, objects, size, reserve_own):
    lattice = build_lattice(np.array(hale), size, 30.0 / (size - 1), 15.0, (90.0, 90.0))
    objects = np.array(objects)
    g = len(lattice.positions)
    taken = np.zeros(g, dtype=bool)
    if reserve_own and g:
        taken[0] = True
    node_of = assign_nodes(lattice, objects, np.arange(len(objects)), taken)
    placed = node_of[node_of >= 0]
    assert len(set(placed.tolist())) == len(placed)  # distinct
    assert not taken[placed].any()
    assert len(placed) == min(len(objects), g - int(taken.sum()))  # as many as there are free nodes
    pos = deformed_positions(lattice, objects, node_of)
    for p in (lattice.positions, pos):
        assert np.all(p >= np.maximum(np.array(hale) - 15.0, 0) - 1e-9)
        assert np.all(p <= np.minimum(np.array(hale) + 15.0, 90.0) + 1e-9)
    inside = np.all((objects >= lattice.lo) & (objects <= lattice.hi), axis=1) & (node_of >= 0)
    np.testing.assert_allclose(pos[node_of[inside]], objects[inside])  # the node sits on the object


@pytest.mark.parametrize("size", [3, 5, 7])
def test_undeformed_grid_has_equal_gaps(size):
    lattice = build_lattice(np.array([500.0, 500.0]), size, D, FAR, (FAR, FAR))
    d_x, d_y = deformation_matrices(full_grid(lattice, lattice.positions))
    assert d_x.shape == (size, size - 1) and d_y.shape == (size - 1, size)
    np.testing.assert_allclose(d_x, D)
    np.testing.assert_allclose(d_y, D)
