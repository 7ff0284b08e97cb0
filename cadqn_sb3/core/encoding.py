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


def _region_table(cells: list, signs: list, origin: tuple[int, int] | np.ndarray) -> tuple[list[int], list[list]]:
    """Each robot's clockwise slot in the region (-1: outside) and the 4 x 3 node table
    with the lowest-indexed occupant's target signs on each node, from the robots' nodes
    and target signs as plain lists (the region has four nodes, so Python beats numpy's
    per-call cost)."""
    ox, oy = origin
    slots = [_SLOT[y - oy][x - ox] if 0 <= x - ox <= 1 and 0 <= y - oy <= 1 else -1 for x, y in cells]
    table = [[0, 0, 0] for _ in range(4)]
    for r in reversed(range(len(slots))):
        if slots[r] >= 0:
            table[slots[r]] = [*signs[r], 0]
    return slots, table


def _cells_and_signs(positions: np.ndarray, targets: np.ndarray) -> tuple[list, list]:
    """The robots' nodes and their targets' signs (:func:`sign`'s values), as lists."""
    positions = np.asarray(positions)
    return positions.tolist(), np.sign(np.asarray(targets) - positions).tolist()


def _own_row(table: list[list], slot: int, own_signs: list) -> list:
    """The table read clockwise from ``slot``, with the robot itself on its own node."""
    return [*own_signs, 1] + [v for i in range(1, 4) for v in table[(slot + i) % 4]]


def conflict_states(positions: np.ndarray, targets: np.ndarray, origin: tuple[int, int] | np.ndarray = (0, 0)) -> np.ndarray:
    """The 12-number conflict state of every robot, as an ``(n, 12)`` float32 array.

    :param positions: ``(n, 2)`` node coordinates of the robots; robots outside the 2x2
        region at ``origin`` are seen by nobody and get a row of zeros.
    :param targets: ``(n, 2)`` coordinates of each robot's target (may lie outside).
    :param origin: coordinates of the region's top-left node.

    A node holding several robots (only after a collision) shows the robot itself on its
    own node, else the lowest-indexed occupant.
    """
    cells, signs = _cells_and_signs(positions, targets)
    slots, table = _region_table(cells, signs, origin)
    rows = [_own_row(table, s, signs[i]) if s >= 0 else [0] * CONFLICT_STATE_SIZE for i, s in enumerate(slots)]
    return np.array(rows, dtype=np.float32).reshape(len(slots), CONFLICT_STATE_SIZE)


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
    return conflict_state_of(own, *_cells_and_signs(positions, targets), origin)


def conflict_state_of(own: int, cells: list, signs: list, origin: tuple[int, int] | np.ndarray = (0, 0)) -> np.ndarray:
    """:func:`conflict_state` from plain lists, for a caller with a few robots at hand:
    each robot's node ``cells[r]`` and its target's signs ``signs[r]`` (-1, 0 or 1 a
    coordinate, :func:`sign`'s values)."""
    slots, table = _region_table(cells, signs, origin)
    if slots[own] < 0:
        raise ValueError(f"robot {own} at {list(cells[own])} is not in the 2x2 region at {list(origin)}")
    return np.array(_own_row(table, slots[own], signs[own]), dtype=np.float32)
