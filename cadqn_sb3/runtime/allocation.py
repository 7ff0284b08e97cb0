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
    out = np.full(r, -1, dtype=np.int64)
    need = np.minimum(np.asarray(need, dtype=np.int64), r)  # more copies than robots never help
    slots = np.arange(t).repeat(need)
    if r == 0 or slots.size == 0:
        return out
    c = cost[:, slots]
    if forbidden is not None:
        c = np.where(np.asarray(forbidden)[:, slots], FORBIDDEN, c)
    rows, cols = linear_sum_assignment(c)
    ok = c[rows, cols] < FORBIDDEN
    out[rows[ok]] = slots[cols[ok]]
    return out
