"""The mission world: a bounded area, targets and their neutralisation by robot visits.

Targets need ``L_j`` visits (SRT ``L_j = 1``, MRT ``L_j >= 2``) by *distinct* robots, in
sequence: a visit counts when a robot that has not visited the target yet comes within
the capture radius of it and carries a unit of the target's resource type (paper eq. 1-2).
The world knows nothing about how robots decide; it only keeps score.
"""

from dataclasses import dataclass, field

import numpy as np

from cadqn_sb3.runtime.sensors import none_within, pairwise_hypot

LAYOUTS = ("uniform", "clustered")
#: The paper's cluster count range (Sec. III-B: a random 1 <= m <= 5 each mission).
CLUSTER_RANGE = (1, 5)


def target_layout(
    rng: np.random.Generator,
    n_targets: int,
    area: tuple[float, float],
    layout: str = "uniform",
    n_clusters: int | None = None,
    cluster_radius: float = 10.0,
) -> np.ndarray:
    """``(n_targets, 2)`` target positions (m) inside ``[0, W] x [0, H]``.

    ``uniform``: independent uniform positions. ``clustered`` (paper Sec. III-B): ``m``
    cluster centres uniform in the area (kept ``cluster_radius`` inside the border),
    ``floor(M/m)`` targets uniform in the disc of each, the last cluster taking the
    remainder; ``m`` is drawn from 1..5 when ``n_clusters`` is None.
    """
    w, h = area
    if layout == "uniform":
        return rng.uniform((0.0, 0.0), (w, h), size=(n_targets, 2))
    if layout != "clustered":
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    m = int(rng.integers(CLUSTER_RANGE[0], CLUSTER_RANGE[1] + 1)) if n_clusters is None else n_clusters
    m = min(m, n_targets)
    sizes = [n_targets // m] * m
    sizes[-1] += n_targets - sum(sizes)
    centres = rng.uniform((cluster_radius, cluster_radius), (w - cluster_radius, h - cluster_radius), size=(m, 2))
    parts = []
    for centre, k in zip(centres, sizes, strict=True):
        radius = cluster_radius * np.sqrt(rng.uniform(size=k))
        angle = rng.uniform(0.0, 2 * np.pi, size=k)
        parts.append(centre + np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1))
    return np.concatenate(parts)


def start_positions(rng: np.random.Generator, n_robots: int, side: float, separation: float) -> np.ndarray:
    """``(n, 2)`` robot start positions in the ``side`` x ``side`` square at the area's
    bottom-left corner, pairwise at least ``separation`` apart (dart throwing; the square
    is grown by 10 % whenever 200 darts in a row miss, so it always finishes)."""
    placed = np.empty((n_robots, 2))
    count = misses = 0
    while count < n_robots:
        p = rng.uniform(0.0, side, size=2)
        if not np.count_nonzero(pairwise_hypot(p[None], placed[:count]) < separation):  # none placed too close
            placed[count] = p
            count += 1
            misses = 0
        else:
            misses += 1
            if misses >= 200:
                side *= 1.1
                misses = 0
    return placed


@dataclass
class Visit:
    """One counted visit: ``robot`` visited ``target`` at ``time`` s."""

    time: float
    target: int
    robot: int


@dataclass
class Targets:
    """The targets of a mission and their state.

    :param positions: ``(M, 2)`` positions (m).
    :param need: ``(M,)`` visits still needed (``L_j`` at the start; 0 = neutralised).
    :param kind: ``(M,)`` resource type each target needs (0 when there is one type).
    """

    positions: np.ndarray
    need: np.ndarray
    kind: np.ndarray
    initial_need: np.ndarray = field(init=False)
    visited: np.ndarray = field(init=False)  # (M, N) bool, set on first use
    visits: list[Visit] = field(default_factory=list)
    neutralised_at: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.initial_need = self.need.copy()
        self.neutralised_at = np.full(len(self.need), np.nan)
        self.visited = np.zeros((len(self.need), 0), dtype=bool)

    @property
    def live(self) -> np.ndarray:
        """``(M,)`` bool: targets still needing visits."""
        return self.need > 0

    def capture(
        self, time: float, robots: np.ndarray, capacity: np.ndarray, radius: float, alive: np.ndarray | None = None
    ) -> list[Visit]:
        """Count this step's visits and return them.

        A target takes at most one visit a step, from the nearest eligible robot within
        ``radius``: an operational one (``alive``) that has not visited it and holds its
        resource type (``capacity[i, kind] > 0``, decremented by the visit).

        :param robots: ``(N, 2)`` robot positions.
        :param capacity: ``(N, n_types)`` resource units held by each robot.
        :param alive: ``(N,)`` bool operational robots (default: all).
        """
        if self.visited.shape[1] != len(robots):
            self.visited = np.zeros((len(self.need), len(robots)), dtype=bool)
        live = (self.need > 0).nonzero()[0]
        if live.size == 0:
            return []
        targets = self.positions[live]
        if none_within(targets, robots, radius):  # most steps: no robot near a live target
            return []
        dist = pairwise_hypot(targets, robots)
        within = dist <= radius
        if not np.count_nonzero(within):
            return []
        eligible = within & ~self.visited[live] & (capacity[:, self.kind[live]].T > 0)
        if alive is not None:
            eligible &= np.asarray(alive, dtype=bool)[None, :]
        new = []
        for row in np.flatnonzero(eligible.any(axis=1)).tolist():
            j = int(live[row])
            i = int(np.argmin(np.where(eligible[row], dist[row], np.inf)))
            self.visited[j, i] = True
            capacity[i, self.kind[j]] -= 1
            self.need[j] -= 1
            if self.need[j] == 0:
                self.neutralised_at[j] = time
            new.append(Visit(time, j, i))
        self.visits.extend(new)
        return new
