"""The HALE (the paper's high-altitude vehicle, the swarm's *virtual robot*).

It watches every robot from above and flies toward the centroid of the robots it
presumes operational (a robot seen standing still for the failure-detection time is
dropped, so a failed robot does not anchor the swarm), with a first-order approach at
rate ``gain`` and a speed cap. Every robot senses its position, and its grid is centred
on it.
"""

import numpy as np


class Hale:
    """The virtual robot at the swarm centroid.

    :param position: start position (m), normally the robots' centroid.
    :param gain: approach rate toward the centroid, 1/s.
    :param v_max: speed cap, m/s.
    """

    def __init__(self, position: np.ndarray, gain: float = 2.0, v_max: float = 20.0):
        self.position = np.array(position, dtype=float)
        self.gain = gain
        self.v_max = v_max

    def step(self, robots: np.ndarray, operational: np.ndarray, dt: float) -> None:
        """Fly one step of ``dt`` s toward the centroid of ``robots[operational]``
        (stay put if none is operational)."""
        if not operational.any():
            return
        error = robots[operational].mean(axis=0) - self.position
        velocity = self.gain * error
        speed = np.hypot(*velocity)
        if speed > self.v_max:
            velocity *= self.v_max / speed
        self.position += velocity * dt
