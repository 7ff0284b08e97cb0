"""Available actions: moves that stay on the grid and do not enter a masked node."""

from collections.abc import Iterable

import numpy as np

from cadqn_sb3.core.actions import MOVES, Action

#: The moves' ``(dx, dy)`` as plain ints.
_STEPS = MOVES.tolist()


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
    x, y = (int(c) for c in position)
    mask = [0 <= x + dx < width and 0 <= y + dy < height and (x + dx, y + dy) not in blocked_set for dx, dy in _STEPS]
    mask[Action.STAY] = True
    return np.array(mask)
