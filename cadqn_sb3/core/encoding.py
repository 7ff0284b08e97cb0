"""The CA-DQN state encodings (paper Sec. II-D).

* Conflict state: the 2x2 context region read clockwise from the robot's own node,
  3 numbers a node: own node ``[sign(xT-x), sign(yT-y), 1]``, a node with another robot
  ``[sign(xTn-xn), sign(yTn-yn), 0]``, an empty node ``[0, 0, 0]``.
* Conflict-free state: ``[sign(xT-x), sign(yT-y)]``.

``sign`` is the paper's ``floor(v/|v|)`` with 0 where v = 0.
"""

import numpy as np

#: The 2x2 region's nodes as offsets from its top-left node, in clockwise order
#: on screen (y downwards): top-left, top-right, bottom-right, bottom-left.
CLOCKWISE = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=np.int64)
CLOCKWISE.setflags(write=False)

CONFLICT_STATE_SIZE = 12
FREE_STATE_SIZE = 2


def sign(v: np.ndarray | float) -> np.ndarray:
    """Elementwise -1, 0 or +1 (the paper's ``floor(v/|v|)``, 0 at v = 0), as float32."""
    return np.sign(np.asarray(v, dtype=np.float64)).astype(np.float32)


def conflict_free_state(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The 2-number conflict-free state of a robot at ``position`` heading for ``target``."""
    return sign(np.asarray(target) - np.asarray(position))


def conflict_state(
    own: int,
    positions: np.ndarray,
    targets: np.ndarray,
    origin: tuple[int, int] | np.ndarray = (0, 0),
) -> np.ndarray:
    """The 12-number conflict state of robot ``own``.

    :param own: index of the robot whose state this is; it must stand in the region.
    :param positions: ``(n, 2)`` node coordinates of the robots (any robots outside the
        2x2 region are ignored).
    :param targets: ``(n, 2)`` coordinates of each robot's target (may lie outside).
    :param origin: coordinates of the region's top-left node.
    :return: float32 array of 12 numbers.
    """
    positions = np.asarray(positions)
    targets = np.asarray(targets)
    nodes = CLOCKWISE + np.asarray(origin)
    at_node = np.all(positions[None, :, :] == nodes[:, None, :], axis=2)  # (4, n)
    own_slot = np.flatnonzero(at_node[:, own])
    if own_slot.size != 1:
        raise ValueError(f"robot {own} at {positions[own].tolist()} is not in the 2x2 region at {list(origin)}")
    state = np.zeros((4, 3), dtype=np.float32)
    for k in range(4):
        slot = (own_slot[0] + k) % 4
        occupants = np.flatnonzero(at_node[slot])
        if occupants.size:
            r = occupants[0]
            state[k, :2] = sign(targets[r] - positions[r])
            state[k, 2] = 1.0 if r == own else 0.0
    return state.reshape(CONFLICT_STATE_SIZE)
