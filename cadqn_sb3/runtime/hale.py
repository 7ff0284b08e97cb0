"""The HALE (the paper's high-altitude vehicle, the swarm's *virtual robot*).

It watches every robot from above and flies toward the centroid of the robots it
presumes operational (a robot seen standing still for the failure-detection time is
dropped, so a failed robot does not anchor the swarm): a first-order approach at rate
``gain``, capped at the search pace, never leaving a robot behind (it stays within a
tether of every operational robot, the swarm box's half side plus the 1 m tolerance),
within ``bounds`` (the mission keeps it the grid's
half extent inside the area, so the swarm's whole grid lies in the area: robots pulled
to an edge by their nodes do not drag the grid, and with it themselves, across it). It follows; it does not lead. Every robot senses its
position and velocity, and its grid is centred on it, so the swarm moves where its robots
take the centroid, at most at the search pace.
"""

import numpy as np

#: Approach rate toward the centroid, 1/s.
HALE_GAIN = 2.0


class Hale:
    """The virtual robot at the swarm centroid.

    :param position: start position (m), normally the robots' centroid.
    :param v_max: speed cap, m/s (the search pace).
    :param gain: approach rate toward the centroid, 1/s.
    :param bounds: lower and upper corners it stays within, m (default: anywhere).
    """

    def __init__(self, position: np.ndarray, v_max: float, gain: float = HALE_GAIN, bounds: tuple[np.ndarray, np.ndarray] | None = None):
        self.bounds = bounds
        self.position = self._bounded(np.array(position, dtype=float))
        self.velocity = np.zeros(2)
        self.gain = gain
        self.v_max = v_max

    def step(self, robots: np.ndarray, operational: np.ndarray, dt: float, tether: float | None = None) -> None:
        """Fly one step of ``dt`` s toward the centroid of ``robots[operational]``
        (stay put if none is operational). With ``tether`` (m) it keeps the swarm intact:
        it goes no further than ``tether`` (Chebyshev) from any operational robot, where
        the robots' spread allows it."""
        if not operational.any():
            self.velocity = np.zeros(2)
            return
        team = robots[operational]
        velocity = self.gain * (team.mean(axis=0) - self.position)
        speed = float(np.hypot(*velocity))
        if speed > self.v_max:
            velocity *= self.v_max / speed
        new = self.position + velocity * dt
        if tether is not None:
            lo = team.max(axis=0) - tether
            hi = team.min(axis=0) + tether
            new = np.where(lo <= hi, np.clip(new, lo, hi), new)
        new = self._bounded(new)
        self.velocity = (new - self.position) / dt
        self.position = new

    def _bounded(self, p: np.ndarray) -> np.ndarray:
        return p if self.bounds is None else np.clip(p, self.bounds[0], self.bounds[1])
