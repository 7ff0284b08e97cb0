"""What each CA-DQN robot believes: its own memory of the targets and of who visited
what, built from its own sensing only (no robot-to-robot communication).

Kept for all robots at once, as arrays over robots ``N`` and targets ``M``. Nothing here
plans; :class:`~cadqn_sb3.runtime.cadqn_planner.CadqnPlanner` reads it to decide.
"""

from dataclasses import dataclass, field

import numpy as np

from cadqn_sb3.runtime.sensors import FAIL_DETECT_TIME, StillnessTracker, TargetReadings, pairwise_hypot
from cadqn_sb3.runtime.world import Visit

#: Allowance for target position noise when judging that a robot is at a target, m.
NOISE_ALLOWANCE = 0.5
#: How long a robot leaves a target to a neighbour that does not take it, and how long
#: (plus its id, in s) it tries a target of its own before it leaves it alone, s.
YIELD_TIME = 5.0
GIVE_UP_TIME = 10.0
#: How long a robot leaves alone a target it gave up, s.
DEFER_TIME = 30.0


@dataclass
class Beliefs:
    """Every robot's memory.

    ``known``/``position``/``need``: the targets it has sensed, where and how much need
    it last read; ``visited``: targets it visited itself; ``seen_visit[k, j, m]``: robot
    ``k`` inferred that robot ``m`` has visited target ``j`` (see :meth:`remember`);
    ``passed_until[k, j, m]``: until when ``k`` presumes that ``m``, which its allocation
    gave ``j`` but which did not take it, will not; ``gave_up_until``: until when it leaves a target it could not
    reach; ``waiting[k]``: since when each (target, robot) pair has stood in ``k``'s
    allocation; ``stillness``: which neighbours it has watched stand still (presumed
    failed).
    """

    known: np.ndarray
    position: np.ndarray
    need: np.ndarray
    visited: np.ndarray
    seen_visit: np.ndarray
    passed_until: np.ndarray
    gave_up_until: np.ndarray
    stillness: StillnessTracker
    waiting: list[dict[tuple[int, int], float]] = field(default_factory=list)

    @classmethod
    def empty(cls, robots: np.ndarray, m: int) -> "Beliefs":
        """Nothing known yet; ``robots`` are the start positions."""
        n = len(robots)
        return cls(
            np.zeros((n, m), bool),
            np.zeros((n, m, 2)),
            np.zeros((n, m), np.int64),
            np.zeros((n, m), bool),
            np.zeros((n, m, n), bool),
            np.zeros((n, m, n)),
            np.zeros((n, m)),
            StillnessTracker(n, robots, FAIL_DETECT_TIME),
            [{} for _ in range(n)],
        )

    def remember(
        self,
        time: float,
        robots: np.ndarray,
        near: np.ndarray,
        readings: TargetReadings,
        need: np.ndarray,
        active: np.ndarray,
        capture_radius: float,
    ) -> None:
        """Update every active robot's memory with this tick's readings (``need`` is what
        the sensor reads of a target it sees).

        Who visited what, inferred from sensing alone: a neighbour seen within
        ``capture_radius`` (plus the sensor noise allowance) of a live target has visited
        it -- the world counts a visit the moment an eligible robot gets that close, so
        it either just did or cannot; and when a target's need drops, the sensed robot
        nearest it is the visitor.
        """
        seen = readings.seen & active[:, None]
        dropped = seen & self.known & (need[None, :] < self.need) & ~self.visited
        for k, j in zip(*(i.tolist() for i in dropped.nonzero()), strict=True):  # np.argwhere, without its wrapper
            watchers = near[k].nonzero()[0]
            if watchers.size:
                d = np.hypot(*(robots[watchers] - readings.position[k, j]).T)
                self.seen_visit[k, j, watchers[np.argmin(d)]] = True
        ks, js = np.nonzero(seen & (need[None, :] > 0))
        if ks.size:
            gap = pairwise_hypot(readings.position[ks, js], robots)
            hit, m = np.nonzero((gap <= capture_radius + NOISE_ALLOWANCE) & near[ks])
            self.seen_visit[ks[hit], js[hit], m] = True
        self.known |= seen
        np.copyto(self.position, readings.position, where=seen[..., None])
        np.copyto(self.need, need, where=seen)
        self.stillness.update(time, robots, near)

    def record_visits(self, visits: list[Visit]) -> None:
        """A robot knows its own visits."""
        for v in visits:
            self.visited[v.robot, v.target] = True

    def excluded(self, k: int | tuple[np.ndarray, np.ndarray], time: float) -> np.ndarray:
        """``(M, N)`` bool: the (target, robot) pairs robot ``k`` leaves out of its
        allocation: visits it saw, and neighbours it presumes will not take a target.
        With ``k`` a pair of index arrays (robots, targets), ``(K, N)``: the robots each
        robot ``k[0][i]`` leaves out for target ``k[1][i]``."""
        return self.seen_visit[k] | (self.passed_until[k] > time)

    def presumed_failed(self, time: float) -> np.ndarray:
        """``(N, N)`` bool: the neighbours each robot presumes failed."""
        return self.stillness.presumed_failed(time)

    def note_allocation(self, k: int, choice: dict[int, int], time: float) -> None:
        """Robot ``k``'s allocation gave target ``choice[r]`` to robot ``r``. A neighbour
        that has not taken its target within ``YIELD_TIME`` is presumed, for ``DEFER_TIME``,
        not to (it may have visited it unseen, or be held off); a target ``k`` has given
        itself for ``GIVE_UP_TIME + k`` s without reaching it, it leaves alone for
        ``DEFER_TIME`` (two robots whose noisy estimates each make themselves the nearer can
        hold each other off a target, and a failed robot standing on a target makes it
        unreachable; staggering the patience by id breaks the tie)."""
        started = self.waiting[k]
        now = {}
        for r, j in choice.items():
            now[(j, r)] = started.get((j, r), time)
            if r != k and time - now[(j, r)] >= YIELD_TIME:
                self.passed_until[k, j, r] = time + DEFER_TIME
            elif r == k and time - now[(j, r)] >= GIVE_UP_TIME + k:
                self.gave_up_until[k, j] = time + DEFER_TIME
        self.waiting[k] = now
