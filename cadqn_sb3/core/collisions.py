"""Collision rules for simultaneous moves.

A collision is two robots on one node after a step (vertex collision) or two robots
exchanging nodes (swap collision). A robot may move into a node that another robot
leaves in the same step.
"""

import numpy as np


def collision_pairs(before: np.ndarray, after: np.ndarray) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, of robots that collide in the step ``before -> after``.

    :param before: ``(n, 2)`` node coordinates before the step.
    :param after: ``(n, 2)`` node coordinates after the step.
    """
    before = np.asarray(before)
    after = np.asarray(after)
    n = len(before)
    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            vertex = np.array_equal(after[i], after[j])
            swap = np.array_equal(after[i], before[j]) and np.array_equal(after[j], before[i])
            if vertex or swap:
                pairs.append((i, j))
    return pairs


def has_collision(before: np.ndarray, after: np.ndarray) -> bool:
    """Whether any two robots collide in the step ``before -> after``."""
    return bool(collision_pairs(before, after))
