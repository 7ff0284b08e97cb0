"""Task allocation (paper eq. 5-6), solved by each robot over what *it* senses.

minimise ``sum_kj C_kj x_kj`` subject to each robot taking at most one target and target
``j`` at most its remaining need ``L_j``, over as many assignments as can be made (with
only the ``<=`` constraints the empty assignment would be "optimal"; the paper allocates
every robot it can). It is an exact rectangular assignment: target ``j`` is repeated
``L_j`` times and :func:`scipy.optimize.linear_sum_assignment` matches robots to the
copies. Forbidden pairs (a robot that already visited the target, or lacks its
resource) cost a large constant, so the solver first makes as many *allowed*
assignments as it can and then minimises their cost; forbidden pairs it had to fill a
complete matching with are dropped from the answer.
"""

import numpy as np
from scipy.optimize import linear_sum_assignment

FORBIDDEN = 1e9


def allocate(cost: np.ndarray, need: np.ndarray, forbidden: np.ndarray | None = None) -> np.ndarray:
    """Target index for each robot, or -1 when it gets none.

    :param cost: ``(R, T)`` cost of robot ``k`` taking target ``j`` (distances, m).
    :param need: ``(T,)`` remaining need of each target (integers >= 0).
    :param forbidden: ``(R, T)`` bool pairs that may not be assigned.
    """
    cost = np.asarray(cost, dtype=float)
    r, t = cost.shape
    need = np.minimum(np.asarray(need, dtype=np.int64), r)  # more copies than robots never help
    slots = np.arange(t).repeat(need).tolist()  # the target of each copy
    out = [-1] * r  # (the problem is small: plain lists cost less than numpy calls)
    if r and slots:
        once = slots == list(range(t))  # every target once: the matrices as they are
        c = cost if once else cost[:, slots]
        if forbidden is not None:
            forbidden = np.asarray(forbidden)
            c = np.where(forbidden if once else forbidden[:, slots], FORBIDDEN, c)
        for row, col in zip(*(a.tolist() for a in linear_sum_assignment(c)), strict=True):
            if c[row, col] < FORBIDDEN:
                out[row] = slots[col]
    return np.array(out, dtype=np.int64)
