"""Search and pursuit: how the CA-DQN swarm moves while it has no target to neutralise
in its box, and how it makes for the targets it remembers.

**The route.** Every robot knows the same boustrophedon sweep over the area in advance
(the mission's sweep: lanes sized by what the swarm senses, the grid's width plus
``2 r_g``, the sweep the coalition baseline follows too). Where the swarm is along it
each robot reads from the HALE's track (:class:`Sweep`); all robots sense the same HALE,
so they all read the same point without a message. The route repeats: a target missed
in one pass (noise, missed detections, a failed robot) is met on the next.

**The grid carries the swarm.** A searching robot holds its node, or steps to a free
node nearer the grid's centre (:func:`formation_node`), so the formation stays compact
(the paper: "when no targets are detected, the target node and assigned node can be
the same, thus generating a straight-line trajectory"). The grid moves: each robot
centres it on the HALE plus its *lead* (:class:`SwarmLead`), an offset it computes from
the HALE's sensed velocity and the heading it wants, so that the robots' centroid, and
with it the HALE, moves at the search pace whatever the number of robots.

**Liveness.** Each robot makes for the live target it remembers nearest the HALE,
wherever it lies (:class:`Intentions`): its heading points at the target until the
target is inside the swarm box, and is then zero, so the swarm holds still while the
allocation sends robots to it. Without a remembered live target the
heading is the route's. A target made for longer than ``PURSUIT_TIME`` plus the flight
to it at the pace is left for ``PURSUIT_DEFER_TIME`` (the robot makes for the next one
or searches), so a target the swarm cannot finish (a mate that should visit it never
learns of it) cannot hold the swarm for ever; the route and the memory bring it back.
Robots that remember the same targets, as robots flying together mostly do, want the
same heading and build the same grid; where memories differ, the leads differ by at
most twice their limit until the headings agree again and the leads saturate alike.

``spread`` rule (the paper's): a searching robot's target node is instead the node next
to it (or its own) furthest from its sensed neighbours, up to ``SPREAD_NODES`` apart
("select a target node away from the neighbouring robots"), then nearest the centre;
the grid carries it alike.
"""

import math
from collections.abc import Callable

import numpy as np


class Sweep:
    """A robot's memory of where the swarm is along the sweep: the furthest sweep point
    the HALE has come nearest to (within ``radius``); the goal is ``lookahead`` m beyond.
    If the HALE has passed nothing for ``patience`` s (the swarm cannot get close enough,
    e.g. crowded at an edge or held off by a failed robot), the progress moves on by the
    lookahead, so the sweep never stalls.

    :param path: the sweep points (:func:`~cadqn_sb3.runtime.sweep.sweep_path`), 1 m apart.
    :param radius: the HALE passes the sweep point nearest it if it is this close, m.
    :param lookahead: how far beyond the progress the goal lies, m.
    :param patience: how long the progress may stand still, s (default: for ever).
    """

    def __init__(self, path: np.ndarray, radius: float, lookahead: float, patience: float = math.inf):
        self.path = path
        self.radius = radius
        self.lookahead = round(float(lookahead))
        self._window = np.arange(self.lookahead)
        self.patience = patience
        self.progress = 0
        self.moved_at = 0.0

    def goal(self, hale: np.ndarray, time: float = 0.0) -> np.ndarray:
        """Update the progress with the HALE's position at ``time`` and return the goal."""
        # look no further than the lookahead, or the progress can cut across to a later
        # stretch of the sweep that passes nearby, skipping the rest of a lane
        ahead = (self.progress + self._window) % len(self.path)
        gap = self.path[ahead] - hale
        d = np.hypot(gap[:, 0], gap[:, 1])
        nearest = int(d.argmin())
        if d[nearest] <= self.radius and nearest > 0:  # the HALE's projection on the sweep
            self.progress, self.moved_at = int(ahead[nearest]), time
        elif time - self.moved_at >= self.patience:
            self.progress, self.moved_at = int(ahead[-1]), time
        return self.path[(self.progress + self.lookahead) % len(self.path)]


#: How far apart, in grid nodes, the ``spread`` rule keeps a robot from its nearest
#: sensed neighbour before it closes in toward the grid's centre.
SPREAD_NODES = 2.0
#: The eight nodes around a node, as offsets: the four moves first, then the diagonals.
AROUND = ((-1, 0), (0, -1), (1, 0), (0, 1), (-1, -1), (1, -1), (1, 1), (-1, 1))


def formation_node(
    own: tuple[int, int],
    neighbours: list[tuple[int, int]],
    exists: Callable[[tuple[int, int]], bool],
    centre: float,
    spread: float = 0.0,
) -> tuple[int, int]:
    """A searching robot's target node: of ``own`` and the nodes around it (8-way) that
    exist and no sensed neighbour holds, the one furthest from its nearest neighbour up
    to ``spread`` nodes, then nearest the grid's centre cell ``(centre, centre)``; ties to
    ``own``, then in the order of :data:`AROUND`. With ``spread = 0`` (the ``coverage``
    rule) the formation closes in around the centre; with ``SPREAD_NODES`` (the paper's
    ``spread``: "a target node away from the neighbouring robots") robots first move
    apart, one node at a time. Either way the formation stays centred where the swarm's
    lead puts the grid, so the HALE, which follows the robots' centroid, moves with it."""
    held = set(neighbours)

    def score(node: tuple[int, int]) -> tuple[float, float]:
        apart = min((math.hypot(node[0] - x, node[1] - y) for x, y in neighbours), default=spread)
        return min(apart, spread), -math.hypot(node[0] - centre, node[1] - centre)

    best, best_score = own, score(own)
    for dx, dy in AROUND:
        node = (own[0] + dx, own[1] + dy)
        if node not in held and exists(node):
            (apart, near), (best_apart, best_near) = score(node), best_score
            if apart > best_apart + 1e-9 or (apart > best_apart - 1e-9 and near > best_near + 1e-9):
                best, best_score = node, (apart, near)
    return best


class SwarmLead:
    """One robot's offset of the swarm's grid from the HALE, m, which carries the swarm
    at the search pace along the robot's heading: the robot holds its node of the grid
    centred on the HALE plus this offset, and the HALE flies toward the robots'
    centroid. The offset is an integral law on the HALE's velocity, which every robot
    senses alike, so robots that want the same heading compute the same offset and build
    the same grid: each decision it moves by ``gain`` times the velocity error (the
    search pace along ``heading``, or zero to hold still, minus the HALE's velocity)
    over the HALE's approach rate, kept within ``limit`` m of the HALE.

    :param pace: the search pace, m/s.
    :param rate: the HALE's approach rate toward the centroid, 1/s.
    :param limit: the longest offset, m.
    :param gain: the share of the velocity error corrected each decision.
    """

    def __init__(self, pace: float, rate: float, limit: float, gain: float = 0.5):
        self.pace = pace
        self.rate = rate
        self.limit = limit
        self.gain = gain
        self.offset = np.zeros(2)

    def update(self, hale_velocity: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """The offset after this decision's velocity reading (``heading``: a unit vector,
        or zero to hold still)."""
        (hx, hy), (vx, vy), (ox, oy) = (np.asarray(v, float).tolist() for v in (heading, hale_velocity, self.offset))
        k = self.gain / self.rate
        ox, oy = ox + k * (self.pace * hx - vx), oy + k * (self.pace * hy - vy)
        norm = math.hypot(ox, oy)
        scale = self.limit / norm if norm > self.limit else 1.0
        self.offset = np.array([ox * scale, oy * scale])
        return self.offset


#: How long a robot makes for a remembered target (beyond the flight to it at the pace)
#: before it gives up, and how long it then leaves that target, s.
PURSUIT_TIME = 20.0
PURSUIT_DEFER_TIME = 30.0


class Intentions:
    """The remembered live target each robot makes for: the one nearest the HALE, from
    the robot's own memory, wherever it lies. A robot that has made for one target for
    ``PURSUIT_TIME`` plus the time to fly to it at the pace without neutralising it
    leaves it for ``PURSUIT_DEFER_TIME`` (and makes for the next, or searches).

    :param n: robots.
    :param m: targets.
    :param pace: the search pace, m/s.
    """

    def __init__(self, n: int, m: int, pace: float):
        self.pace = pace
        self.target = np.full(n, -1)
        self.since = np.zeros(n)
        self.allowed = np.zeros(n)
        self.deferred = np.zeros((n, m))

    def update(self, time: float, hale: np.ndarray, live: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """``(N,)`` the target each robot makes for (-1: none), from ``live (N, M)``: its
        remembered live targets, at ``positions (N, M, 2)``."""
        rows = np.arange(len(live))
        overdue = (self.target >= 0) & (time - self.since >= self.allowed)
        self.deferred[rows[overdue], self.target[overdue]] = time + PURSUIT_DEFER_TIME
        distance = np.hypot(positions[..., 0] - hale[0], positions[..., 1] - hale[1])
        wanted = live & (self.deferred <= time)
        chosen = np.where(wanted.any(axis=1), np.where(wanted, distance, np.inf).argmin(axis=1), -1)
        new = chosen != self.target
        self.since[new] = time
        self.allowed[new] = PURSUIT_TIME + distance[rows, np.maximum(chosen, 0)][new] / self.pace
        self.target = chosen
        return chosen


def unit(vector: np.ndarray) -> np.ndarray:
    """``vector`` scaled to length 1 (zero stays zero)."""
    norm = math.hypot(*np.asarray(vector, float).tolist())
    return np.zeros(2) if norm < 1e-9 else np.asarray(vector, float) / norm
