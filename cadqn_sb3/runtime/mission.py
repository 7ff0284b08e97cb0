"""One swarm mission: configuration, the simulation loop and its result.

The loop runs the robots' kinematics, the safety layer, the HALE and target capture at
the control step ``dt``, and the whole decision stack for all robots at once on a fixed
decision clock (every ``decision_period`` s). All randomness (target layout, start
positions and headings, sensor noise, missed detections) comes from one
``numpy.random.Generator`` seeded with the mission seed, so a seed fixes the mission.
CA-DQN robots exchange no messages: ``MissionResult.messages`` is 0 by construction.
``planner="coalition"`` swaps the decision layer (only that) for the coalition-formation
baseline, :mod:`cadqn_sb3.baselines.coalition`, whose robots broadcast messages; they are
counted in ``MissionResult.messages``.
"""

import math
from dataclasses import dataclass, field, fields

import numpy as np

from cadqn_sb3.runtime.decision import DecisionStack, GridSettings
from cadqn_sb3.runtime.hale import Hale
from cadqn_sb3.runtime.limits import check_limits
from cadqn_sb3.runtime.policies import PolicyPair
from cadqn_sb3.runtime.robots import MotionLimits, RobotStates, advance, desired_heading, pi_speed, turn
from cadqn_sb3.runtime.safety import SafetyLayer, guard_distance
from cadqn_sb3.runtime.search import SEARCH_RULES, Sweep, sweep_path
from cadqn_sb3.runtime.sensors import StillnessTracker, sense_neighbours, sense_targets
from cadqn_sb3.runtime.world import LAYOUTS, Targets, start_positions, target_layout

#: Robots sensed standing still this long are presumed failed (by the HALE and by
#: robots watching them), s.
FAIL_DETECT_TIME = 5.0
#: How far ahead of the HALE's progress along the sweep the search goal lies, m (short,
#: so the swarm does not cut the corners of the sweep and miss targets there).
SWEEP_LOOKAHEAD = 10.0
#: Decision layers: the CA-DQN stack (no messages) or the communicating coalition baseline.
PLANNERS = ("cadqn", "coalition")
#: The HALE passes a sweep point when it comes this close, m (close enough that the swarm
#: box reaches the area's corners at the ends of the lanes).
SWEEP_PASS_RADIUS = 5.0
#: How long the sweep's progress may stand still before it moves on regardless, s.
SWEEP_PATIENCE = 10.0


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
    :param grid_spacing: node spacing d, m (None: ``2 swarm_radius / (grid_size - 1)``,
        the grid spans the box).
    :param time_limit: mission time limit, s.
    :param dt: control and integration step, s.
    :param decision_period: decision clock period, s.
    :param v_max: robot speed cap, m/s.
    :param omega_max: heading-rate limit, rad/s.
    :param heading_gain: heading law gain k, 1/s.
    :param kp: PI speed gain per control step.
    :param ki: PI integral gain per control step.
    :param capture_radius: a visit counts within this distance of a target, m.
    :param safety_distance: robots closer than this count as a collision, m.
    :param noise: std of the target position noise at the edge of the sensor range, m.
    :param miss_prob: probability that a target in range is missed by one reading.
    :param start_size: side of the bottom-left start square, m (grown if robots do not fit).
    :param search: ``coverage`` (default) or the paper's ``spread``.
    :param sweep_spacing: distance between the coverage sweep's lanes, m (None: 1.6 r_global).
    :param search_speed: pace at which a searching swarm advances along the sweep, m/s
        (0: only as fast as the robots' node choices carry it).
    :param n_resource_types: resource types; targets draw theirs uniformly.
    :param capacity: resource units of each type a robot carries (None: unlimited).
    :param hale_speed: HALE speed cap, m/s.
    :param fail: robots disabled mid-mission, as ``(robot index, time s)`` pairs.
    :param planner: decision layer: ``cadqn`` (default; no messages) or ``coalition`` (the
        coalition-formation baseline, which communicates; ``policies`` are then unused).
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
    decision_period: float = 1.0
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
    hale_speed: float = 20.0
    fail: tuple[tuple[int, float], ...] = ()
    planner: str = "cadqn"

    def __post_init__(self) -> None:
        for name in ("n_robots", "n_targets", "mrt_need", "grid_size", "n_resource_types"):
            _check_int(self, name, 2 if name in ("mrt_need", "grid_size") else 1)
        for name in ("n_clusters", "capacity"):
            if getattr(self, name) is not None:
                _check_int(self, name, 1)
        positive = ("cluster_radius", "r_global", "r_local", "swarm_radius", "time_limit", "dt", "decision_period",
                    "v_max", "omega_max", "heading_gain", "kp", "capture_radius", "safety_distance", "start_size", "hale_speed")
        for name in positive:
            _check_real(self, name, low=0.0, open_low=True)
        for name in ("ki", "noise", "search_speed"):
            _check_real(self, name, low=0.0)
        _check_real(self, "mrt_share", low=0.0, high=1.0)
        _check_real(self, "miss_prob", low=0.0, high=1.0, open_high=True)
        for name in ("grid_spacing", "sweep_spacing"):
            if getattr(self, name) is not None:
                _check_real(self, name, low=0.0, open_low=True)
        if len(self.area) != 2:
            raise ValueError(f"area must be (width, height) in m, got {self.area!r}")
        for v in self.area:
            if not _finite(v) or v <= 0:
                raise ValueError(f"area must be two finite lengths > 0 m, got {self.area!r}")
        if self.layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {self.layout!r}")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {PLANNERS}, got {self.planner!r}")
        if self.search not in SEARCH_RULES:
            raise ValueError(f"search must be one of {SEARCH_RULES}, got {self.search!r}")
        if self.layout == "clustered" and 2 * self.cluster_radius >= min(self.area):
            raise ValueError(f"cluster_radius must be below half the area's shorter side ({min(self.area) / 2:g} m), got {self.cluster_radius:g}")
        if self.n_mrt > 0 and self.mrt_need > self.n_robots:
            raise ValueError(f"mrt_need must be <= n_robots ({self.n_robots}): an MRT needs visits by distinct robots, got {self.mrt_need}")
        if self.decision_period < self.dt - 1e-12:
            raise ValueError(f"decision_period must be >= dt ({self.dt:g} s), got {self.decision_period:g}")
        if self.guard > self.r_local:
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

    @property
    def spacing(self) -> float:
        """Grid node spacing d, m."""
        return self.grid_spacing if self.grid_spacing is not None else 2 * self.swarm_radius / (self.grid_size - 1)

    @property
    def lanes(self) -> float:
        """Distance between the sweep's lanes, m."""
        return self.sweep_spacing if self.sweep_spacing is not None else 1.6 * self.r_global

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
        return int(math.floor(self.mrt_share * self.n_targets + 0.5))


def _finite(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


def _check_int(cfg: MissionConfig, name: str, low: int) -> None:
    v = getattr(cfg, name)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")


def _check_real(cfg: MissionConfig, name: str, low: float, high: float = math.inf, open_low: bool = False, open_high: bool = False) -> None:
    v = getattr(cfg, name)
    bad = not _finite(v) or v < low or (open_low and v == low) or v > high or (open_high and v == high)
    if bad:
        lo = f"{'>' if open_low else '>='} {low:g}"
        hi = "" if high == math.inf else f" and {'<' if open_high else '<='} {high:g}"
        raise ValueError(f"{name} must be a finite number {lo}{hi}, got {v!r}")


@dataclass
class Trajectory:
    """Samples at every decision instant: ``time (T,)`` s, robot ``positions (T, N, 2)``,
    ``hale (T, 2)``, target ``need (T, M)``; plus the fixed target positions."""

    time: np.ndarray
    positions: np.ndarray
    hale: np.ndarray
    need: np.ndarray
    targets: np.ndarray
    initial_need: np.ndarray


@dataclass
class MissionResult:
    """What one mission produced.

    ``completion_time`` (s) is None unless ``success`` (every target neutralised within the
    time limit); ``neutralised_at`` holds each target's time (NaN if never); ``visits`` the
    counted visits ``(time, target, robot)`` in order; ``collisions`` counts robot pairs
    coming closer than the safety distance (each approach once), ``min_separation`` the
    closest any pair came (m); ``interventions`` the safety layer's robot-steps
    (``deflections + holds``); ``distance`` each robot's path length (m).
    """

    config: MissionConfig
    seed: int
    success: bool
    completion_time: float | None
    time: float
    neutralised_at: np.ndarray
    visits: list[tuple[float, int, int]]
    collisions: int
    min_separation: float
    deflections: int
    holds: int
    distance: np.ndarray
    decisions: int
    conflict_decisions: int
    trajectory: Trajectory
    messages: int = 0
    failed: list[int] = field(default_factory=list)

    @property
    def interventions(self) -> int:
        return self.deflections + self.holds

    def summary(self) -> dict:
        """JSON-ready summary (no trajectory)."""
        return {
            "seed": self.seed,
            "success": self.success,
            "completion_time_s": self.completion_time,
            "simulated_time_s": round(self.time, 6),
            "targets_neutralised": int(np.isfinite(self.neutralised_at).sum()),
            "n_targets": len(self.neutralised_at),
            "neutralised_at_s": [None if not np.isfinite(t) else round(float(t), 6) for t in self.neutralised_at],
            "visits": [{"time_s": round(t, 6), "target": j, "robot": i} for t, j, i in self.visits],
            "collisions": self.collisions,
            "min_separation_m": round(self.min_separation, 6) if math.isfinite(self.min_separation) else None,
            "safety_distance_m": self.config.safety_distance,
            "safety_interventions": self.interventions,
            "safety_deflections": self.deflections,
            "safety_holds": self.holds,
            "distance_m": [round(float(d), 6) for d in self.distance],
            "total_distance_m": round(float(self.distance.sum()), 6),
            "decisions": self.decisions,
            "conflict_decisions": self.conflict_decisions,
            "messages": self.messages,
            "failed_robots": self.failed,
            "config": {f.name: _jsonable(getattr(self.config, f.name)) for f in fields(self.config)},
        }


def _jsonable(v):
    return [_jsonable(x) for x in v] if isinstance(v, tuple) else v


def make_targets(cfg: MissionConfig, rng: np.random.Generator) -> Targets:
    """The mission's targets: layout, which are MRTs, and their resource types."""
    pos = target_layout(rng, cfg.n_targets, cfg.area, cfg.layout, cfg.n_clusters, cfg.cluster_radius)
    need = np.ones(cfg.n_targets, dtype=np.int64)
    need[rng.choice(cfg.n_targets, size=cfg.n_mrt, replace=False)] = cfg.mrt_need
    kind = rng.integers(cfg.n_resource_types, size=cfg.n_targets)
    return Targets(pos, need, kind)


def run_mission(config: MissionConfig, policies: PolicyPair, seed: int = 0) -> MissionResult:
    """Simulate one mission with ``policies`` and the mission ``seed``."""
    cfg = config
    rng = np.random.default_rng(seed)
    targets = make_targets(cfg, rng)
    n = cfg.n_robots
    robots = RobotStates.at(start_positions(rng, n, min(cfg.start_size, *cfg.area), cfg.guard + 1.0), rng.uniform(-np.pi, np.pi, n))
    limits = cfg.motion
    capacity = np.full((n, cfg.n_resource_types), np.iinfo(np.int64).max if cfg.capacity is None else cfg.capacity, dtype=np.int64)
    hale = Hale(robots.position.mean(axis=0), v_max=cfg.hale_speed)
    hale_watch = StillnessTracker(1, robots.position, FAIL_DETECT_TIME)
    sweep = Sweep(sweep_path(cfg.area, cfg.lanes, min(cfg.swarm_radius, cfg.r_global) / 2), SWEEP_PASS_RADIUS, SWEEP_LOOKAHEAD, SWEEP_PATIENCE)
    settings = GridSettings(cfg.grid_size, cfg.spacing, cfg.swarm_radius, cfg.area, cfg.search, cfg.search_speed * cfg.decision_period, cfg.swarm_radius + cfg.r_global)
    if cfg.planner == "coalition":
        from cadqn_sb3.baselines.coalition import CoalitionPlanner  # the baseline builds on the runtime

        stack = CoalitionPlanner(targets.kind, capacity, sweep.path, cfg.v_max)
    else:
        stack = DecisionStack(settings, policies, targets.kind, capacity, sweep, StillnessTracker(n, robots.position, FAIL_DETECT_TIME))
    safety = SafetyLayer(cfg.guard)

    every = max(1, int(round(cfg.decision_period / cfg.dt)))
    n_steps = int(math.ceil(cfg.time_limit / cfg.dt - 1e-9))
    fail_at = sorted((float(t), int(r)) for r, t in cfg.fail)
    waypoints = robots.position.copy()
    distance = np.zeros(n)
    close = np.zeros((n, n), dtype=bool)
    collisions, min_sep = 0, np.inf
    samples: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []

    def record(time: float) -> None:
        samples.append((time, robots.position.copy(), hale.position.copy(), targets.need.copy()))

    completion, t = None, 0.0
    all_hale = np.ones((1, n), dtype=bool)
    for step in range(n_steps):
        t = step * cfg.dt
        while fail_at and fail_at[0][0] <= t + 1e-9:
            robots.alive[fail_at.pop(0)[1]] = False
        if step % every == 0:
            readings = sense_targets(rng, robots.position, targets.positions, cfg.r_global, cfg.noise, cfg.miss_prob)
            near, _ = sense_neighbours(robots.position, cfg.r_local)
            stack.remember(t, robots.position, near, readings, targets.need, robots.alive, cfg.capture_radius)
            new = stack.decide(t, hale.position, robots.position, robots.alive, near, readings)
            robots.integral[np.any(new != waypoints, axis=1)] = 0.0
            waypoints = new
            record(t)
        psi_d, dist = desired_heading(robots, waypoints)
        psi_d = safety.deflect(robots.position, psi_d, robots.alive & (dist > 1e-6))
        turn(robots, psi_d, limits)
        speed = safety.limit(robots.position, robots.heading, pi_speed(robots, psi_d, dist, limits))
        distance += advance(robots, speed, limits)
        hale_watch.update(t + cfg.dt, robots.position, all_hale)
        hale.step(robots.position, ~hale_watch.presumed_failed(t + cfg.dt)[0], cfg.dt)
        stack.record_visits(targets.capture(t + cfg.dt, robots.position, capacity, cfg.capture_radius))
        rel = robots.position[None, :, :] - robots.position[:, None, :]
        d2 = rel[..., 0] ** 2 + rel[..., 1] ** 2
        np.fill_diagonal(d2, np.inf)
        min_sep = min(min_sep, float(np.sqrt(d2.min())))
        now = d2 < cfg.safety_distance**2
        collisions += int(np.triu(now & ~close).sum())
        close = now
        if not targets.live.any():
            completion = round(t + cfg.dt, 9)
            break
    t_end = completion if completion is not None else n_steps * cfg.dt
    record(t_end)
    times, positions, hales, needs = (np.array(column) for column in zip(*samples))
    trajectory = Trajectory(times, positions, hales, needs, targets.positions, targets.initial_need)
    return MissionResult(
        config=cfg,
        seed=seed,
        success=completion is not None,
        completion_time=completion,
        time=t_end,
        neutralised_at=targets.neutralised_at,
        visits=[(v.time, v.target, v.robot) for v in targets.visits],
        collisions=collisions,
        min_separation=min_sep,
        deflections=safety.deflections,
        holds=safety.holds,
        distance=distance,
        decisions=stack.decisions,
        conflict_decisions=stack.conflict_decisions,
        trajectory=trajectory,
        messages=stack.messages if cfg.planner == "coalition" else 0,
        failed=[int(i) for i in np.flatnonzero(~robots.alive)],
    )
