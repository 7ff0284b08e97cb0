"""Every option of a swarm mission, in one frozen dataclass (units in the field docs)."""

import math
from dataclasses import dataclass

import numpy as np

from cadqn_sb3.runtime.limits import check_limits, check_magnitudes
from cadqn_sb3.runtime.robots import MotionLimits
from cadqn_sb3.runtime.safety import guard_distance
from cadqn_sb3.runtime.world import LAYOUTS

#: Margin between the local sensor's range and twice the grid spacing, m: two robots
#: that could step onto one node are at most 2 d apart and must sense each other.
SENSING_MARGIN = 1.0
#: Extra room beyond the safety distance a CA-DQN move keeps from other robots, m; the
#: grid's nodes are at least this much further apart than the safety distance.
CLEARANCE_MARGIN = 1.5
#: Room left between the grid and the swarm box's edge on each side, m: the grid moves
#: within the box by the swarm's lead (:class:`~cadqn_sb3.runtime.search.SwarmLead`).
LEAD_ROOM = 2.0
#: How a CA-DQN robot searches (:mod:`~cadqn_sb3.runtime.search`): the coverage sweep, or
#: the paper's spread from its neighbours.
SEARCH_RULES = ("coverage", "spread")
#: Whom a CA-DQN robot gives way to: every sensed neighbour, or those off its board.
RIGHT_OF_WAY = ("off-board", "mutual", "all")


@dataclass(frozen=True)
class MissionConfig:
    """Every mission option, with its unit and default (paper values where it gives them).

    :param n_robots: robots in the swarm.
    :param n_targets: targets in the area.
    :param mrt_share: fraction of targets that are MRTs (rounded half up), 0..1.
    :param mrt_need: visits an MRT needs (``L_j``), >= 2.
    :param area: search area (W, H), m (comparison study: 90 x 90).
    :param layout: ``uniform`` or ``clustered`` targets.
    :param n_clusters: clusters for ``clustered`` (None: random 1..5, paper Sec. III-B).
    :param cluster_radius: radius of a cluster, m.
    :param r_global: global (target) sensor radius, m.
    :param r_local: local (neighbour) sensor radius, m.
    :param swarm_radius: half side of the swarm box around the HALE, m (30 x 30 m box: 15).
    :param grid_size: context grid nodes per side.
    :param grid_spacing: node spacing d, m (None: ``min(2 swarm_radius / (grid_size - 1),
        (r_local - 1) / 2)``: the grid spans the box unless two robots that could step
        onto one node -- at most 2 d apart -- would not sense each other).
    :param time_limit: mission time limit, s.
    :param dt: control and integration step, s.
    :param decision_period: decision clock period, s: one move on the grid per period
        (the training games' step). 0.5 s: a node (4.5 m by default) every 0.5 s is a
        9 m/s cruise, within ``v_max`` with room for the PI to catch up (the move is
        timed to 0.8 of the period).
    :param v_max: robot speed cap, m/s.
    :param omega_max: heading-rate limit, rad/s.
    :param heading_gain: heading law gain k, 1/s.
    :param kp: PI speed-tracking proportional gain per control step.
    :param ki: PI speed-tracking integral gain per control step.
    :param capture_radius: a visit counts within this distance of a target, m.
    :param safety_distance: robots closer than this count as a collision, m.
    :param noise: std of the target position noise at the edge of the sensor range, m.
    :param miss_prob: probability that a target in range is missed by one reading.
    :param start_size: side of the bottom-left start square, m (grown if robots do not fit).
    :param search: ``coverage`` (default) or the paper's ``spread``.
    :param sweep_spacing: distance between the coverage sweep's lanes, m (None: the width
        the swarm senses, grid extent + 2 r_global).
    :param search_speed: search pace, m/s: the HALE's speed cap (the swarm moves with it)
        and the coalition baseline's searching speed.
    :param n_resource_types: resource types; targets draw theirs uniformly.
    :param capacity: resource units of each type a robot carries (None: unlimited).
    :param fail: robots disabled mid-mission, as ``(robot index, time s)`` pairs.
    :param planner: decision layer's name, recorded with the results (the command layer
        maps it to a planner; a mission run with a planner that names itself records the
        planner's own name instead).
    :param right_of_way: whom a robot gives way to (:mod:`~cadqn_sb3.runtime.cadqn_planner`):
        ``off-board`` neighbours only (board mates are left to the conflict policy, the
        paper's mechanism; the default); ``mutual``: also board mates it does not picture
        on the same board (their SI verdict as it reconstructs it); or ``all`` sensed
        neighbours (fewest close approaches, but slower, and crowded swarms may stall).
    :param handover: a CA-DQN move onto a grid node starts only once the node is vacated
        (:mod:`~cadqn_sb3.runtime.handover`; part of how the grid plan is executed, not a
        safety net: it never changes a decision). Off, every move starts on the decision
        clock, as the conflict game assumes.
    :param safety: run the geometric safety layer (a deployment last resort; the paper
        has none). Off, the collisions counted are the decision layer's own.
    :param comm_range: broadcast range of a communicating planner, m (None: unlimited).
    :param comm_loss: probability that one broadcast message is lost for one receiver.
    """

    n_robots: int = 6
    n_targets: int = 15
    mrt_share: float = 1 / 3
    mrt_need: int = 2
    area: tuple[float, float] = (90.0, 90.0)
    layout: str = "uniform"
    n_clusters: int | None = None
    cluster_radius: float = 10.0
    r_global: float = 20.0
    r_local: float = 10.0
    swarm_radius: float = 15.0
    grid_size: int = 5
    grid_spacing: float | None = None
    time_limit: float = 300.0
    dt: float = 0.1
    decision_period: float = 0.5
    v_max: float = 15.0
    omega_max: float = math.pi
    heading_gain: float = 4.0
    kp: float = 0.2
    ki: float = 0.003
    capture_radius: float = 1.0
    safety_distance: float = 2.0
    noise: float = 1.0
    miss_prob: float = 0.0
    start_size: float = 20.0
    search: str = "coverage"
    sweep_spacing: float | None = None
    search_speed: float = 8.0
    n_resource_types: int = 1
    capacity: int | None = None
    fail: tuple[tuple[int, float], ...] = ()
    planner: str = "cadqn"
    right_of_way: str = "off-board"
    handover: bool = True
    safety: bool = True
    comm_range: float | None = None
    comm_loss: float = 0.0

    def __post_init__(self) -> None:  # noqa: C901 - a flat list of checks, one per field
        for name in ("n_robots", "n_targets", "mrt_need", "grid_size", "n_resource_types"):
            _check_int(self, name, 2 if name in ("mrt_need", "grid_size") else 1)
        for name in ("n_clusters", "capacity"):
            if getattr(self, name) is not None:
                _check_int(self, name, 1)
        positive = (
            "cluster_radius",
            "r_global",
            "r_local",
            "swarm_radius",
            "time_limit",
            "dt",
            "decision_period",
            "v_max",
            "omega_max",
            "heading_gain",
            "kp",
            "capture_radius",
            "safety_distance",
            "start_size",
            "search_speed",
        )
        for name in positive:
            _check_real(self, name, low=0.0, open_low=True)
        for name in ("ki", "noise"):
            _check_real(self, name, low=0.0)
        _check_real(self, "mrt_share", low=0.0, high=1.0)
        _check_real(self, "miss_prob", low=0.0, high=1.0, open_high=True)
        _check_real(self, "comm_loss", low=0.0, high=1.0, open_high=True)
        if self.right_of_way not in RIGHT_OF_WAY:
            raise ValueError(f"right_of_way must be one of {RIGHT_OF_WAY}, got {self.right_of_way!r}")
        for name in ("handover", "safety"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        for name in ("grid_spacing", "sweep_spacing", "comm_range"):
            if getattr(self, name) is not None:
                _check_real(self, name, low=0.0, open_low=True)
        check_magnitudes(self)
        if len(self.area) != 2:
            raise ValueError(f"area must be (width, height) in m, got {self.area!r}")
        for v in self.area:
            if not _finite(v) or v <= 0:
                raise ValueError(f"area must be two finite lengths > 0 m, got {self.area!r}")
        if self.layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {self.layout!r}")
        if not isinstance(self.planner, str) or not self.planner:
            raise ValueError(f"planner must be a planner's name, got {self.planner!r}")
        if self.search not in SEARCH_RULES:
            raise ValueError(f"search must be one of {SEARCH_RULES}, got {self.search!r}")
        if self.layout == "clustered" and 2 * self.cluster_radius >= min(self.area):
            raise ValueError(
                f"cluster_radius must be below half the area's shorter side ({min(self.area) / 2:g} m), "
                f"got {self.cluster_radius:g}"
            )
        if self.n_mrt > 0 and self.mrt_need > self.n_robots:
            raise ValueError(
                f"mrt_need must be <= n_robots ({self.n_robots}): an MRT needs visits by distinct robots, got {self.mrt_need}"
            )
        if self.decision_period < self.dt - 1e-12:
            raise ValueError(f"decision_period must be >= dt ({self.dt:g} s), got {self.decision_period:g}")
        if self.safety and self.guard > self.r_local:
            raise ValueError(
                f"r_local must be >= the safety guard distance safety_distance + 2 v_max dt = {self.guard:g} m "
                f"(a robot must sense a neighbour before it can come too close), got {self.r_local:g}"
            )
        for item in self.fail:
            robot, time = item
            if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < self.n_robots:
                raise ValueError(f"fail: robot must be an index 0..{self.n_robots - 1}, got {robot!r}")
            if not _finite(time) or time < 0:
                raise ValueError(f"fail: time must be a finite number of seconds >= 0, got {time!r}")
        check_limits(self)
        if self.planner == "cadqn" and self.n_robots > self.grid_size**2:
            size = math.ceil(math.sqrt(self.n_robots))
            raise ValueError(
                f"n_robots: {self.n_robots} CA-DQN robots need a node each, and a {self.grid_size} x {self.grid_size} "
                f"context grid has {self.grid_size**2}; use grid_size >= {size} or fewer robots"
            )

    @property
    def spacing(self) -> float:
        """Grid node spacing d, m: the grid spans the box less ``LEAD_ROOM`` on each side,
        with nodes at least the safety distance plus ``CLEARANCE_MARGIN`` apart (nodes
        beyond the box are then not generated), unless two robots that could step onto
        one node -- at most 2 d apart -- would not sense each other."""
        if self.grid_spacing is not None:
            return self.grid_spacing
        span = max(2 * (self.swarm_radius - LEAD_ROOM), 0.0)
        return min(
            max(span / (self.grid_size - 1), self.safety_distance + CLEARANCE_MARGIN), (self.r_local - SENSING_MARGIN) / 2
        )

    @property
    def grid_half_extent(self) -> float:
        """Half the side of the square the undeformed grid spans (within the box), m."""
        return min(self.spacing * (self.grid_size - 1) / 2, self.swarm_radius)

    @property
    def sensed_half_width(self) -> float:
        """Half the width the swarm's robots hold across the sweep's lanes, m (the grid's
        half extent with the spacing at most ``(r_local - SENSING_MARGIN) / 2``, within the
        box): with ``r_global`` on each side, what a lane of the sweep senses."""
        spacing = self.grid_spacing if self.grid_spacing is not None else (self.r_local - SENSING_MARGIN) / 2
        return min(spacing * (self.grid_size - 1) / 2, self.swarm_radius)

    @property
    def lanes(self) -> float:
        """Distance between the sweep's lanes, m."""
        return self.sweep_spacing if self.sweep_spacing is not None else 2 * (self.sensed_half_width + self.r_global)

    @property
    def motion(self) -> MotionLimits:
        """The robots' motion parameters."""
        return MotionLimits(self.v_max, self.omega_max, self.heading_gain, self.kp, self.ki, self.dt)

    @property
    def guard(self) -> float:
        """The safety layer's guard distance, m."""
        return guard_distance(self.safety_distance, self.v_max, self.dt)

    @property
    def n_mrt(self) -> int:
        """Number of MRTs."""
        return math.floor(self.mrt_share * self.n_targets + 0.5)


def _finite(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


def _check_int(cfg: MissionConfig, name: str, low: int) -> None:
    v = getattr(cfg, name)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")


def _check_real(
    cfg: MissionConfig, name: str, low: float, high: float = math.inf, open_low: bool = False, open_high: bool = False
) -> None:
    v = getattr(cfg, name)
    bad = not _finite(v) or v < low or (open_low and v == low) or v > high or (open_high and v == high)
    if bad:
        lo = f"{'>' if open_low else '>='} {low:g}"
        hi = "" if high == math.inf else f" and {'<' if open_high else '<='} {high:g}"
        raise ValueError(f"{name} must be a finite number {lo}{hi}, got {v!r}")
