"""Task allocation (paper eq. 5-6) against brute force, and its capacity constraints."""

from itertools import product

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.runtime.allocation import allocate


def brute_force(cost: np.ndarray, need: np.ndarray, forbidden: np.ndarray) -> tuple[int, float]:
    """(most assignments, least cost among those) over every assignment."""
    r, t = cost.shape
    best = (0, 0.0)
    for choice in product(range(-1, t), repeat=r):
        counts = np.bincount([c for c in choice if c >= 0], minlength=t)
        if (counts > need).any() or any(c >= 0 and forbidden[k, c] for k, c in enumerate(choice)):
            continue
        n = sum(c >= 0 for c in choice)
        total = sum(cost[k, c] for k, c in enumerate(choice) if c >= 0)
        if n > best[0] or (n == best[0] and total < best[1] - 1e-9):
            best = (n, total)
    return best


@settings(max_examples=200, deadline=None)
@given(
    r=st.integers(1, 4),
    t=st.integers(1, 3),
    seed=st.integers(0, 10_000),
    forbid=st.floats(0, 0.5),
)
def test_allocation_is_optimal_like_brute_force(r, t, seed, forbid):
    rng = np.random.default_rng(seed)
    cost = rng.uniform(0, 30, size=(r, t)).round(1)
    need = rng.integers(0, 3, size=t)
    forbidden = rng.uniform(size=(r, t)) < forbid
    out = allocate(cost, need, forbidden)
    counts = np.bincount(out[out >= 0], minlength=t)
    assert (counts <= need).all()  # a target takes at most its remaining need
    assert not any(forbidden[k, j] for k, j in enumerate(out) if j >= 0)
    n, total = brute_force(cost, need, forbidden)
    assert (out >= 0).sum() == n
    assert np.isclose(sum(cost[k, j] for k, j in enumerate(out) if j >= 0), total)


def test_an_mrt_takes_as_many_robots_as_it_needs_the_nearest_first():
    cost = np.array([[5.0, 40.0], [1.0, 40.0], [3.0, 40.0], [2.0, 50.0]])
    out = allocate(cost, np.array([2, 1]))
    assert sorted(np.flatnonzero(out == 0).tolist()) == [1, 3]  # the two nearest take the MRT
    assert (out == 1).sum() == 1


def test_each_robot_takes_at_most_one_target():
    out = allocate(np.array([[1.0, 2.0, 3.0]]), np.array([1, 1, 1]))
    assert out.tolist() == [0]


def test_no_targets_or_no_need_assigns_nothing():
    assert allocate(np.zeros((2, 0)), np.zeros(0, dtype=int)).tolist() == [-1, -1]
    assert allocate(np.ones((2, 2)), np.array([0, 0])).tolist() == [-1, -1]


def test_it_is_not_greedy():
    # greedy (cheapest pair first) gives robot 0 target 0 and robot 1 target 1: 1 + 10
    cost = np.array([[1.0, 2.0], [2.0, 10.0]])
    assert allocate(cost, np.array([1, 1])).tolist() == [1, 0]  # 2 + 2
