"""The runtime safety layer: no two robots ever come closer than the safety distance,
and robots keep moving (they slow and slide around each other rather than wait).

Rule, applied by each robot every control step from its local sensor alone: toward a
neighbour ``d`` m away, its step may close at most half the room left,
``(d - safety_distance) / 2``: the part of its step along the line to the neighbour is
capped at that. If both robots of a pair obey, one step shrinks their distance by at
most ``d - safety_distance`` (``|r + s| >= |r| + s.r/|r|``, and each robot contributes at
most half), so the distance never drops below ``safety_distance`` -- for any motion of
the other robot that obeys too, and for a failed one standing still. A step at full
speed closes at most ``v_max dt``, so only neighbours inside the *guard* distance
``g = safety_distance + 2 v_max dt`` can bind; it needs ``g <= r_l``.

To keep the swarm moving, a robot whose desired step would close on a neighbour by more
than its half first *deflects*: it takes the direction nearest its desired heading (16
candidates, clockwise first on ties -- a keep-right rule every robot follows, so two
robots meeting head-on pass each other) along which its whole step keeps the rule and
which does not carry it out of its allowed region (the swarm box and the area) within
one step. If none does, it keeps its heading. After the rate-limited turn, its speed is
*capped* by the rule along its actual heading (possibly to zero). A deflection and a cap
that lowers the speed each change the robot-step; a robot-step changed either way is one
intervention.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

N_DIRECTIONS = 16
#: The layer keeps pairs this much beyond the safety distance, m (so rounding never
#: brings a capped pair under it).
ROUNDING_MARGIN = 1e-6
#: Candidate offsets from the desired heading, nearest first, clockwise (negative) first.
_OFFSETS = np.array([0.0] + [s * k * 2 * np.pi / N_DIRECTIONS for k in range(1, N_DIRECTIONS // 2 + 1) for s in (-1, 1)])[
    :N_DIRECTIONS
]
#: The first candidate, the desired heading (kept even where it leaves the allowed region).
_DESIRED = np.arange(N_DIRECTIONS) == 0


def pair_offsets(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``dx[i, j], dy[i, j]``: ``p_j - p_i`` and the squared distances, each ``(N, N)``."""
    x, y = positions[:, 0], positions[:, 1]
    dx, dy = x[None, :] - x[:, None], y[None, :] - y[:, None]
    return dx, dy, dx**2 + dy**2


def guard_distance(safety_distance: float, v_max: float, dt: float) -> float:
    """Distance beyond which no neighbour can bind a robot's step, m."""
    return safety_distance + 2.0 * v_max * dt


class Guarded(NamedTuple):
    """The pairs of one control step the rule can bind, as ``(N, N)`` arrays over robots
    ``i`` and neighbours ``j``: ``near``, the distinct robots inside the guard distance;
    the offset ``p_j - p_i`` as ``dx``, ``dy``; the ``room``
    ``d (d - safety_distance - ROUNDING_MARGIN) / 2``, the largest ``step . (p_j - p_i)``
    robot ``i`` may take toward ``j`` (the half of the room left, scaled by ``d``; read only
    where ``near``); and ``any``, whether there is any such pair (a step without any is
    done at once)."""

    near: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    room: np.ndarray
    any: bool


#: No robots (the deflections of a step without any).
_NO_ROBOTS = np.zeros(0, dtype=np.int64)
_NO_ROBOTS.flags.writeable = False


@dataclass
class SafetyLayer:
    """The rule of the module doc for robots ``safety_distance`` m apart at least, at
    most ``v_max`` m/s, every ``dt`` s. Counts the robot-steps it changed the heading of
    (``deflections``), lowered the speed of (``slowdowns``), and either
    (``interventions``, counted by :meth:`limit`, which ends a step)."""

    safety_distance: float
    v_max: float
    dt: float
    deflections: int = 0
    slowdowns: int = 0
    interventions: int = 0
    _deflected: np.ndarray = field(default_factory=lambda: _NO_ROBOTS, repr=False)

    @property
    def guard(self) -> float:
        """The guard distance, m."""
        return guard_distance(self.safety_distance, self.v_max, self.dt)

    def guarded(self, positions: np.ndarray, pairs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Guarded:
        """The pairs of this step (computed once a step and handed to :meth:`deflect`
        and :meth:`limit`); ``pairs``: :func:`pair_offsets` of these positions, if
        already computed."""
        dx, dy, d2 = pairs if pairs is not None else pair_offsets(positions)
        near = d2 < self.guard**2
        near.ravel()[:: len(d2) + 1] = False  # no robot is its own neighbour (np.fill_diagonal, without its checks)
        d = np.sqrt(d2)
        room = d * (d - self.safety_distance - ROUNDING_MARGIN) / 2
        return Guarded(near, dx, dy, room, bool(np.count_nonzero(near)))

    def deflect(
        self,
        positions: np.ndarray,
        psi_d: np.ndarray,
        step: np.ndarray,
        lo: np.ndarray | None = None,
        hi: np.ndarray | None = None,
        reach: float = 0.0,
        guarded: Guarded | None = None,
    ) -> np.ndarray:
        """Desired headings turned so that each robot's ``step`` (``(N,)`` m, what it
        means to move this control step; 0 for a robot not moving) keeps the rule (see
        module doc); with ``lo``/``hi`` (``(2,)``, or ``(N, 2)`` one per robot) a
        candidate may not take a robot out of that box within ``reach`` m."""
        g = guarded if guarded is not None else self.guarded(positions)
        self._deflected = _NO_ROBOTS
        if not g.any:
            return psi_d
        x, y = np.cos(psi_d), np.sin(psi_d)  # the desired headings first: one whose step keeps the rule is kept
        closing = step[:, None] * (x[:, None] * g.dx + y[:, None] * g.dy) > g.room
        turning = np.logical_or.reduce(closing & g.near, axis=1) & (step > 0)
        if not np.count_nonzero(turning):
            return psi_d
        rows = turning.nonzero()[0]  # (r,), each against every robot (N) along each candidate (C)
        angles = psi_d[rows, None] + _OFFSETS[None, :]  # (r, C), the desired heading first
        cos, sin = np.cos(angles), np.sin(angles)
        dx, dy, room = g.dx[rows, :, None], g.dy[rows, :, None], g.room[rows, :, None]
        broken = step[rows, None, None] * (cos[:, None, :] * dx + sin[:, None, :] * dy) > room  # (r, N, C)
        feasible = ~np.logical_or.reduce(broken & g.near[rows, :, None], axis=1)
        if lo is not None and hi is not None:
            lo, hi = (b[rows, :, None] if np.ndim(b) == 2 else np.asarray(b)[None, :, None] for b in (lo, hi))
            unit = np.concatenate((cos[:, None], sin[:, None]), axis=1)  # (r, 2, C)
            ahead = positions[rows, :, None] + reach * unit
            outward = (((ahead < lo) & (unit < 0)) | ((ahead > hi) & (unit > 0))).any(axis=1)
            feasible &= ~outward | _DESIRED
        first = feasible.argmax(axis=1)
        change = feasible.any(axis=1) & (first > 0)
        out = psi_d.copy()
        out[rows[change]] = angles[change, first[change]]
        self._deflected = rows[change]
        self.deflections += int(np.count_nonzero(change))
        return out

    def limit(
        self,
        positions: np.ndarray,
        heading: np.ndarray,
        speed: np.ndarray,
        guarded: Guarded | None = None,
        direction: np.ndarray | None = None,
    ) -> np.ndarray:
        """Speeds capped by the rule along the robots' actual headings (``guarded``:
        :meth:`guarded` of these positions, ``direction``: the unit vectors of
        ``heading``, if already computed)."""
        g = guarded if guarded is not None else self.guarded(positions)
        deflected, self._deflected = self._deflected, _NO_ROBOTS
        if not g.any:
            self.interventions += deflected.size
            return speed
        h = np.stack([np.cos(heading), np.sin(heading)], axis=1) if direction is None else direction
        toward = h[:, 0, None] * g.dx + h[:, 1, None] * g.dy
        # the speed each pair allows (none where the heading does not close on the
        # neighbour; every cap is >= 0, so a robot standing still is never capped)
        allows = np.divide(
            np.maximum(g.room, 0.0), toward * self.dt, out=np.full(toward.shape, np.inf), where=g.near & (toward > 0)
        )
        cap = np.minimum.reduce(allows, axis=1)
        slow = cap < speed
        slowed = int(np.count_nonzero(slow))
        capped = speed.copy()
        if slowed:  # (most steps slow no robot, and deflect none)
            capped[slow] = cap[slow]
        self.slowdowns += slowed
        if deflected.size:
            slow[deflected] = True  # now: the robot-steps changed either way
            slowed = int(np.count_nonzero(slow))
        self.interventions += slowed
        return capped
