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

import numpy as np

N_DIRECTIONS = 16
#: The layer keeps pairs this much beyond the safety distance, m (so rounding never
#: brings a capped pair under it).
ROUNDING_MARGIN = 1e-6
#: Candidate offsets from the desired heading, nearest first, clockwise (negative) first.
_OFFSETS = np.array([0.0] + [s * k * 2 * np.pi / N_DIRECTIONS for k in range(1, N_DIRECTIONS // 2 + 1) for s in (-1, 1)])[
    :N_DIRECTIONS
]


def pair_offsets(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``rel[i, j] = p_j - p_i`` ``(N, N, 2)`` and the squared distances ``(N, N)``."""
    rel = positions[None, :, :] - positions[:, None, :]
    return rel, rel[..., 0] ** 2 + rel[..., 1] ** 2


def guard_distance(safety_distance: float, v_max: float, dt: float) -> float:
    """Distance beyond which no neighbour can bind a robot's step, m."""
    return safety_distance + 2.0 * v_max * dt


@dataclass(frozen=True)
class Guarded:
    """The pairs of one control step the rule can bind: the ordered pairs ``(i, j)`` of
    distinct robots inside the guard distance, by ``i`` then ``j`` -- each pair's ``robot``
    ``i``, its offset ``p_j - p_i`` as ``dx``, ``dy`` and its ``room``
    ``d (d - safety_distance - ROUNDING_MARGIN) / 2``, the largest ``step . (p_j - p_i)``
    robot ``i`` may take toward ``j`` (the half of the room left, scaled by ``d``), all
    ``(P,)``. The rule only ever looks at these pairs (a step without any is done at once)."""

    robot: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    room: np.ndarray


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

    def guarded(self, positions: np.ndarray, pairs: tuple[np.ndarray, np.ndarray] | None = None) -> Guarded:
        """The pairs of this step (computed once a step and handed to :meth:`deflect`
        and :meth:`limit`); ``pairs``: :func:`pair_offsets` of these positions, if
        already computed."""
        rel, d2 = pairs if pairs is not None else pair_offsets(positions)
        near = d2 < self.guard**2
        np.fill_diagonal(near, False)
        i, j = near.nonzero()
        d, offset = np.sqrt(d2[i, j]), rel[i, j]
        return Guarded(i, offset[:, 0], offset[:, 1], d * (d - self.safety_distance - ROUNDING_MARGIN) / 2)

    def deflect(
        self, positions: np.ndarray, psi_d: np.ndarray, step: np.ndarray, lo: np.ndarray | None = None, hi: np.ndarray | None = None,
        reach: float = 0.0, guarded: Guarded | None = None,
    ) -> np.ndarray:
        """Desired headings turned so that each robot's ``step`` (``(N,)`` m, what it
        means to move this control step; 0 for a robot not moving) keeps the rule (see
        module doc); with ``lo``/``hi`` (``(2,)``, or ``(N, 2)`` one per robot) a
        candidate may not take a robot out of that box within ``reach`` m."""
        g = guarded if guarded is not None else self.guarded(positions)
        self._deflected = _NO_ROBOTS
        pairs = np.flatnonzero(step[g.robot] > 0)  # the moving robots' pairs
        if pairs.size == 0:
            return psi_d
        robot = g.robot[pairs]
        psi = psi_d[robot]  # a desired heading whose step keeps the rule is kept
        breaking = np.zeros(len(psi_d), dtype=bool)
        breaking[robot[_breaks(g, pairs, np.cos(psi), np.sin(psi), step[robot])]] = True
        rows = np.flatnonzero(breaking)
        if rows.size == 0:
            return psi_d
        angles = psi_d[rows, None] + _OFFSETS[None, :]  # (r, C)
        cos, sin = np.cos(angles), np.sin(angles)
        mine = breaking[robot]  # the pairs of the robots in rows, and each one's row
        pairs, robot = pairs[mine], robot[mine]
        row = np.searchsorted(rows, robot)
        broken = np.zeros(angles.shape, dtype=bool)
        np.logical_or.at(broken, row, _breaks(g, pairs, cos[row], sin[row], step[robot, None]))
        feasible = ~broken
        if lo is not None and hi is not None:
            lo, hi = (b[rows] if np.ndim(b) == 2 else np.asarray(b)[None, :] for b in (lo, hi))
            outward = np.zeros(angles.shape, dtype=bool)
            for axis, unit in enumerate((cos, sin)):
                ahead = positions[rows, axis, None] + reach * unit
                outward |= ((ahead < lo[:, axis, None]) & (unit < 0)) | ((ahead > hi[:, axis, None]) & (unit > 0))
            feasible &= ~outward | (np.arange(len(_OFFSETS)) == 0)[None, :]
        first = np.argmax(feasible, axis=1)
        change = feasible.any(axis=1) & (first > 0)
        out = psi_d.copy()
        out[rows[change]] = angles[change, first[change]]
        self._deflected = rows[change]
        self.deflections += int(change.sum())
        return out

    def limit(self, positions: np.ndarray, heading: np.ndarray, speed: np.ndarray, guarded: Guarded | None = None,
              direction: np.ndarray | None = None) -> np.ndarray:
        """Speeds capped by the rule along the robots' actual headings (``guarded``:
        :meth:`guarded` of these positions, ``direction``: the unit vectors of
        ``heading``, if already computed)."""
        g = guarded if guarded is not None else self.guarded(positions)
        deflected, self._deflected = self._deflected, _NO_ROBOTS
        pairs = np.flatnonzero(speed[g.robot] > 0)  # the moving robots' pairs
        if pairs.size == 0:
            self.interventions += deflected.size
            return speed
        h = np.stack([np.cos(heading), np.sin(heading)], axis=1) if direction is None else direction
        robot = g.robot[pairs]
        toward = h[robot, 0] * g.dx[pairs] + h[robot, 1] * g.dy[pairs]
        closing = toward > 0
        cap = np.full(len(speed), np.inf)
        np.minimum.at(cap, robot[closing], np.maximum(g.room[pairs[closing]], 0.0) / (toward[closing] * self.dt))
        slow = cap < speed
        capped = speed.copy()
        capped[slow] = cap[slow]
        self.slowdowns += int(slow.sum())
        slow[deflected] = True  # now: the robot-steps changed either way
        self.interventions += int(slow.sum())
        return capped


def _breaks(g: Guarded, pairs: np.ndarray, x: np.ndarray, y: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Whether steps of length ``step`` along the directions ``(x, y)`` close on the
    neighbour of each of ``pairs`` (indices into ``g``) by more than the rule allows:
    ``(P,)`` for one direction a pair, ``(P, C)`` for ``C`` candidate directions."""
    dx, dy, room = g.dx[pairs], g.dy[pairs], g.room[pairs]
    if x.ndim == 2:
        dx, dy, room = dx[:, None], dy[:, None], room[:, None]
    return step * (x * dx + y * dy) > room
