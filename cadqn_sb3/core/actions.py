"""The paper's five grid actions and their moves.

Coordinates are (x, y) with the top-left node the origin, x to the right, y downwards,
so UP decreases y.
"""

from enum import IntEnum

import numpy as np


class Action(IntEnum):
    """The paper's action set {a_l, a_u, a_r, a_b, a_s}, in index order."""

    LEFT = 0
    UP = 1
    RIGHT = 2
    DOWN = 3
    STAY = 4


N_ACTIONS = len(Action)

#: ``MOVES[a]`` is the (dx, dy) step of action ``a``.
MOVES = np.array([(-1, 0), (0, -1), (1, 0), (0, 1), (0, 0)], dtype=np.int64)
MOVES.setflags(write=False)

ACTION_NAMES = tuple(a.name for a in Action)
