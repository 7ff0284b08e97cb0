"""Robot motion: unicycle kinematics with the paper's heading law, and the PI controller
that turns a moving reference point into the desired heading and speed; vectorised over
robots.

Kinematics (paper eq. 3): ``x' = v cos psi, y' = v sin psi, psi' = k (psi_d - psi)`` with
``|psi'| <= omega_max`` and ``0 <= v <= v_max``. What the PI controls (the paper gives
only Kp = 0.2 and Ki = 0.003): the robot's velocity toward its reference point, with the
gains per control step as in a discrete controller run at ``dt`` --
``u = r' + (Kp e + Ki sum e) / dt`` with ``e`` the gap to the reference and ``r'`` the
reference's own velocity (feed-forward). The angle of ``u`` is the desired heading
``psi_d``; its length, scaled by ``max(0, cos(psi_d - psi))`` so a robot turns before it
drives, is the speed. So a robot cruises at its reference's pace between waypoints and
slows only where the reference does (a capture, a hold). Anti-windup: the integral
restarts with every new command and grows only while the speed is not saturated.
Integration is semi-implicit Euler (heading first, then position), so the displacement
of a step points along the new heading; the safety layer relies on that.
"""

from dataclasses import dataclass, field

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
    :param kp: PI speed-tracking proportional gain, per control step.
    :param ki: PI speed-tracking integral gain, per control step.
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
    """Positions ``(N, 2)`` m, headings ``(N,)`` rad, speeds ``(N,)`` m/s, the PI
    integral of the position error ``(N, 2)`` m, and ``alive`` ``(N,)`` bool (a failed
    robot stands still for the rest of the mission). ``heading`` is replaced by each
    turn, never edited in place (``direction`` is computed once per heading array)."""

    position: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    integral: np.ndarray
    alive: np.ndarray
    _direction: tuple = field(default=(None, None), init=False, repr=False, compare=False)

    @property
    def direction(self) -> np.ndarray:
        """``(N, 2)`` unit vectors along the headings."""
        of, unit = self._direction
        if of is not self.heading:
            unit = np.empty((len(self.heading), 2))
            unit[:, 0], unit[:, 1] = np.cos(self.heading), np.sin(self.heading)
            self._direction = (self.heading, unit)
        return unit

    @classmethod
    def at(cls, position: np.ndarray, heading: np.ndarray) -> "RobotStates":
        n = len(position)
        return cls(np.array(position, float), np.array(heading, float), np.zeros(n), np.zeros((n, 2)), np.ones(n, dtype=bool))


def pi_velocity(state: RobotStates, reference: np.ndarray, feed: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """``(N, 2)`` velocity commands toward ``reference`` (m) with feed-forward ``feed``
    (m/s); updates the integral (frozen for robots whose command saturates)."""
    error = reference - state.position
    p = limits.kp * error
    grown = state.integral + error
    u = feed + (p + limits.ki * grown) / limits.dt
    free = np.hypot(u[:, 0], u[:, 1]) < limits.v_max
    if np.count_nonzero(free) == len(free):  # every integral grows: the command is u
        state.integral = grown
        return u if np.count_nonzero(state.alive) == len(u) else u * state.alive[:, None]  # (u * 1.0 is u)
    state.integral = np.where(free[:, None], grown, state.integral)
    return (feed + (p + limits.ki * state.integral) / limits.dt) * state.alive[:, None]


def command_heading(state: RobotStates, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Desired heading (rad) and commanded speed (m/s) of ``(N, 2)`` velocity commands; a
    robot commanded to stand keeps its heading."""
    norm = np.hypot(velocity[:, 0], velocity[:, 1])
    psi_d = np.where(norm > 1e-9, np.arctan2(velocity[:, 1], velocity[:, 0]), state.heading)
    return psi_d, norm


def turn(state: RobotStates, psi_d: np.ndarray, limits: MotionLimits) -> None:
    """Advance the headings one step toward ``psi_d`` (rate-limited), in place."""
    rate = (limits.heading_gain * wrap_angle(psi_d - state.heading)).clip(-limits.omega_max, limits.omega_max)
    state.heading = wrap_angle(state.heading + rate * limits.dt * state.alive)


def drive_speed(state: RobotStates, psi_d: np.ndarray, command: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """The speed of this step: the command, capped at ``v_max``, scaled down while the
    heading is off; 0 for failed robots. Stored in ``state.speed``."""
    align = np.maximum(np.cos(psi_d - state.heading), 0.0)
    state.speed = np.minimum(command, limits.v_max) * align * state.alive
    return state.speed


def fence(state: RobotStates, speed: np.ndarray, lo: np.ndarray, hi: np.ndarray, dt: float) -> np.ndarray:
    """Speeds cut so that no step carries a robot further out of its box ``[lo, hi]``
    (corners ``(2,)`` for all robots, or ``(N, 2)``): a step that would cross an edge
    stops at it, and a robot already outside may only move back in along that axis.
    Stored in ``state.speed``."""
    step = speed[:, None] * dt * state.direction
    nxt = state.position + step
    # the steps that end beyond an edge and head outward (most steps end inside: none)
    out_lo, out_hi = nxt < lo, nxt > hi
    if np.count_nonzero(out_lo) or np.count_nonzero(out_hi):
        out_lo &= step < 0
        out_hi &= step > 0
    if not (np.count_nonzero(out_lo) or np.count_nonzero(out_hi)):
        state.speed = speed.copy()  # the whole step (share 1 on every axis)
        return state.speed
    # the largest share of the step that stays inside (or gets no further out) on each axis
    share = np.ones_like(step)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(out_lo, np.clip((lo - state.position) / step, 0.0, 1.0), share)
        share = np.where(out_hi, np.clip((hi - state.position) / step, 0.0, 1.0), share)
    state.speed = speed * share.min(axis=1)
    return state.speed


def advance(state: RobotStates, speed: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """Move the robots ``speed * dt`` along their headings, in place; returns the step lengths."""
    step = speed * limits.dt
    state.position += step[:, None] * state.direction
    return step
