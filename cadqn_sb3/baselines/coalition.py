"""The coalition-formation baseline: Manathara, Sujit, Beard (2011), modified for
sequential execution as the CA-DQN paper did, behind the runtime's planner interface.

**This planner communicates.** Robots broadcast requests, responses and invitations
(every message is counted in :attr:`CoalitionPlanner.messages` and reported as the
mission's ``messages``); CA-DQN robots exchange none. Everything else -- world, sensors,
kinematics, safety layer, start, time limit, search pace and sweep -- is the mission's
own, so only the decision layer differs.

The protocol, run on the mission's decision clock (one *step* = one decision tick):

* **search**: an idle robot follows the sweep every robot knows (the CA-DQN swarm's
  lanes), shifted by its own offset in the start square (so robots that start apart
  search apart, as the CA-DQN swarm's robots keep their places in the swarm), at the
  search pace -- no pre-agreed split of the sweep, no faster search;
* **request**: a robot that senses a live target it does not know to be tracked
  broadcasts a request (target id, its sensed position, the remaining need) and becomes
  the target's coordinator; several robots detecting it on the same step each broadcast
  one and the lowest id coordinates;
* **response**: every idle robot that hears the request and can help (holds the target's
  resource type and has not visited it) answers with its resources and its arrival time
  -- the straight line at ``v_max`` -- and waits; a robot answers one request a step, the
  one it would reach first (ties by target id). The coordinator, if idle, is a candidate
  too; its own answer is not a message;
* **formation**, one step later (:mod:`cadqn_sb3.baselines.formation`) over the
  responses that reached the coordinator: stage 1 the earliest arrivals until the need
  is met, stage 2 the smallest such coalition keeping the last; the coordinator
  broadcasts one invitation with the member list. Respondents not invited (or whose
  invitation was lost) return to search;
* **execution** (sequential): members fly straight to the target at ``v_max`` (their own
  latest reading of it, else the request's position); each visit decrements the need; a
  member returns to search after its visit, when it reads the target neutralised, or
  when the coalition's tracking time (below) is over;
* **deconfliction**: a robot that heard a request counts its target as tracked until
  the invitation is due; one that heard the invitation, for ``TRACK_SLACK`` times the
  coalition's delay plus ``TRACK_MARGIN`` s; if the target is still live after that -- a
  partial coalition, a failed member -- the next robot to sense it requests again.

Broadcasts arrive one step late, at robots within ``comm_range`` of the sender (None:
all), each lost for each receiver with probability ``comm_loss`` (drawn from the
mission's generator); the defaults are unlimited and lossless.
"""

from dataclasses import dataclass, field

import numpy as np

from cadqn_sb3.baselines.formation import Respondent, form_coalition
from cadqn_sb3.runtime.planner import Commands, Observation, PlannerSetup
from cadqn_sb3.runtime.search import Sweep

IDLE, WAITING, MEMBER = 0, 1, 2
#: How long past the invitation a target stays tracked: ``TRACK_SLACK * delay + TRACK_MARGIN``
#: s (the straight-line delay ignores turning and the safety layer's detours).
TRACK_SLACK = 2.0
TRACK_MARGIN = 5.0
#: A robot's sweep progresses along the path points within this distance of it, m; its
#: goal lies this far ahead along the path, m.
SWEEP_RADIUS = 5.0
SWEEP_LOOKAHEAD = 10.0
MESSAGE_KINDS = ("request", "response", "invitation")


@dataclass
class Request:
    """A pending request: the ``coordinator``, the target's sensed ``position`` and
    ``need`` vector, when it was made, and the respondents so far."""

    coordinator: int
    position: np.ndarray
    need: np.ndarray
    time: float
    respondents: list[Respondent] = field(default_factory=list)


class CoalitionPlanner:
    """The coalition baseline as a mission planner (see the module doc)."""

    name = "coalition"
    keeps_swarm_box = False

    def __init__(self) -> None:
        self.decisions = 0
        self.message_counts = dict.fromkeys(MESSAGE_KINDS, 0)

    def reset(self, setup: PlannerSetup) -> None:
        cfg = self.cfg = setup.config
        n, m = cfg.n_robots, len(setup.kinds)
        self.kinds = setup.kinds
        self.capacity = setup.capacity
        self.rng = setup.rng
        centre = np.full(2, cfg.start_size / 2)
        self.sweeps = []
        for start in setup.starts:
            path = np.clip(setup.sweep + (start - centre), 0.0, np.asarray(cfg.area, float))
            self.sweeps.append(Sweep(path, SWEEP_RADIUS, SWEEP_LOOKAHEAD))
        self.mode = np.full(n, IDLE)
        self.task = np.full(n, -1)
        self.invited_at = np.zeros((n, 2))  # the request's target position, for each member
        self.visited = np.zeros((n, m), bool)
        self.known = np.zeros((n, m), bool)
        self.position = np.zeros((n, m, 2))
        self.need = np.zeros((n, m), np.int64)
        self.pending: dict[int, Request] = {}
        self.tracked_until = np.full((n, m), -np.inf)
        self.message_counts = dict.fromkeys(MESSAGE_KINDS, 0)
        self.coalitions: list[tuple[float, int, list[int]]] = []
        self.decisions = 0

    @property
    def messages(self) -> int:
        """Messages broadcast so far (requests + responses + invitations)."""
        return sum(self.message_counts.values())

    def diagnostics(self) -> dict:
        """Messages by kind and the coalitions formed."""
        return {f"messages_{kind}": count for kind, count in self.message_counts.items()} | {
            "coalitions": len(self.coalitions)
        }

    def _hears(self, sender: int, robots: np.ndarray) -> np.ndarray:
        """``(N,)`` bool: which robots receive a broadcast from ``sender`` (itself included)."""
        cfg = self.cfg
        ok = np.ones(len(robots), dtype=bool)
        if cfg.comm_range is not None:
            ok &= np.hypot(*(robots - robots[sender]).T) <= cfg.comm_range
        if cfg.comm_loss > 0:
            ok &= self.rng.uniform(size=len(robots)) >= cfg.comm_loss
        ok[sender] = True
        return ok

    def decide(self, obs: Observation) -> Commands:
        """World waypoints after this step's messages (inactive robots stay put)."""
        for v in obs.visits:
            self.visited[v.robot, v.target] = True
        seen = obs.readings.seen & obs.alive[:, None]
        self.known |= seen
        self.position[seen] = obs.readings.position[seen]
        self.need[seen] = np.broadcast_to(obs.need, seen.shape)[seen]
        self._form(obs.time, obs.robots, obs.alive)
        self._release(obs.time, obs.alive)
        self._request_and_respond(obs.time, obs.robots, obs.alive, obs.readings)
        cfg = self.cfg
        goal = obs.robots.copy()
        speed = np.full(cfg.n_robots, cfg.search_speed)
        for k in np.flatnonzero(obs.alive):
            j = self.task[k]
            if self.mode[k] == MEMBER:
                goal[k] = self.position[k, j] if self.known[k, j] else self.invited_at[k]
                speed[k] = cfg.v_max
            else:
                goal[k] = self.sweeps[k].goal(obs.robots[k], obs.time)
        self.decisions += int(obs.alive.sum())
        arrive = obs.time + np.hypot(*(goal - obs.robots).T) / speed
        return Commands(goal, np.zeros(cfg.n_robots, dtype=bool), arrive)

    def _form(self, time: float, robots: np.ndarray, active: np.ndarray) -> None:
        """Coordinators of last step's requests invite their coalitions."""
        waiting = self.mode == WAITING  # every wait ends after one step, invited or not
        self.mode[waiting] = IDLE
        self.task[waiting] = -1
        for j, req in sorted(self.pending.items()):
            respondents = [r for r in req.respondents if active[r.robot]]
            members = form_coalition(req.need, respondents)
            if members and active[req.coordinator]:
                self.message_counts["invitation"] += 1
                hears = self._hears(req.coordinator, robots)
                delay = max(m.arrival for m in members)
                self.tracked_until[hears, j] = req.time + TRACK_SLACK * delay + TRACK_MARGIN
                joined = [m.robot for m in members if hears[m.robot]]
                for r in joined:
                    self.mode[r] = MEMBER
                    self.task[r] = j
                    self.invited_at[r] = req.position
                self.coalitions.append((time, j, joined))
            else:
                self.tracked_until[:, j] = np.minimum(self.tracked_until[:, j], time)
        self.pending = {}

    def _release(self, time: float, active: np.ndarray) -> None:
        """Members that visited their target, read it neutralised, or outlived the
        coalition's tracking time return to search."""
        for k in np.flatnonzero((self.mode == MEMBER) & active):
            j = self.task[k]
            if self.visited[k, j] or (self.known[k, j] and self.need[k, j] == 0) or time > self.tracked_until[k, j]:
                self.mode[k] = IDLE
                self.task[k] = -1

    def _request_and_respond(self, time: float, robots: np.ndarray, active: np.ndarray, readings) -> None:
        """Detectors of live targets they do not know to be tracked broadcast requests;
        idle robots that hear one answer."""
        sensed = readings.seen & active[:, None] & (self.need > 0) & (self.tracked_until <= time)
        heard = np.zeros((len(robots), 0), dtype=bool)
        order = []
        for j in np.flatnonzero(sensed.any(axis=0)):
            if j in self.pending:
                continue
            detectors = np.flatnonzero(sensed[:, j])
            self.message_counts["request"] += len(detectors)
            coordinator = int(detectors[0])
            need = np.zeros(self.capacity.shape[1], np.int64)
            need[self.kinds[j]] = self.need[coordinator, j]
            self.pending[int(j)] = Request(coordinator, readings.position[coordinator, j].copy(), need, time)
            hears = np.zeros(len(robots), dtype=bool)
            for d in detectors:
                hears |= self._hears(int(d), robots)
            self.tracked_until[hears, j] = time + 2 * self.cfg.decision_period
            heard = np.concatenate([heard, hears[:, None]], axis=1)
            order.append(int(j))
        if not order:
            return
        targets = np.array(order)
        where = np.stack([self.pending[j].position for j in targets])
        arrival = np.hypot(*(robots[:, None, :] - where[None, :, :]).transpose(2, 0, 1)) / self.cfg.v_max
        able = (self.capacity[:, self.kinds[targets]] > 0) & ~self.visited[:, targets] & heard
        able &= ((self.mode == IDLE) & active)[:, None]
        for k in np.flatnonzero(able.any(axis=1)):
            col = int(np.argmin(np.where(able[k], arrival[k], np.inf)))
            j = int(targets[col])
            req = self.pending[j]
            self.mode[k] = WAITING
            self.task[k] = j
            if k != req.coordinator:
                self.message_counts["response"] += 1
                if not self._hears(int(k), robots)[req.coordinator]:
                    continue  # the response was lost on its way
            resources = np.zeros(self.capacity.shape[1], np.int64)
            resources[self.kinds[j]] = 1  # one visit: a robot never hits a target twice
            req.respondents.append(Respondent(int(k), float(arrival[k, col]), resources))
