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


#: ``SLOT[y][x]``: clockwise index of the region node at offset (x, y).
_SLOT = ((0, 1), (3, 2))
#: ``_FROM_SLOT[s]``: the clockwise indices read from slot ``s`` on.
_FROM_SLOT = tuple(np.roll(np.arange(4), -s) for s in range(4))


def _region_table(
    positions: np.ndarray, targets: np.ndarray, origin: tuple[int, int] | np.ndarray
) -> tuple[np.ndarray, list[int], np.ndarray]:
    """Each robot's target signs, its clockwise slot in the region (-1: outside), and the
    ``(4, 3)`` node table with the lowest-indexed occupant's signs on each node."""
    positions = np.asarray(positions)
    rel = (positions - np.asarray(origin)).tolist()
    signs = np.sign(np.asarray(targets) - positions).astype(np.float32)
    slots = [_SLOT[y][x] if 0 <= x <= 1 and 0 <= y <= 1 else -1 for x, y in rel]
    table = np.zeros((4, 3), dtype=np.float32)
    for r in reversed(range(len(slots))):
        if slots[r] >= 0:
            table[slots[r], :2] = signs[r]
    return signs, slots, table


def _own_row(table: np.ndarray, slot: int, own_signs: np.ndarray) -> np.ndarray:
    """The table read clockwise from ``slot``, with the robot itself on its own node."""
    row = table[_FROM_SLOT[slot]]  # np.roll(table, -slot, axis=0)
    row[0, :2] = own_signs
    row[0, 2] = 1.0
    return row.reshape(CONFLICT_STATE_SIZE)


def conflict_states(
    positions: np.ndarray, targets: np.ndarray, origin: tuple[int, int] | np.ndarray = (0, 0)
) -> np.ndarray:
    """The 12-number conflict state of every robot, as an ``(n, 12)`` float32 array.

    :param positions: ``(n, 2)`` node coordinates of the robots; robots outside the 2x2
        region at ``origin`` are seen by nobody and get a row of zeros.
    :param targets: ``(n, 2)`` coordinates of each robot's target (may lie outside).
    :param origin: coordinates of the region's top-left node.

    A node holding several robots (only after a collision) shows the robot itself on its
    own node, else the lowest-indexed occupant.
    """
    signs, slots, table = _region_table(positions, targets, origin)
    out = np.zeros((len(slots), CONFLICT_STATE_SIZE), dtype=np.float32)
    for i, s in enumerate(slots):
        if s >= 0:
            out[i] = _own_row(table, s, signs[i])
    return out


def conflict_state(
    own: int,
    positions: np.ndarray,
    targets: np.ndarray,
    origin: tuple[int, int] | np.ndarray = (0, 0),
) -> np.ndarray:
    """The 12-number conflict state of robot ``own`` (see :func:`conflict_states`),
    computed for that robot only.

    Raises ``ValueError`` if robot ``own`` is not in the region.
    """
    signs, slots, table = _region_table(positions, targets, origin)
    if slots[own] < 0:
        raise ValueError(f"robot {own} at {np.asarray(positions)[own].tolist()} is not in the 2x2 region at {list(origin)}")
    return _own_row(table, slots[own], signs[own])
