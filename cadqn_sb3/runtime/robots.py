"""Robot motion: unicycle kinematics and PI waypoint tracking, vectorised over robots.

Kinematics (paper eq. 3): ``x' = v cos psi, y' = v sin psi, psi' = k (psi_d - psi)``
with ``|psi'| <= omega_max`` and ``0 <= v <= v_max``; ``psi_d`` points at the waypoint
(the angle of the line from the robot to its assigned node, paper Sec. III-A).

What the PI controls (the paper gives only Kp = 0.2, Ki = 0.003): the robot's **speed**,
from its distance ``e`` to the waypoint, with gains per control step as in a discrete
controller run at ``dt``: ``v = (Kp e + Ki sum e) / dt``, capped at ``v_max`` and scaled by
``max(0, cos(psi_d - psi))`` so a robot turns before it drives (no orbiting a waypoint it
cannot turn onto). Anti-windup: the integral restarts on every new waypoint, grows only
while the command is not saturated, and its term never exceeds the proportional term, so
the speed still falls to zero at the waypoint (no overshoot to turn back from). Heading follows the
paper's first-order law. Integration is semi-implicit Euler (heading first, then
position), so the displacement of a step points along the new heading; the safety layer
relies on that.
"""

from dataclasses import dataclass

import numpy as np


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class MotionLimits:
    """Motion parameters (SI units; defaults live in :class:`~cadqn_sb3.runtime.MissionConfig`,
    whose ``motion`` gives these).

    :param v_max: speed cap, m/s.
    :param omega_max: heading-rate limit, rad/s.
    :param heading_gain: ``k`` of the heading law, 1/s.
    :param kp: PI proportional gain, per control step.
    :param ki: PI integral gain, per control step.
    :param dt: control / integration step, s.
    """

    v_max: float
    omega_max: float
    heading_gain: float
    kp: float
    ki: float
    dt: float


@dataclass
class RobotStates:
    """Positions ``(N, 2)`` m, headings ``(N,)`` rad, PI integral ``(N,)`` m, and
    ``alive`` ``(N,)`` bool (a failed robot stands still for the rest of the mission)."""

    position: np.ndarray
    heading: np.ndarray
    integral: np.ndarray
    alive: np.ndarray

    @classmethod
    def at(cls, position: np.ndarray, heading: np.ndarray) -> "RobotStates":
        n = len(position)
        return cls(np.array(position, float), np.array(heading, float), np.zeros(n), np.ones(n, dtype=bool))


def desired_heading(state: RobotStates, waypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heading to each waypoint (rad) and the distance to it (m); a robot on its
    waypoint keeps its heading."""
    delta = waypoints - state.position
    dist = np.hypot(delta[:, 0], delta[:, 1])
    psi_d = np.where(dist > 1e-9, np.arctan2(delta[:, 1], delta[:, 0]), state.heading)
    return psi_d, dist


def turn(state: RobotStates, psi_d: np.ndarray, limits: MotionLimits) -> None:
    """Advance the headings one step toward ``psi_d`` (rate-limited), in place."""
    rate = np.clip(limits.heading_gain * wrap_angle(psi_d - state.heading), -limits.omega_max, limits.omega_max)
    state.heading = wrap_angle(state.heading + rate * limits.dt * state.alive)


def pi_speed(state: RobotStates, psi_d: np.ndarray, dist: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """PI speed command toward the waypoint (updates the integral), m/s; 0 for failed robots."""
    p = limits.kp * dist
    state.integral = np.where(p / limits.dt < limits.v_max, state.integral + dist, state.integral)
    i = np.minimum(limits.ki * state.integral, p)
    align = np.maximum(np.cos(psi_d - state.heading), 0.0)
    return np.minimum((p + i) / limits.dt, limits.v_max) * align * state.alive


def advance(state: RobotStates, speed: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """Move the robots ``speed * dt`` along their headings, in place; returns the step lengths."""
    step = speed * limits.dt
    state.position += step[:, None] * np.stack([np.cos(state.heading), np.sin(state.heading)], axis=1)
    return step
