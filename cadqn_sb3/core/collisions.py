"""Collision rules for simultaneous moves.

A collision is two robots on one node after a step (vertex collision) or two robots
exchanging nodes (swap collision). A robot may move into a node that another robot
leaves in the same step.
"""

from collections.abc import Hashable, Sequence

import numpy as np

Positions = np.ndarray | Sequence[Hashable]


def _keys(positions: Positions) -> list:
    """Node identities: rows of an ``(n, 2)`` array as tuples, or the items of a sequence."""
    if isinstance(positions, np.ndarray) and positions.ndim == 2:
        return [tuple(row) for row in positions.tolist()]
    return list(positions)


def collision_pairs(before: Positions, after: Positions) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, of robots that collide in the step ``before -> after``.

    :param before: the robots' nodes before the step: ``(n, 2)`` coordinates or any
        sequence of hashable node identities (e.g. node indices).
    :param after: the robots' nodes after the step, in the same form.
    """
    b, a = _keys(before), _keys(after)
    n = len(b)
    return [(i, j) for i in range(n) for j in range(i + 1, n) if a[i] == a[j] or (a[i] == b[j] and a[j] == b[i])]


def has_collision(before: Positions, after: Positions) -> bool:
    """Whether any two robots collide in the step ``before -> after``."""
    b, a = _keys(before), _keys(after)
    if len(set(a)) < len(a):
        return True
    return any(a[i] == b[j] and a[j] == b[i] for i in range(len(a)) for j in range(i + 1, len(a)))


def collide(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """``(m,)`` bool: whether any two robots collide in each of ``m`` steps at once, the
    rule of :func:`has_collision` for ``(m, n)`` integer node identities."""
    before, after = np.asarray(before), np.asarray(after)
    n = before.shape[1]
    vertex = (after[:, :, None] == after[:, None, :]).sum(axis=(1, 2)) > n
    swap = (after[:, :, None] == before[:, None, :]) & (after[:, None, :] == before[:, :, None])
    return vertex | (swap & ~np.eye(n, dtype=bool)).any(axis=(1, 2))
