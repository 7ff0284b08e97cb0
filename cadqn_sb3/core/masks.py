"""Available actions: moves that stay on the grid and do not enter a masked node."""

from collections.abc import Iterable

import numpy as np

from cadqn_sb3.core.actions import MOVES, Action


def move_mask(
    position: np.ndarray | tuple[int, int],
    width: int,
    height: int,
    blocked: Iterable[tuple[int, int]] = (),
) -> np.ndarray:
    """Boolean ``(5,)`` mask of the actions available at ``position``.

    A move is available when its destination lies on the ``width`` x ``height`` grid and
    is not in ``blocked``. STAY is always available.
    """
    blocked_set = {tuple(int(c) for c in b) for b in blocked}
    dest = np.asarray(position, dtype=np.int64) + MOVES
    mask = (dest[:, 0] >= 0) & (dest[:, 0] < width) & (dest[:, 1] >= 0) & (dest[:, 1] < height)
    for a in range(len(MOVES)):
        if mask[a] and (int(dest[a, 0]), int(dest[a, 1])) in blocked_set:
            mask[a] = False
    mask[Action.STAY] = True
    return mask
