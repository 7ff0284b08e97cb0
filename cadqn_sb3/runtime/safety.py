"""The runtime safety layer: no two robots ever come closer than the safety distance,
and robots keep moving (they slide around each other rather than wait).

Rule, applied by each robot every control step from its local sensor alone: inside the
*guard* distance ``g = safety_distance + 2 v_max dt`` of a neighbour, a robot may not
move toward that neighbour (its step must have a non-positive component along the line
to it). If both robots of a pair obey, their distance cannot shrink while they are
inside ``g`` (``|r'|^2 = |r|^2 + 2 r.(d_j - d_i) + |d_j - d_i|^2`` with both dot products
signed the right way), and from outside ``g`` one step closes at most ``2 v_max dt``; so
the distance never drops below ``safety_distance`` -- for any motion of the other
robot, including a failed one standing still. It needs ``g <= r_l``.

To keep the swarm moving, a robot whose desired heading points at a guarded neighbour
first *deflects*: it takes the direction nearest its desired heading (16 candidates,
clockwise first on ties -- a keep-right rule every robot follows, so two robots meeting
head-on pass each other) that approaches no guarded neighbour and does not carry it out
of its allowed region (the swarm box and the area) within one step. Only if its actual
heading, after the rate-limited turn, still approaches one does it *hold* (zero speed)
for that step. Both count as interventions.
"""

from dataclasses import dataclass

import numpy as np

N_DIRECTIONS = 16
#: Candidate offsets from the desired heading, nearest first, clockwise (negative) first.
_OFFSETS = np.array([0.0] + [s * k * 2 * np.pi / N_DIRECTIONS for k in range(1, N_DIRECTIONS // 2 + 1) for s in (-1, 1)])[
    :N_DIRECTIONS
]


def pair_offsets(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``rel[i, j] = p_j - p_i`` ``(N, N, 2)`` and the squared distances ``(N, N)``."""
    rel = positions[None, :, :] - positions[:, None, :]
    return rel, rel[..., 0] ** 2 + rel[..., 1] ** 2


def guard_distance(safety_distance: float, v_max: float, dt: float) -> float:
    """Distance inside which a robot may not approach a neighbour, m."""
    return safety_distance + 2.0 * v_max * dt


@dataclass
class SafetyLayer:
    """Counts its interventions (``deflections``, ``holds``: robot-steps it changed)."""

    guard: float
    deflections: int = 0
    holds: int = 0

    def guarded(self, positions: np.ndarray, pairs: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``rel[i, j] = p_j - p_i`` and the ``(N, N)`` pairs inside the guard distance
        (computed once a step and handed to :meth:`deflect` and :meth:`limit`);
        ``pairs``: :func:`pair_offsets` of these positions, if already computed."""
        rel, d2 = pairs if pairs is not None else pair_offsets(positions)
        near = d2 < self.guard**2
        np.fill_diagonal(near, False)
        return rel, near

    def deflect(
        self, positions: np.ndarray, psi_d: np.ndarray, moving: np.ndarray, lo: np.ndarray | None = None, hi: np.ndarray | None = None,
        reach: float = 0.0, guarded: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Desired headings turned away from guarded neighbours (see module doc); with
        ``lo``/``hi`` (``(2,)``, or ``(N, 2)`` one per robot) a candidate may not take a
        robot out of that box within ``reach`` m (one step at full speed)."""
        rel, near = guarded if guarded is not None else self.guarded(positions)
        rows = np.flatnonzero(near.any(axis=1) & moving)
        if rows.size:  # a desired heading that approaches no guarded neighbour is kept
            rows = rows[(_along(np.cos(psi_d[rows, None]), np.sin(psi_d[rows, None]), rel[rows]) & near[rows]).any(axis=1)]
        if rows.size == 0:
            return psi_d
        angles = psi_d[rows, None] + _OFFSETS[None, :]  # (r, C)
        cos, sin = np.cos(angles), np.sin(angles)
        feasible = ~(_along(cos[:, :, None], sin[:, :, None], rel[rows, None]) & near[rows, None, :]).any(axis=2)
        if lo is not None and hi is not None:
            lo, hi = (np.broadcast_to(b, positions.shape)[rows] for b in (lo, hi))
            outward = np.zeros(angles.shape, dtype=bool)
            for axis, unit in enumerate((cos, sin)):
                ahead = positions[rows, axis, None] + reach * unit
                outward |= ((ahead < lo[:, axis, None]) & (unit < 0)) | ((ahead > hi[:, axis, None]) & (unit > 0))
            feasible &= ~outward | (np.arange(len(_OFFSETS)) == 0)[None, :]
        first = np.argmax(feasible, axis=1)
        change = feasible.any(axis=1) & (first > 0)
        out = psi_d.copy()
        out[rows[change]] = angles[change, first[change]]
        self.deflections += int(change.sum())
        return out

    def limit(
        self, positions: np.ndarray, heading: np.ndarray, speed: np.ndarray, guarded: tuple[np.ndarray, np.ndarray] | None = None,
        direction: np.ndarray | None = None,
    ) -> np.ndarray:
        """Speeds with every robot held whose heading approaches a guarded neighbour
        (``guarded``: :meth:`guarded` of these positions, ``direction``: the unit
        vectors of ``heading``, if already computed)."""
        rel, near = guarded if guarded is not None else self.guarded(positions)
        h = np.stack([np.cos(heading), np.sin(heading)], axis=1) if direction is None else direction
        approach = _along(h[:, 0, None], h[:, 1, None], rel) & near
        hold = approach.any(axis=1) & (speed > 0)
        self.holds += int(hold.sum())
        return np.where(hold, 0.0, speed)


def _along(x: np.ndarray, y: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """Whether the directions ``(x, y)`` have a positive component along the offsets
    ``rel`` (``(..., 2)``; broadcast)."""
    return x * rel[..., 0] + y * rel[..., 1] > 0

