"""Distinct goal nodes on the 2x2 conflict board.

The conflict game gives every robot a distinct *goal node*, the board node nearest its
target (the coordinate-wise clip onto the board), and samples only such instances. A
robot in a mission infers its board mates' targets (the search step it takes itself,
the target its own allocation gives them), so two robots on a board may get one goal
node -- an instance the policy never saw, on which its joint moves collide.
:func:`distinct_targets` makes the goal nodes distinct by one rule that every robot on
the board applies alike to the same picture.
"""

from functools import lru_cache

import numpy as np

from cadqn_sb3.core.encoding import CLOCKWISE


def distinct_targets(
    positions: np.ndarray, targets: np.ndarray, origin: tuple[int, int] | np.ndarray, ids: np.ndarray
) -> np.ndarray:
    """``(n, 2)`` targets whose goal nodes on the board at ``origin`` are distinct.

    A goal node only one robot has stays its; of the robots sharing one, the nearest to
    it (L1, then the lower id) keeps it -- a robot already on it keeps it -- and each
    other, in the same order, gets the free board node nearest its target (Euclidean,
    then nearest the robot, then clockwise order) as its target instead. With more
    robots than board nodes (two on one node: only after a collision) a robot left no
    free node keeps its target.

    :param positions: ``(n, 2)`` node coordinates of the robots on the board.
    :param targets: ``(n, 2)`` their targets' coordinates (may lie off the board).
    :param ids: ``(n,)`` robot ids, the tie-break.
    """
    targets = np.asarray(targets)
    goals = distinct_goals(np.asarray(positions).tolist(), targets.tolist(), origin, np.asarray(ids).tolist())
    return np.array(goals, dtype=targets.dtype).reshape(targets.shape)


def distinct_goals(positions: list, targets: list, origin: tuple[int, int] | np.ndarray, ids: list[int]) -> list:
    """:func:`distinct_targets` on plain lists (``positions`` and ``targets``: pairs of
    numbers, ``ids``: ints), for a caller with a few robots at hand: a new list of the
    targets, each one replaced a board node ``(x, y)`` of ints."""
    ox, oy = origin
    x1, y1 = ox + 1, oy + 1
    goals = [
        (int(min(max(x, ox), x1)), int(min(max(y, oy), y1))) for x, y in targets
    ]  # each clipped onto the board (as np.clip)
    out = list(targets)
    if len(set(goals)) == len(goals):
        return out
    taken = {g for g in goals if goals.count(g) == 1}
    # the robots sharing a goal node, nearest it first (L1, then the lower id)
    shared = sorted(
        [
            (abs(g[0] - int(p[0])) + abs(g[1] - int(p[1])), int(i), r)
            for r, (g, p, i) in enumerate(zip(goals, positions, ids, strict=False))
            if g not in taken
        ]
    )
    board = [(int(ox + dx), int(oy + dy)) for dx, dy in _CLOCKWISE]
    for _, _, r in shared:
        goal = goals[r]
        if goal in taken:  # the free node nearest its target, then nearest the robot, then first clockwise
            (tx, ty), (px, py) = targets[r], positions[r]
            free = [
                (_length(tx - x, ty - y), abs(px - x) + abs(py - y), c, (x, y))
                for c, (x, y) in enumerate(board)
                if (x, y) not in taken
            ]
            if free:  # none only with five robots on the board (after a collision)
                goal = out[r] = min(free)[3]
        taken.add(goal)
    return out


#: The board's nodes as offsets from its origin, clockwise, as plain ints.
_CLOCKWISE = CLOCKWISE.tolist()


@lru_cache(maxsize=4096)
def _length(dx: float, dy: float) -> float:
    """``np.hypot(dx, dy)``, remembered: the gaps on a board are few small integers."""
    return float(np.hypot(dx, dy))
