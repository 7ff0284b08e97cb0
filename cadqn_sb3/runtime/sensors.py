"""What a robot senses: targets (global sensor), neighbours (local sensor), and which
neighbours have stopped for good. Nothing here is communicated; every reading is a
function of the true world and the robot's own position.

* Global sensor, radius ``r_g``: each target within range is detected with probability
  ``1 - miss_prob`` per reading; its position comes with isotropic Gaussian noise of
  standard deviation ``noise * distance / r_g`` (m) -- ``noise`` at the edge of the range,
  vanishing as the robot closes in (paper Sec. II-B); its type and remaining need
  (0 once neutralised) are read exactly (the paper's "state of a target").
* Local sensor, radius ``r_l``: positions of the neighbouring robots, exact, with their
  identities (the paper breaks grid ties "by identity").
* The HALE is sensed exactly by every robot (an upward-looking sensor).
"""

from dataclasses import dataclass

import numpy as np


def pairwise_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(len(a), len(b))`` Euclidean distances, ``sqrt(dx**2 + dy**2)`` (the gaps are
    taken per coordinate: numpy is slow on a last axis of 2)."""
    dx, dy = _gaps(a, b)
    return np.sqrt(dx**2 + dy**2)


def pairwise_hypot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(len(a), len(b))`` Euclidean distances by :func:`numpy.hypot` (which rounds
    differently from :func:`pairwise_distances`)."""
    return np.hypot(*_gaps(a, b))


#: Relative margin by which squared gaps screen distances for certain: far beyond the
#: rounding error of the squares and of hypot.
SCREEN_MARGIN = 1e-9


def none_within(a: np.ndarray, b: np.ndarray, radius: float) -> bool:
    """Whether every :func:`pairwise_hypot` distance exceeds ``radius``, for certain: the
    squared gaps all exceed ``radius**2`` by ``SCREEN_MARGIN`` (a screen cheaper than the
    distances; False may be a near miss)."""
    dx, dy = _gaps(a, b)
    return not np.count_nonzero(dx * dx + dy * dy <= radius * radius * (1 + SCREEN_MARGIN))


def _gaps(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``a[i] - b[j]`` as its x and y parts, each ``(len(a), len(b))``."""
    return a[:, 0, None] - b[None, :, 0], a[:, 1, None] - b[None, :, 1]


@dataclass(frozen=True)
class TargetReadings:
    """One global-sensor reading per robot: ``seen (N, M)`` bool (live or neutralised),
    noisy ``position (N, M, 2)`` (valid where seen) and the true ``distance (N, M)``."""

    seen: np.ndarray
    position: np.ndarray
    distance: np.ndarray


def sense_targets(
    rng: np.random.Generator,
    robots: np.ndarray,
    targets: np.ndarray,
    r_global: float,
    noise: float,
    miss_prob: float,
) -> TargetReadings:
    """Read the targets from every robot (see the module docstring for the model)."""
    dist = pairwise_distances(robots, targets)
    seen = dist <= r_global
    if miss_prob > 0:
        seen &= rng.uniform(size=seen.shape) >= miss_prob
    sigma = noise * dist / r_global
    noisy = targets[None, :, :] + rng.normal(size=dist.shape + (2,)) * sigma[..., None]
    return TargetReadings(seen, noisy, dist)


def sense_neighbours(robots: np.ndarray, r_local: float) -> tuple[np.ndarray, np.ndarray]:
    """``(N, N)`` bool neighbour mask (within ``r_local``, not oneself) and the distances."""
    dist = pairwise_distances(robots, robots)
    near = dist <= r_local
    np.fill_diagonal(near, False)
    return near, dist


#: Robots sensed standing still this long are presumed failed, s (by the HALE, and by
#: every CA-DQN robot of its neighbours).
FAIL_DETECT_TIME = 5.0


class StillnessTracker:
    """Infers failed robots from sensing alone: a robot that an observer has watched
    stand still (within ``tolerance`` m) for ``patience`` s is presumed failed by that
    observer, until it is seen to move again.

    Keeps, per observer and observed robot, the position where it was last seen moving
    and when; observers see only what their sensor covers (``visible``).
    """

    def __init__(self, n_observers: int, positions: np.ndarray, patience: float, tolerance: float = 0.5):
        self.anchor = np.broadcast_to(positions, (n_observers,) + positions.shape).copy()
        self.moved_at = np.zeros((n_observers, len(positions)))
        self.patience = patience
        self.tolerance = tolerance

    def update(self, time: float, positions: np.ndarray, visible: np.ndarray) -> None:
        """Record a reading of ``positions`` by the observers where ``visible (obs, N)``."""
        gap = self.anchor - positions
        moved = visible & (gap[..., 0] ** 2 + gap[..., 1] ** 2 > self.tolerance**2)
        np.copyto(self.anchor, positions, where=moved[..., None])
        self.moved_at[moved] = time

    def presumed_failed(self, time: float) -> np.ndarray:
        """``(obs, N)`` bool: robots each observer presumes failed."""
        return time - self.moved_at >= self.patience
