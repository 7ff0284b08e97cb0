"""The coalition-formation baseline: Manathara, Sujit, Beard (2011), modified for
sequential execution as the CA-DQN paper did.

**This planner communicates.** Robots broadcast requests, responses and invitations
(every message is counted in :attr:`CoalitionPlanner.messages` and reported as the
mission's ``messages``); CA-DQN robots exchange none. Everything else -- world, sensors,
kinematics, safety layer, time limit -- is the CA-DQN mission's own (``run_mission`` with
``planner="coalition"``), so only the decision layer differs.

The protocol, run on the mission's decision clock (one *step* = one decision tick):

* **search**: an idle robot sweeps the area on the closed boustrophedon the CA-DQN
  coverage search uses (same lanes), robot ``i`` starting ``i / N`` of the way along it so
  the robots spread over the sweep instead of trailing each other;
* **request**: a robot that senses a live target that is not tracked broadcasts a
  request (target id, its sensed position, the remaining need) and becomes the target's
  coordinator; several robots detecting it on the same step each broadcast one (they
  cannot know of each other yet) and the lowest id coordinates;
* **response**: every idle robot that can help (holds the target's resource type and
  has not visited it) answers with its resources and its arrival time -- the straight
  line at ``v_max`` -- and waits; a robot answers one request a step, the one it would
  reach first (ties by target id). The coordinator, if idle, is a candidate too; its own
  answer is not a message;
* **formation**, one step later (:mod:`cadqn_sb3.baselines.formation`): stage 1 the
  earliest arrivals until the need is met, stage 2 the smallest such coalition keeping
  the last; the coordinator broadcasts one invitation with the member list. Respondents
  not invited return to search at once;
* **execution** (sequential): members fly straight to the target (their own latest
  reading of it, else the request's position); each visit decrements the need; a
  member returns to search after its visit, when it reads the target neutralised, or
  when the coalition's tracking time (below) is over;
* **deconfliction**: a target named in a pending request counts as tracked, and after
  the invitation it stays tracked for ``TRACK_SLACK`` times the coalition's delay plus
  ``TRACK_MARGIN`` s (everyone knows the delay from the invitation); if it is still live
  after that -- a partial coalition, a failed member -- the next robot to sense it
  requests again. Broadcasts reach every robot, without loss, one step late.
"""

from dataclasses import dataclass, field

import numpy as np

from cadqn_sb3.baselines.formation import Respondent, form_coalition
from cadqn_sb3.runtime.search import Sweep
from cadqn_sb3.runtime.sensors import TargetReadings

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
    """The coalition baseline as a mission decision layer (same calls as the CA-DQN
    :class:`~cadqn_sb3.runtime.decision.DecisionStack`: ``remember``, ``decide``,
    ``record_visits``). See the module doc for the protocol.

    :param kinds: ``(M,)`` resource type each target needs.
    :param capacity: ``(N, n_types)`` resource units each robot holds (shared with the
        world, which decrements it on every visit).
    :param path: the sweep path, ``(P, 2)`` points 1 m apart.
    :param v_max: robot speed cap, m/s (for the arrival times).
    """

    def __init__(self, kinds: np.ndarray, capacity: np.ndarray, path: np.ndarray, v_max: float):
        n, m = capacity.shape[0], len(kinds)
        self.kinds = kinds
        self.capacity = capacity
        self.v_max = v_max
        self.sweeps = [Sweep(path, SWEEP_RADIUS, SWEEP_LOOKAHEAD) for _ in range(n)]
        for i, sweep in enumerate(self.sweeps):
            sweep.progress = (i * len(path)) // n
        self.mode = np.full(n, IDLE)
        self.task = np.full(n, -1)
        self.invited_at = np.zeros((n, 2))  # the request's target position, for each member
        self.visited = np.zeros((n, m), bool)
        self.known = np.zeros((n, m), bool)
        self.position = np.zeros((n, m, 2))
        self.need = np.zeros((n, m), np.int64)
        self.pending: dict[int, Request] = {}
        self.tracked_until = np.full(m, -np.inf)
        self.message_counts = dict.fromkeys(MESSAGE_KINDS, 0)
        self.coalitions: list[tuple[float, int, list[int]]] = []
        self.decisions = 0
        self.conflict_decisions = 0  # the baseline has no conflict scenarios

    @property
    def messages(self) -> int:
        """Messages broadcast so far (requests + responses + invitations)."""
        return sum(self.message_counts.values())

    def remember(
        self, time: float, robots: np.ndarray, near: np.ndarray, readings: TargetReadings, need: np.ndarray, active: np.ndarray, capture_radius: float
    ) -> None:
        """Store each active robot's readings of the targets (position and remaining need)."""
        seen = readings.seen & active[:, None]
        self.known |= seen
        self.position[seen] = readings.position[seen]
        self.need[seen] = np.broadcast_to(need, seen.shape)[seen]

    def record_visits(self, visits) -> None:
        """A robot knows its own visits."""
        for v in visits:
            self.visited[v.robot, v.target] = True

    def decide(self, time: float, hale: np.ndarray, robots: np.ndarray, active: np.ndarray, near: np.ndarray, readings: TargetReadings) -> np.ndarray:
        """``(N, 2)`` next waypoints after this step's messages (inactive robots keep their
        position; ``hale`` and ``near`` are unused: the baseline has no swarm)."""
        self._form(time, active)
        self._release(time, active)
        self._request_and_respond(time, robots, active, readings)
        waypoints = robots.copy()
        for k in np.flatnonzero(active):
            j = self.task[k]
            if self.mode[k] == MEMBER:
                waypoints[k] = self.position[k, j] if self.known[k, j] else self.invited_at[k]
            else:
                waypoints[k] = self.sweeps[k].goal(robots[k], time)
        self.decisions += int(active.sum())
        return waypoints

    def _form(self, time: float, active: np.ndarray) -> None:
        """Coordinators of last step's requests invite their coalitions."""
        for j, req in sorted(self.pending.items()):
            respondents = [r for r in req.respondents if active[r.robot]]
            members = form_coalition(req.need, respondents)
            for r in req.respondents:
                self.mode[r.robot] = IDLE
                self.task[r.robot] = -1
            if members:
                self.message_counts["invitation"] += 1
                delay = max(m.arrival for m in members)
                self.tracked_until[j] = req.time + TRACK_SLACK * delay + TRACK_MARGIN
                for m in members:
                    self.mode[m.robot] = MEMBER
                    self.task[m.robot] = j
                    self.invited_at[m.robot] = req.position
                self.coalitions.append((time, j, [m.robot for m in members]))
            else:
                self.tracked_until[j] = -np.inf
        self.pending = {}

    def _release(self, time: float, active: np.ndarray) -> None:
        """Members that visited their target, read it neutralised, or outlived the
        coalition's tracking time return to search."""
        for k in np.flatnonzero((self.mode == MEMBER) & active):
            j = self.task[k]
            if self.visited[k, j] or (self.known[k, j] and self.need[k, j] == 0) or time > self.tracked_until[j]:
                self.mode[k] = IDLE
                self.task[k] = -1

    def _request_and_respond(self, time: float, robots: np.ndarray, active: np.ndarray, readings: TargetReadings) -> None:
        """Detectors of untracked live targets broadcast requests; idle robots answer."""
        sensed = readings.seen & active[:, None] & (self.need > 0)
        untracked = self.tracked_until <= time
        for j in np.flatnonzero(untracked & sensed.any(axis=0)):
            detectors = np.flatnonzero(sensed[:, j])
            self.message_counts["request"] += len(detectors)
            coordinator = int(detectors[0])
            need = np.zeros(self.capacity.shape[1], np.int64)
            need[self.kinds[j]] = self.need[coordinator, j]
            self.pending[int(j)] = Request(coordinator, readings.position[coordinator, j].copy(), need, time)
            self.tracked_until[j] = np.inf
        if not self.pending:
            return
        targets = np.array(sorted(self.pending))
        where = np.stack([self.pending[j].position for j in targets])
        arrival = np.hypot(*(robots[:, None, :] - where[None, :, :]).transpose(2, 0, 1)) / self.v_max
        able = (self.capacity[:, self.kinds[targets]] > 0) & ~self.visited[:, targets]
        able &= ((self.mode == IDLE) & active)[:, None]
        for k in np.flatnonzero(able.any(axis=1)):
            col = int(np.argmin(np.where(able[k], arrival[k], np.inf)))
            j = int(targets[col])
            req = self.pending[j]
            resources = np.zeros(self.capacity.shape[1], np.int64)
            resources[self.kinds[j]] = 1  # one visit: a robot never hits a target twice
            req.respondents.append(Respondent(int(k), float(arrival[k, col]), resources))
            self.mode[k] = WAITING
            self.task[k] = j
            if k != req.coordinator:
                self.message_counts["response"] += 1
