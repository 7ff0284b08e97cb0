"""The HALE (the paper's high-altitude vehicle, the swarm's *virtual robot*).

It watches every robot from above and flies toward the centroid of the robots it
presumes operational (a robot seen standing still for the failure-detection time is
dropped, so a failed robot does not anchor the swarm): a first-order approach at rate
``gain``, capped at the search pace, never leaving a robot behind (it stays within a
tether of every operational robot, the swarm box's half side plus the 1 m tolerance),
within ``bounds`` (the mission keeps it the grid's half extent inside the area, so the
swarm's whole grid lies in the area: robots pulled to an edge by their nodes do not drag
the grid, and with it themselves, across it). It follows; it does not lead. Every robot
senses its position and velocity, and its grid is centred on it, so the swarm moves where its robots
take the centroid, at most at the search pace.
"""

import numpy as np

from cadqn_sb3.runtime.sensors import SCREEN_MARGIN

#: Approach rate toward the centroid, 1/s.
HALE_GAIN = 6.0


class Hale:
    """The virtual robot at the swarm centroid.

    :param position: start position (m), normally the robots' centroid.
    :param v_max: speed cap, m/s (the search pace).
    :param gain: approach rate toward the centroid, 1/s.
    :param bounds: lower and upper corners it stays within, m (default: anywhere).
    """

    def __init__(
        self, position: np.ndarray, v_max: float, gain: float = HALE_GAIN, bounds: tuple[np.ndarray, np.ndarray] | None = None
    ):
        self.bounds = None if bounds is None else tuple(np.asarray(b, dtype=float).tolist() for b in bounds)
        self.position = np.array(self._bounded(*np.asarray(position, dtype=float).tolist()))
        self.velocity = np.zeros(2)
        self.gain = gain
        self.v_max = v_max

    def step(self, robots: np.ndarray, operational: np.ndarray, dt: float, tether: float | None = None) -> None:
        """Fly one step of ``dt`` s toward the centroid of ``robots[operational]``
        (stay put if none is operational). With ``tether`` (m) it keeps the swarm intact:
        it goes no further than ``tether`` (Chebyshev) from any operational robot, or,
        on an axis where the robots spread wider than twice that, midway between the
        extremes. (Two numbers: plain floats, not numpy.)"""
        count = np.count_nonzero(operational)
        if not count:
            self.velocity = np.zeros(2)
            return
        team = robots if count == len(robots) else robots[operational]
        x, y = self.position.tolist()
        sx, sy = np.add.reduce(team, axis=0).tolist()  # team.mean(axis=0), without its wrapper
        cx, cy = sx / len(team), sy / len(team)
        vx, vy = self.gain * (cx - x), self.gain * (cy - y)
        # the speed only near the cap: well below it the squares decide, whatever the
        # rounding (SCREEN_MARGIN is far beyond it), and np.hypot on floats is slow
        if vx * vx + vy * vy >= self.v_max * self.v_max * (1 - SCREEN_MARGIN):
            speed = float(np.hypot(vx, vy))
            if speed > self.v_max:
                scale = self.v_max / speed
                vx, vy = vx * scale, vy * scale
        new = [x + vx * dt, y + vy * dt]
        if tether is not None:
            xs, ys = team.T.tolist()
            lo, hi = [max(xs) - tether, max(ys) - tether], [min(xs) + tether, min(ys) + tether]
            # where the robots spread wider than twice the tether, midway between the extremes
            new = [_clip(v, a, b) if a <= b else (a + b) / 2 for v, a, b in zip(new, lo, hi, strict=True)]
        nx, ny = self._bounded(*new)
        self.velocity = np.array([(nx - x) / dt, (ny - y) / dt])
        self.position = np.array([nx, ny])

    def _bounded(self, x: float, y: float) -> tuple[float, float]:
        """The point ``(x, y)`` clipped to ``bounds`` (unchanged without them)."""
        if self.bounds is None:
            return x, y
        (lx, ly), (hx, hy) = self.bounds
        return _clip(x, lx, hx), _clip(y, ly, hy)


def _clip(v: float, lo: float, hi: float) -> float:
    """``v`` clipped to ``[lo, hi]``, as :func:`numpy.clip` does it."""
    return min(max(v, lo), hi)
