"""Node handover: a robot moves onto a grid node only once the robot there leaves it.

The conflict game moves every robot at once, and lets a robot step into a node another
robot leaves in the same step. In a mission the moves are not simultaneous, and the robot
there may not leave at all: its own board, its right of way or its policy kept it on its
node, and a neighbour that pictured its goal wrong expects it to go. So a move the planner
flags (:attr:`~cadqn_sb3.runtime.planner.Commands.wait_clear`) starts only when no other
robot stands within ``HANDOVER_RADIUS`` of its goal, or every one that does is leaving it
(farther than ``LEAVING_RADIUS`` and receding at ``RECEDE_SPEED`` or more). Until then the
robot holds its place; it never changes a decision, only when a move starts. This is how
multi-robot path plans are executed robustly (a robot enters a node only after its
previous occupant has left it), here judged from what the local sensor sees, with no
message. A swap or a cycle of robots each waiting on the next holds all of them until
the next decision.

A held move keeps at least ``CATCH_UP`` of its planned duration once it starts, so a
robot released late still arrives near the next decision.
"""

import numpy as np

from cadqn_sb3.runtime.sensors import pairwise_hypot

#: Another robot this close to a flagged move's goal holds the move, m (the safety
#: distance, 2 m, plus room for a robot off its node by tracking error).
HANDOVER_RADIUS = 2.5
#: A robot farther than this from the goal and receding from it is leaving: it no
#: longer holds the move, m.
LEAVING_RADIUS = 1.0
#: How fast a robot must recede from the goal to count as leaving, m/s.
RECEDE_SPEED = 0.5
#: The least share of its planned duration a held move keeps once it starts.
CATCH_UP = 0.75


class Handover:
    """Which robots' moves wait for their goal node to be vacated, for ``n`` robots
    stepped every ``dt`` s; ``holds`` counts the robot-steps held."""

    def __init__(self, n: int, dt: float):
        self.recede = RECEDE_SPEED * dt
        self.waiting = np.zeros(n, dtype=bool)
        self._gap = np.full((n, n), np.inf)
        self.holds = 0

    def start(self, flagged: np.ndarray) -> None:
        """New moves: ``flagged`` ``(N,)`` bool, the robots whose move waits for its goal."""
        self.waiting = np.array(flagged, dtype=bool)
        self._gap.fill(np.inf)

    def held(self, goals: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """The robots whose move is still held this step (indices); the others that
        were waiting are released. ``goals``: ``(W, 2)`` the waiting robots' goals in
        the world now, in id order (``waiting.nonzero()``); ``positions``: ``(N, 2)``
        every robot (failed ones too: a failed robot never leaves)."""
        w = self.waiting.nonzero()[0]
        if not w.size:
            return w
        gap = pairwise_hypot(goals, positions)
        gap[np.arange(len(w)), w] = np.inf  # a robot never holds its own move
        leaving = (gap > LEAVING_RADIUS) & (gap >= self._gap[w] + self.recede)
        clear = np.logical_and.reduce((gap > HANDOVER_RADIUS) | leaving, axis=1)  # .all(axis=1), without its wrapper
        self._gap[w] = gap
        self.waiting[w[clear]] = False
        held = w[~clear]
        self.holds += len(held)
        return held
