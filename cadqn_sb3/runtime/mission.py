"""One swarm mission as a steppable simulation: :class:`Mission` (``reset(seed)`` /
``step()`` at ``dt``, or ``run(seed)`` to the end, with hooks) and :func:`run_mission`,
which runs one to the end.

At every control step ``dt`` the mission moves the robots toward their reference points
(the planner's commands), runs the optional safety layer, the HALE and target capture,
and records the trace. On the decision clock (every ``decision_period`` s) it senses for
every robot and asks the planner (:mod:`~cadqn_sb3.runtime.planner`) for new commands.
All randomness (target layout, start positions and headings, sensor noise, missed
detections, a planner's draws) comes from one ``numpy.random.Generator`` seeded with the
mission seed, so a seed fixes the mission.

**Reference points.** A command asks a robot to be at a goal by a time; from where the
robot stands when it is given, the robot's reference point moves to the goal at a
constant rate and stays there (in the HALE's frame for grid nodes, which move with the
swarm; in the world for targets). A move the planner flags ``wait_clear`` starts only
once its goal is vacated (:mod:`~cadqn_sb3.runtime.handover`): until then its reference
holds where the robot stands. The PI controller turns the reference into the
velocity command, heading and speed (:mod:`~cadqn_sb3.runtime.robots`). A planner that keeps the swarm box has every
reference bounded by the box (shrunk by ``BOX_MARGIN``) and the area, so no command
leads a robot out of either; the safety layer's detours respect both too; and no
robot's step crosses the area's edge or the box's (a fence in the motion controller:
a robot turning onto its reference would otherwise swing out).
"""

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.hale import Hale
from cadqn_sb3.runtime.handover import CATCH_UP, Handover
from cadqn_sb3.runtime.planner import Commands, Observation, Planner, PlannerSetup
from cadqn_sb3.runtime.result import MissionResult
from cadqn_sb3.runtime.robots import RobotStates, advance, command_heading, drive_speed, fence, pi_velocity, turn
from cadqn_sb3.runtime.safety import SafetyLayer, pair_offsets
from cadqn_sb3.runtime.sensors import FAIL_DETECT_TIME, StillnessTracker, sense_neighbours, sense_targets
from cadqn_sb3.runtime.sweep import sweep_path
from cadqn_sb3.runtime.trace import TraceRecorder, containment
from cadqn_sb3.runtime.world import Targets, start_positions, target_layout

#: How far inside the swarm box's edge and the area's edge reference points stay, m.
BOX_MARGIN = 0.5
AREA_MARGIN = 0.5
#: How far from a robot, short of the swarm box's half side, the HALE may go, m: a robot
#: held at a point of the box (a target it neutralises) holds the box, which cannot then
#: leave it behind (its reference point stays ``BOX_MARGIN`` inside the box's edge).
HALE_TETHER = 0.3
#: How far beyond the swarm box's edge a robot's own step may take it, m.
FENCE_SLACK = 0.1
#: How far inside the area the HALE keeps the grid's outer nodes, m (room for a robot
#: on an edge node to turn without crossing the area's edge) ...
GRID_INSET = 1.5
#: ... unless the box would then not reach this far beyond the area's edges, m: every
#: point of the area can lie inside the box.
BOX_REACH = 3.5


def make_targets(cfg: MissionConfig, rng: np.random.Generator) -> Targets:
    """The mission's targets: layout, which are MRTs, and their resource types."""
    pos = target_layout(rng, cfg.n_targets, cfg.area, cfg.layout, cfg.n_clusters, cfg.cluster_radius)
    need = np.ones(cfg.n_targets, dtype=np.int64)
    need[rng.choice(cfg.n_targets, size=cfg.n_mrt, replace=False)] = cfg.mrt_need
    kind = rng.integers(cfg.n_resource_types, size=cfg.n_targets)
    return Targets(pos, need, kind)


def mission_sweep(cfg: MissionConfig) -> np.ndarray:
    """The search sweep every robot knows in advance: lanes ``cfg.lanes`` apart, kept
    the grid's half extent inside the area's edges (so the swarm's robots reach them)."""
    return sweep_path(cfg.area, cfg.lanes, cfg.sensed_half_width)


class Mission:
    """A steppable mission: ``reset(seed)``, then ``step()`` until ``done``; ``result()``
    (``run(seed)`` does all three).

    Between decisions a caller may also drive it itself: ``decision_due`` says when a
    decision is due, ``observe()`` builds the planner's observation, ``command()`` sets
    the robots' commands, ``advance()`` runs one control step (``step()`` is these four).

    :param config: the mission's options; a planner that names itself (``name``) is
        recorded under its own name (``config`` is then replaced by a copy with it).
    :param planner: the decision layer (:class:`~cadqn_sb3.runtime.planner.Planner`).
    """

    def __init__(self, config: MissionConfig, planner: Planner):
        name = getattr(planner, "name", config.planner)
        self.config = config if name == config.planner else replace(config, planner=name)
        self.planner = planner
        self.every = max(1, round(float(config.decision_period / config.dt)))
        self.n_steps = math.ceil(config.time_limit / config.dt - 1e-9)
        self._motion = config.motion
        self._started = False

    # -- lifecycle -------------------------------------------------------------------

    def reset(self, seed: int = 0) -> None:
        """Lay out a new mission with ``seed`` and hand the planner its setup."""
        cfg = self.config
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.targets = make_targets(cfg, self.rng)
        n = cfg.n_robots
        self.robots = RobotStates.at(
            start_positions(self.rng, n, min(cfg.start_size, *cfg.area), cfg.guard + 1.0), self.rng.uniform(-np.pi, np.pi, n)
        )
        self.capacity = np.full(
            (n, cfg.n_resource_types), np.iinfo(np.int64).max if cfg.capacity is None else cfg.capacity, dtype=np.int64
        )
        inset = np.minimum(
            max(min(cfg.grid_half_extent + GRID_INSET, cfg.swarm_radius - BOX_REACH), 0.0), np.asarray(cfg.area, float) / 2
        )
        self.hale = Hale(
            self.robots.position.mean(axis=0), cfg.search_speed, bounds=(inset, np.asarray(cfg.area, float) - inset)
        )
        self.hale_watch = StillnessTracker(1, self.robots.position, FAIL_DETECT_TIME)
        self._in_view = np.ones((1, n), dtype=bool)  # the HALE sees every robot
        self.safety = SafetyLayer(cfg.safety_distance, cfg.v_max, cfg.dt) if cfg.safety else None
        self.fail_at = sorted((float(t), int(r)) for r, t in cfg.fail)
        self.step_index = 0
        self.time = 0.0
        self.completion: float | None = None
        self.distance = np.zeros(n)
        self.robot_steps = 0
        self._close = np.zeros((n, n), dtype=bool)
        self.collisions, self.min_separation, self._closest = 0, math.inf, math.inf
        self.close_onsets = np.zeros(n, dtype=np.int64)  # per robot: approaches closer than the safety distance
        self._pairs = pair_offsets(self.robots.position)
        self._new_visits: list = []
        self.handover = Handover(n, cfg.dt)
        self._goal = self.robots.position.copy()
        self._start = self.robots.position.copy()
        self._relative = np.zeros(n, dtype=bool)
        self._t0 = np.zeros(n)
        self._t1 = np.zeros(n)
        self._span = self._t1 - self._t0
        self._travel = self._goal - self._start
        with np.errstate(divide="ignore", invalid="ignore"):
            self._pace = self._travel / self._span[:, None]
        self._area = np.asarray(cfg.area, float)
        self._alive_pairs: np.ndarray | None = None  # distinct operational pairs, until a failure
        self.planner.reset(
            PlannerSetup(cfg, self.targets.kind, self.capacity, self.robots.position.copy(), mission_sweep(cfg), self.rng)
        )
        self.recorder = TraceRecorder(
            np.asarray(cfg.area, float), cfg.swarm_radius, self.targets.positions, self.targets.initial_need
        )
        self._apply_failures()
        self._record()
        self._started = True

    @property
    def done(self) -> bool:
        """Every target neutralised, or the time limit reached."""
        return self.completion is not None or self.step_index >= self.n_steps

    @property
    def decision_due(self) -> bool:
        """Whether the planner decides before the next control step."""
        return self.step_index % self.every == 0

    def step(self) -> None:
        """One control step of ``dt``, deciding first when the decision clock says so."""
        self._check_running()
        if self.decision_due:
            self._decide()
        self.advance()

    def run(
        self,
        seed: int = 0,
        on_decision: Callable[[Observation, Commands], None] | None = None,
        on_step: Callable[["Mission"], None] | None = None,
    ) -> MissionResult:
        """``reset(seed)``, then ``step()`` until ``done``; the result.

        :param on_decision: called with the observation and the planner's commands after
            each decision (once the robots have them, before the control step).
        :param on_step: called with the mission after each control step (``advance()``).
        """
        self.reset(seed)
        while not self.done:
            if self.decision_due:
                obs, commands = self._decide()
                if on_decision is not None:
                    on_decision(obs, commands)
            self.advance()
            if on_step is not None:
                on_step(self)
        return self.result()

    # -- the decision interface ------------------------------------------------------

    def observe(self) -> Observation:
        """Sense for every robot (draws sensor noise) and package what they sensed."""
        self._check_running()
        cfg, pos = self.config, self.robots.position
        readings = sense_targets(self.rng, pos, self.targets.positions, cfg.r_global, cfg.noise, cfg.miss_prob)
        near, _ = sense_neighbours(pos, cfg.r_local)
        visits, self._new_visits = self._new_visits, []
        return Observation(
            self.time,
            self.hale.position.copy(),
            self.hale.velocity.copy(),
            pos.copy(),
            self.robots.heading.copy(),
            self.robots.alive.copy(),
            near,
            readings,
            self.targets.need.copy(),
            visits,
        )

    def command(self, commands: Commands) -> None:
        """Give every robot its commands (see the module doc)."""
        self._check_running()
        n = self.config.n_robots
        goal, relative, arrive = (np.asarray(a) for a in (commands.goal, commands.relative, commands.arrive))
        if goal.shape != (n, 2) or relative.shape != (n,) or arrive.shape != (n,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"commands must be goal (N, 2) finite, relative (N,), arrive (N,) for N = {n} robots")
        self._goal = goal.astype(float)  # (astype copies)
        self._relative = relative.astype(bool)
        self._start = self.robots.position - np.where(self._relative[:, None], self.hale.position, 0.0)
        self._t0 = np.full(n, self.time)
        self._t1 = np.maximum(arrive.astype(float), self.time + self.config.dt)
        self._span = self._t1 - self._t0
        self._travel = self._goal - self._start
        self._pace = self._travel / self._span[:, None]
        flagged = np.zeros(n, dtype=bool) if commands.wait_clear is None else np.asarray(commands.wait_clear, dtype=bool)
        if flagged.shape != (n,):
            raise ValueError(f"commands.wait_clear must be (N,) bool for N = {n} robots")
        self.handover.start(flagged & (np.abs(self._travel).max(axis=1) > 1e-9))
        self.robots.integral[:] = 0.0

    def advance(self) -> None:
        """One control step: motion, safety layer, HALE, capture, accounting, trace."""
        self._check_running()
        cfg, robots = self.config, self.robots
        lo, hi = self._region()
        if np.count_nonzero(self.handover.waiting):
            self._hold_handovers()
        velocity = self._velocity_commands(lo, hi)
        psi_d, command = command_heading(robots, velocity)
        guarded = self.safety.guarded(robots.position, self._pairs) if self.safety is not None else None
        if self.safety is not None:
            step = np.where(robots.alive, np.minimum(command, cfg.v_max) * cfg.dt, 0.0)
            psi_d = self.safety.deflect(robots.position, psi_d, step, lo, hi, cfg.v_max * cfg.dt, guarded)
        turn(robots, psi_d, self._motion)
        speed = drive_speed(robots, psi_d, command, self._motion)
        if self.safety is not None:
            speed = self.safety.limit(robots.position, robots.heading, speed, guarded, robots.direction)
            robots.speed = speed
        speed = fence(robots, speed, *self._fence(), cfg.dt)
        self.distance += advance(robots, speed, self._motion)
        self.robot_steps += int(np.count_nonzero(robots.alive))
        self.step_index += 1
        self.time = round(self.step_index * cfg.dt, 9)
        self._apply_failures()
        self.hale_watch.update(self.time, robots.position, self._in_view)
        tether = cfg.swarm_radius - BOX_MARGIN + HALE_TETHER if self.planner.keeps_swarm_box else None
        self.hale.step(robots.position, ~self.hale_watch.presumed_failed(self.time)[0], cfg.dt, tether)
        self._new_visits += self.targets.capture(self.time, robots.position, self.capacity, cfg.capture_radius, robots.alive)
        self._count_collisions()
        self._record()
        if not np.count_nonzero(self.targets.live):
            self.completion = self.time

    # -- internals -------------------------------------------------------------------

    def _decide(self) -> tuple[Observation, Commands]:
        """Observe, ask the planner, command the robots."""
        obs = self.observe()
        commands = self.planner.decide(obs)
        self.command(commands)
        return obs, commands

    def _check_running(self) -> None:
        if not self._started:
            raise RuntimeError("call reset(seed) before stepping the mission")
        if self.done:
            raise RuntimeError("the mission is over (every target neutralised or the time limit reached): call reset()")

    def _apply_failures(self) -> None:
        while self.fail_at and self.fail_at[0][0] <= self.time + 1e-9:
            self.robots.alive[self.fail_at.pop(0)[1]] = False
            self._alive_pairs = None

    def _hold_handovers(self) -> None:
        """Hold the moves still waiting for their goal node to be vacated
        (:mod:`~cadqn_sb3.runtime.handover`): each starts later, from where its robot
        holds its place, and keeps at least ``CATCH_UP`` of its duration."""
        w = self.handover.waiting.nonzero()[0]
        goals = self._goal[w] + np.where(self._relative[w, None], self.hale.position, 0.0)
        held = self.handover.held(goals, self.robots.position)
        if held.size:
            t1 = np.maximum(self._t1[held], self.time + CATCH_UP * self._span[held])
            span = t1 - self.time  # the new t1 - t0
            self._t0[held], self._t1[held], self._span[held] = self.time, t1, span
            self._pace[held] = self._travel[held] / span[:, None]

    def _region(self) -> tuple[np.ndarray, np.ndarray]:
        """``(2,)`` lower and upper corners every robot's reference must stay within."""
        return self._corners(AREA_MARGIN, self.config.swarm_radius - BOX_MARGIN)

    def _fence(self) -> tuple[np.ndarray, np.ndarray]:
        """``(2,)`` corners no robot's step may cross: the area, and for a planner that
        keeps the swarm box the box widened by ``FENCE_SLACK`` (the HALE moves after the
        robots, by at most the search pace times ``dt``: a robot on the fence is then still
        within the box's 1 m tolerance)."""
        return self._corners(0.0, self.config.swarm_radius + FENCE_SLACK)

    def _corners(self, area_inset: float, half: float) -> tuple[np.ndarray, np.ndarray]:
        """The area shrunk by ``area_inset``, and for a planner that keeps the swarm box
        the box of half side ``half`` around the HALE within it, m."""
        (w, h), (x, y) = self._area.tolist(), self.hale.position.tolist()
        lo, hi = [area_inset, area_inset], [w - area_inset, h - area_inset]
        if self.planner.keeps_swarm_box:  # two numbers a corner: plain floats
            lo = [max(lo[0], x - half), max(lo[1], y - half)]
            hi = [min(hi[0], x + half), min(hi[1], y + half)]
        return np.array(lo), np.array(hi)

    def _velocity_commands(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``(N, 2)`` velocity commands toward the moving reference points, each kept in
        its region ``[lo, hi]``."""
        relative = self._relative[:, None]
        frame = np.where(relative, self.hale.position, 0.0)
        frame_velocity = np.where(relative, self.hale.velocity, 0.0)
        s = ((self.time - self._t0) / self._span).clip(0.0, 1.0)  # ndarray.clip: np.clip without its dispatch
        reference = frame + self._start + self._travel * s[:, None]
        going = (s < 1.0) & ~self.handover.waiting
        feed = frame_velocity + np.where(going[:, None], self._pace, 0.0)
        low, high = reference <= lo, reference >= hi
        if np.count_nonzero(low | high):  # else all strictly inside: nothing to clip
            # a reference held at the region's edge does not carry the robot on across it
            feed = np.where((low & (feed < 0)) | (high & (feed > 0)), 0.0, feed)
            reference = reference.clip(lo, hi)
        return pi_velocity(self.robots, reference, feed, self._motion)

    def _count_collisions(self) -> None:
        """Pairs of operational robots closer than the safety distance (each approach
        once; ``close_onsets`` counts them per robot) and the closest such pair, as
        :func:`~cadqn_sb3.runtime.trace.containment` counts them from the trace."""
        self._pairs = pair_offsets(self.robots.position)  # also the next step's safety check
        d2 = np.where(self._operational_pairs(), self._pairs[2], np.inf)
        if self._n_alive > 1:
            closest = float(np.minimum.reduce(d2, axis=None))  # d2.min(), without its wrapper
            if closest < self._closest:  # sqrt is monotone: the squares decide
                self._closest, self.min_separation = closest, float(np.sqrt(closest))
        now = d2 < self.config.safety_distance**2
        onset = now > self._close  # now & ~close
        if np.count_nonzero(onset):
            per_robot = onset.sum(axis=1)
            self.collisions += int(per_robot.sum()) // 2  # onset is symmetric
            self.close_onsets += per_robot
        self._close = now

    def _operational_pairs(self) -> np.ndarray:
        """``(N, N)`` bool pairs of distinct operational robots (kept until one fails)."""
        if self._alive_pairs is None:
            alive = self.robots.alive
            self._alive_pairs = alive[:, None] & alive[None, :]
            np.fill_diagonal(self._alive_pairs, False)
            self._n_alive = int(alive.sum())
        return self._alive_pairs

    def _record(self) -> None:
        r = self.robots
        self.recorder.record(self.time, r.position, r.heading, r.alive, self.hale.position, self.targets.need)

    # -- the result ------------------------------------------------------------------

    def _containment(self, trace) -> dict:
        """The trace's check; the box figures only for a planner that keeps the box."""
        found = containment(trace, self.config.safety_distance)
        if not self.planner.keeps_swarm_box:
            found.update(max_box_excess_m=None, box_violations=None)
        return found

    def result(self) -> MissionResult:
        """What the mission produced so far (normally called once ``done``)."""
        trace = self.recorder.trace()
        return MissionResult(
            config=self.config,
            seed=self.seed,
            success=self.completion is not None,
            completion_time=self.completion,
            time=self.time,
            neutralised_at=self.targets.neutralised_at.copy(),
            visits=[(v.time, v.target, v.robot) for v in self.targets.visits],
            collisions=self.collisions,
            min_separation=self.min_separation,
            deflections=self.safety.deflections if self.safety else 0,
            slowdowns=self.safety.slowdowns if self.safety else 0,
            interventions=self.safety.interventions if self.safety else 0,
            handover_holds=self.handover.holds,
            robot_steps=self.robot_steps,
            distance=self.distance.copy(),
            decisions=self.planner.decisions,
            messages=self.planner.messages,
            containment=self._containment(trace),
            diagnostics=self.planner.diagnostics(),
            trace=trace,
            failed=[int(i) for i in np.flatnonzero(~self.robots.alive)],
        )


def run_mission(config: MissionConfig, planner: Planner, seed: int = 0) -> MissionResult:
    """Simulate one mission with ``planner`` and the mission ``seed`` to its end."""
    return Mission(config, planner).run(seed)
