"""The search sweep's geometry: the closed boustrophedon route over the area that every
robot knows in advance (the mission's sweep, ``mission.mission_sweep``,
which the CA-DQN search and the coalition baseline both follow).
"""

from itertools import pairwise

import numpy as np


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
    for a, b in pairwise(corners):
        k = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        pieces.append(a + (b - a) * (np.arange(k) / k)[:, None])
    return np.concatenate(pieces)
