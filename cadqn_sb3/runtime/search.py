"""Search: where a robot heads when it has no target to neutralise.

Each robot keeps its **own** memory (nothing is shared): the targets it has sensed
(last position and need) and the HALE's track.

``coverage`` rule (default):

* **goal**: the remembered live target outside the swarm box nearest the HALE, if it is
  within ``r_s + r_g`` of the HALE (the swarm must move to bring it in; inside the box
  allocation handles it, further away the sweep will), else a point on a boustrophedon
  sweep of the area that every robot knows in advance (:func:`sweep_path`). Where the
  swarm is along the sweep each robot reads from its own memory of the HALE's track
  (:class:`Sweep`); all robots sense the same HALE, so they reach the same goal without
  a message and the swarm moves as one. (Each robot heading for the unexplored cell of
  its own coverage map nearest the HALE instead pulled robots on opposite sides of the
  swarm, which had explored different discs, in opposite directions: it stalled.) A
  target missed in one sweep -- noise, missed detections, a failed robot -- is met on
  the next.
  A pursuit that has not brought its target into the box within ``PURSUIT_TIME`` makes
  the robot follow the sweep for ``DEFER_TIME`` (:class:`SearchGoals`): teammates that
  never sensed the target follow the sweep, robots pursuing different targets pull
  apart, and such a tug of war holds the swarm still; the sweep comes back to it.
* **target node** (:func:`step_toward`): two nodes from the robot's own in the direction
  from the HALE to the goal, clipped to the grid; robots at the front edge hold their
  edge node, which moves with the HALE. Robots crowding the front side of the grid pull
  the centroid, and so the HALE (capped at the search pace), that way: the swarm
  advances because its robots choose the front nodes. (From the robot's own position
  instead, the rim robots head for the goal point from all sides and the formation
  contracts rather than moves.)

``spread`` rule (the paper's): the target node is the grid node furthest from the
sensed neighbours (the paper's "select a target node away from the neighbouring
robots"). The HALE sits at the centroid and spreading is symmetric, so this alone
does not carry the swarm anywhere; it is kept for comparison.
"""

import math

import numpy as np

SEARCH_RULES = ("coverage", "spread")
#: cos(67.5 deg): a goal direction within 67.5 deg of an axis steps along it (8-way).
_AXIS_COS = math.cos(math.radians(67.5))


def sweep_path(area: tuple[float, float], spacing: float, margin: float, step: float = 1.0) -> np.ndarray:
    """``(P, 2)`` points ``step`` m apart along the closed sweep: ``n`` lanes evenly spread
    from ``margin`` to ``H - margin`` (``n`` the fewest with gaps of at most ``spacing``),
    each from ``margin`` to ``W - margin`` in alternating directions, then back along the
    same lanes in reverse order (a second pass, which only a mission with targets left
    after the first one reaches). The margins keep the swarm reaching the area's edges."""
    w, h = area
    lo, hi = min(margin, h / 2), max(h - margin, h / 2)
    n = max(1, int(np.ceil((hi - lo) / spacing - 1e-9)) + 1) if hi > lo else 1
    lanes = np.linspace(lo, hi, n) if n > 1 else np.array([h / 2])
    x0, x1 = min(margin, w / 2), max(w - margin, w / 2)
    corners = []
    for k, y in enumerate(lanes):
        xs = (x0, x1) if k % 2 == 0 else (x1, x0)
        corners += [(xs[0], y), (xs[1], y)]
    corners = np.array(corners + corners[::-1][1:])
    pieces = []
    for a, b in zip(corners[:-1], corners[1:]):
        k = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        pieces.append(a + (b - a) * (np.arange(k) / k)[:, None])
    return np.concatenate(pieces)


class Sweep:
    """A robot's memory of where the swarm is along the sweep: the furthest sweep point
    the HALE has come nearest to (within ``radius``); the goal is ``lookahead`` m beyond.
    If the HALE has passed nothing for ``patience`` s (the swarm cannot get close enough,
    e.g. crowded at an edge or held off by a failed robot), the progress moves on by the
    lookahead, so the sweep never stalls.

    :param path: the sweep points (:func:`sweep_path`), 1 m apart.
    :param radius: the HALE passes the sweep point nearest it if it is this close, m.
    :param lookahead: how far beyond the progress the goal lies, m.
    :param patience: how long the progress may stand still, s (default: for ever).
    """

    def __init__(self, path: np.ndarray, radius: float, lookahead: float, patience: float = math.inf):
        self.path = path
        self.radius = radius
        self.lookahead = int(round(lookahead))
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


def step_toward(own: tuple[int, int], hale: np.ndarray, goal_xy: np.ndarray, size: int | None) -> tuple[int, int]:
    """The coverage rule's target node: two nodes from ``own`` in the direction from the
    HALE to ``goal_xy`` (8-way, grid y downwards), clipped to the ``size x size`` grid (not
    clipped if ``size`` is None). Every robot takes the same direction, so the swarm
    translates instead of converging on the goal point."""
    heading = search_heading(hale, goal_xy)
    return own if heading is None else step_along(own, heading, size)


def search_heading(hale: np.ndarray, goal_xy: np.ndarray) -> tuple[int, int] | None:
    """The grid direction ``(sx, sy)`` of :func:`step_toward` (8-way, grid y downwards), or
    None when the goal is at the HALE."""
    dx, dy = float(goal_xy[0] - hale[0]), float(goal_xy[1] - hale[1])
    norm = math.hypot(dx, dy)
    if norm < 1e-9:
        return None
    sx = (dx > 0) - (dx < 0) if abs(dx) >= _AXIS_COS * norm else 0
    sy = (dy < 0) - (dy > 0) if abs(dy) >= _AXIS_COS * norm else 0  # grid y runs down
    return sx, sy


def step_along(own: tuple[int, int], heading: tuple[int, int], size: int | None) -> tuple[int, int]:
    """Two nodes from ``own`` along the grid direction ``heading``, clipped as in
    :func:`step_toward`."""
    sx, sy = heading
    if size is None:
        return own[0] + 2 * sx, own[1] + 2 * sy
    x, y, last = own[0] + 2 * sx, own[1] + 2 * sy, size - 1  # min(max(v, 0), last), without the calls:
    return 0 if x < 0 else last if x > last else x, 0 if y < 0 else last if y > last else y


def spread_node(cells: np.ndarray, neighbour_cells: np.ndarray, own: tuple[int, int]) -> tuple[int, int]:
    """The paper's rule: the node maximising the distance to the nearest sensed
    neighbour (grid units), ties to the node nearest ``own``, then the lowest index;
    ``own`` when no neighbour is sensed."""
    if len(neighbour_cells) == 0:
        return own
    d = np.hypot(*(cells[:, None, :] - neighbour_cells[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    own_d = np.abs(cells - np.asarray(own)).sum(axis=1)
    best = np.lexsort((own_d, -d))[0]
    return int(cells[best, 0]), int(cells[best, 1])


#: How long a robot steers toward a remembered target outside the swarm box before it
#: gives up, and how long it then follows the sweep before it pursues again, s.
PURSUIT_TIME = 20.0
DEFER_TIME = 30.0


class SearchGoals:
    """Every robot's search goal (see the module doc): its own pursuit memory, and the
    sweep progress, which all robots read alike from the HALE's track (kept once).

    :param sweep: the sweep progress (:class:`Sweep`).
    :param n: robots.
    :param pursuit_range: how far from the HALE a remembered target is pursued, m.
    """

    def __init__(self, sweep: Sweep, n: int, pursuit_range: float):
        self.sweep = sweep
        self.pursuit_range = pursuit_range
        self.pursuing = np.full(n, -1)
        self.pursue_start = np.zeros(n)
        self.deferred_until = np.zeros(n)

    def goals(self, time: float, hale: np.ndarray, pending: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """``(N, 2)`` goals: the nearest to the HALE of each robot's ``pending (N, M)``
        targets (live, remembered at ``positions (N, M, 2)``, outside the box) within
        the pursuit range, else the sweep goal."""
        goals = self.sweep.goal(hale, time)[None, :].repeat(len(pending), axis=0)
        overdue = (self.pursuing >= 0) & (time - self.pursue_start >= PURSUIT_TIME)
        self.deferred_until[overdue] = time + DEFER_TIME
        if np.count_nonzero(pending):
            distance = np.hypot(positions[..., 0] - hale[0], positions[..., 1] - hale[1])
            wanted = pending & (distance <= self.pursuit_range) & (self.deferred_until <= time)[:, None]
            pursue = wanted.any(axis=1)
            chosen = np.where(pursue, np.where(wanted, distance, np.inf).argmin(axis=1), -1)
            goals[pursue] = positions[pursue, chosen[pursue]]
        else:  # (most decisions) nothing to pursue: the sweep's goal for every robot
            chosen = np.full(len(pending), -1)
        fresh = chosen != self.pursuing
        self.pursue_start[fresh] = time
        self.pursuing = chosen
        return goals
