"""The mission trace: what happened, sampled at every control step, and nothing else.

A :class:`Trace` is a plain record of numpy arrays (robot positions, headings and
liveness, the HALE's path, each target's remaining need) that the mission fills through
a :class:`TraceRecorder`. It is saved as one ``.npz`` (:func:`save_trace`, read back
with :func:`load_trace`, never unpickled), re-checked on its own by
:func:`containment`, and drawn by :mod:`cadqn_sb3.runtime.pictures`.

numpy only (and the package's one atomic writer, :mod:`cadqn_sb3.files`, and bounded
reader, :mod:`cadqn_sb3.safe_files`), so a trace file can be checked or drawn without
the runtime that made it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadqn_sb3.files import atomic_path
from cadqn_sb3.runtime.limits import MISSION_LIMITS
from cadqn_sb3.safe_files import UnsafeFileError, read_npz

__all__ = [
    "MAX_TRACE_BYTES",
    "MAX_TRACE_ROBOTS",
    "TRACE_KEYS",
    "Trace",
    "TraceRecorder",
    "containment",
    "load_trace",
    "save_trace",
]

#: The keys of a trace file, one per :class:`Trace` field, in field order.
TRACE_KEYS: tuple[str, ...] = (
    "t",
    "robots",
    "headings",
    "alive",
    "hale",
    "area",
    "swarm_radius",
    "targets",
    "need",
    "initial_need",
)

#: Most bytes of arrays a trace file may declare: the largest mission's trace (20,001
#: samples of 100 robots and 1,000 targets, :data:`~cadqn_sb3.runtime.limits.MISSION_LIMITS`)
#: is about 210 MB.
MAX_TRACE_BYTES = 256 << 20
#: Most robots a trace may hold (the mission's bound): the pairwise part of
#: :func:`containment` grows with N^2.
MAX_TRACE_ROBOTS = MISSION_LIMITS["n_robots"]

# Time samples per chunk in the pairwise part of ``containment``: bounds its memory to
# about CHUNK * N * (N - 1) / 2 * 3 floats whatever the mission's length.
_PAIR_CHUNK = 256


@dataclass
class Trace:
    """One mission, sampled at every control step (0.1 s), the first sample at ``t = 0``.

    ``T`` samples, ``N`` robots, ``M`` targets. Fields are checked on construction
    (shape and exact dtype; ``ValueError`` naming the field otherwise); they are not
    cast, so a trace that was built is exactly the trace that is saved.

    :param t: ``(T,) float64``, seconds, finite and strictly increasing; ``T >= 1``.
    :param robots: ``(T, N, 2) float64``, each robot's position (m).
    :param headings: ``(T, N) float64``, each robot's heading (rad, from the x axis).
    :param alive: ``(T, N) bool``, whether the robot is still in the mission.
    :param hale: ``(T, 2) float64``, the HALE's position (m).
    :param area: ``(2,) float64``, the area's width and height ``(W, H)`` (m), > 0; the
        area is ``[0, W] x [0, H]``.
    :param swarm_radius: half the side of the swarm box centred on the HALE (m), >= 0.
    :param targets: ``(M, 2) float64``, target positions (m).
    :param need: ``(T, M) int64``, visits each target still needs at each sample
        (0 = neutralised), >= 0.
    :param initial_need: ``(M,) int64``, visits each target needed at the start, >= 0;
        1 for a single-robot target (SRT), more for a multi-robot target (MRT).
    """

    t: np.ndarray
    robots: np.ndarray
    headings: np.ndarray
    alive: np.ndarray
    hale: np.ndarray
    area: np.ndarray
    swarm_radius: float
    targets: np.ndarray
    need: np.ndarray
    initial_need: np.ndarray

    def __post_init__(self) -> None:
        self.swarm_radius = _radius(self.swarm_radius)
        t = _field("t", self.t, ("T",), np.float64, {})
        sizes = {"T": t.shape[0]}
        if sizes["T"] < 1:
            raise ValueError("t: a trace needs at least one sample, got shape (0,)")
        robots = _field("robots", self.robots, ("T", "N", 2), np.float64, sizes)
        sizes["N"] = robots.shape[1]
        _field("headings", self.headings, ("T", "N"), np.float64, sizes)
        _field("alive", self.alive, ("T", "N"), np.bool_, sizes)
        _field("hale", self.hale, ("T", 2), np.float64, sizes)
        area = _field("area", self.area, (2,), np.float64, sizes)
        targets = _field("targets", self.targets, ("M", 2), np.float64, sizes)
        sizes["M"] = targets.shape[0]
        need = _field("need", self.need, ("T", "M"), np.int64, sizes)
        initial = _field("initial_need", self.initial_need, ("M",), np.int64, sizes)
        # Value checks the pictures and the containment figures rely on.
        if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
            raise ValueError(f"t: expected finite, strictly increasing seconds, got {_head(t)}")
        if not (np.all(np.isfinite(area)) and np.all(area > 0)):
            raise ValueError(f"area: expected a positive finite (W, H) in m, got {area.tolist()}")
        if need.size and need.min() < 0:
            raise ValueError(f"need: expected remaining visits >= 0, got a minimum of {need.min()}")
        if initial.size and initial.min() < 0:
            raise ValueError(f"initial_need: expected visits >= 0, got a minimum of {initial.min()}")

    @property
    def n_samples(self) -> int:
        """``T``, the number of samples."""
        return int(self.t.shape[0])

    @property
    def n_robots(self) -> int:
        """``N``, the number of robots."""
        return int(self.robots.shape[1])

    @property
    def n_targets(self) -> int:
        """``M``, the number of targets."""
        return int(self.targets.shape[0])


def _radius(value: Any) -> float:
    """``swarm_radius`` as a float: a real number (or a 0-d array, as read from a file)."""
    arr = np.asarray(value)
    if arr.shape != () or arr.dtype.kind not in "iuf":
        raise ValueError(f"swarm_radius: expected a real number (m), got {value!r}")
    radius = float(arr)
    if not (np.isfinite(radius) and radius >= 0):
        raise ValueError(f"swarm_radius: expected a finite radius >= 0 (m), got {radius}")
    return radius


def _field(name: str, value: Any, dims: tuple[str | int, ...], dtype: type, sizes: dict[str, int]) -> np.ndarray:
    """Check one array field against its symbolic shape ``dims`` (letters already in
    ``sizes`` must match; new ones are read off and returned through the array)."""
    want = "(" + ", ".join(str(d) for d in dims) + ("," if len(dims) == 1 else "") + ")"
    known = ", ".join(f"{k}={v}" for k, v in sizes.items())
    expected = f"expected shape {want}{' with ' + known if known else ''} and dtype {np.dtype(dtype).name}"
    if not isinstance(value, np.ndarray):
        raise ValueError(f"{name}: {expected}, got a {type(value).__name__} (not a numpy array)")
    if value.dtype != dtype:
        raise ValueError(f"{name}: {expected}, got dtype {value.dtype}")
    ok = value.ndim == len(dims) and all(
        (value.shape[k] == d) if isinstance(d, int) else (d not in sizes or value.shape[k] == sizes[d])
        for k, d in enumerate(dims)
    )
    if not ok:
        raise ValueError(f"{name}: {expected}, got shape {value.shape}")
    return value


def _head(a: np.ndarray, n: int = 5) -> str:
    return str(a[:n].tolist()) + (" ..." if a.size > n else "")


class TraceRecorder:
    """Collects a :class:`Trace` one control step at a time.

    ``record`` copies its arrays into lists (cheap: no stacking, no validation beyond
    shapes); ``trace`` stacks them. Recording may go on after ``trace`` was called.

    :param area: ``(W, H)`` of the area (m).
    :param swarm_radius: half the side of the swarm box (m).
    :param targets: ``(M, 2)`` target positions (m).
    :param initial_need: ``(M,)`` visits each target needs at the start.
    """

    def __init__(self, area: Any, swarm_radius: float, targets: Any, initial_need: Any) -> None:
        self.area = np.array(area, dtype=np.float64)
        self.swarm_radius = _radius(swarm_radius)
        self.targets = np.array(targets, dtype=np.float64).reshape(-1, 2)
        self.initial_need = np.array(initial_need, dtype=np.int64)
        if self.area.shape != (2,):
            raise ValueError(f"area: expected (W, H), got shape {self.area.shape}")
        if self.initial_need.shape != (len(self.targets),):
            raise ValueError(
                f"initial_need: expected shape ({len(self.targets)},), one per target, got {self.initial_need.shape}"
            )
        self._t: list[float] = []
        self._robots: list[np.ndarray] = []
        self._headings: list[np.ndarray] = []
        self._alive: list[np.ndarray] = []
        self._hale: list[np.ndarray] = []
        self._need: list[np.ndarray] = []

    def __len__(self) -> int:
        """The number of samples recorded so far."""
        return len(self._t)

    def record(self, t: float, robots: Any, headings: Any, alive: Any, hale: Any, need: Any) -> None:
        """Append one sample (copies of the arrays given, so the caller may reuse them).

        :param t: the time (s).
        :param robots: ``(N, 2)`` positions (m); ``N`` is fixed by the first sample.
        :param headings: ``(N,)`` headings (rad).
        :param alive: ``(N,)`` liveness.
        :param hale: ``(2,)`` the HALE's position (m).
        :param need: ``(M,)`` remaining visits per target.
        """
        robots = np.array(robots, dtype=np.float64)
        n = self._robots[0].shape[0] if self._robots else (robots.shape[0] if robots.ndim == 2 else -1)
        sample = {
            "robots": (robots, (n, 2)),
            "headings": (np.array(headings, dtype=np.float64), (n,)),
            "alive": (np.array(alive, dtype=np.bool_), (n,)),
            "hale": (np.array(hale, dtype=np.float64), (2,)),
            "need": (np.array(need, dtype=np.int64), (len(self.targets),)),
        }
        for name, (arr, shape) in sample.items():
            if arr.shape != shape:
                raise ValueError(f"record {name}: expected shape {shape} at sample {len(self)}, got {arr.shape}")
        self._t.append(float(t))
        self._robots.append(sample["robots"][0])
        self._headings.append(sample["headings"][0])
        self._alive.append(sample["alive"][0])
        self._hale.append(sample["hale"][0])
        self._need.append(sample["need"][0])

    def trace(self) -> Trace:
        """The samples so far as a :class:`Trace` (``ValueError`` if there are none)."""
        if not self._t:
            raise ValueError("trace: no sample recorded yet (call record() at least once)")
        return Trace(
            t=np.array(self._t, dtype=np.float64),
            robots=np.stack(self._robots),
            headings=np.stack(self._headings),
            alive=np.stack(self._alive),
            hale=np.stack(self._hale),
            area=self.area.copy(),
            swarm_radius=self.swarm_radius,
            targets=self.targets.copy(),
            need=np.stack(self._need),
            initial_need=self.initial_need.copy(),
        )


def save_trace(trace: Trace, path: str | Path) -> Path:
    """Write ``trace`` to ``path`` as a compressed ``.npz`` with exactly the keys
    :data:`TRACE_KEYS` (written atomically; the name is used as given, no ``.npz`` is
    appended). Returns ``path``."""
    path = Path(path)
    arrays = {key: getattr(trace, key) for key in TRACE_KEYS}
    arrays["swarm_radius"] = np.array(trace.swarm_radius, dtype=np.float64)
    with atomic_path(path) as tmp:
        # An open file, so numpy does not append ".npz" to the temporary name.
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
    return path


def load_trace(path: str | Path) -> Trace:
    """Read a trace written by :func:`save_trace`. Nothing is unpickled and nothing
    unbounded is read (:func:`~cadqn_sb3.safe_files.read_npz`: a regular file, at most
    ``MAX_TRACE_BYTES`` of arrays as the archive declares them, checked before
    reading); ``ValueError`` naming the problem if the file is not a trace: not an
    ``.npz``, missing or extra keys, an object array, a wrong shape or dtype, more than
    ``MAX_TRACE_ROBOTS`` robots, a non-finite position or heading."""
    path = Path(path)
    if not os.path.lexists(path):
        raise FileNotFoundError(f"{path}: no such trace file")
    try:
        fields = read_npz(path, MAX_TRACE_BYTES)
    except UnsafeFileError as e:
        raise ValueError(f"not a trace file: {e}") from None
    keys = set(fields)
    missing = [k for k in TRACE_KEYS if k not in keys]
    extra = sorted(keys - set(TRACE_KEYS))
    if missing or extra:
        parts = ([f"missing keys {missing}"] if missing else []) + ([f"extra keys {extra}"] if extra else [])
        raise ValueError(f"{path}: not a trace file: {' and '.join(parts)}; expected exactly {list(TRACE_KEYS)}")
    try:
        trace = Trace(**fields)
        _check_values(trace)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return trace


def _check_values(trace: Trace) -> None:
    """Refuse (``ValueError``) a trace with more robots than ``MAX_TRACE_ROBOTS`` or
    a non-finite position or heading: what the containment figures cannot check."""
    if trace.n_robots > MAX_TRACE_ROBOTS:
        raise ValueError(
            f"robots: a trace holds at most {MAX_TRACE_ROBOTS} robots (the mission's bound), got {trace.n_robots}"
        )
    for name in ("robots", "headings", "hale", "targets"):
        if not np.all(np.isfinite(getattr(trace, name))):
            raise ValueError(f"{name}: expected finite values, got NaN or infinite ones")


def containment(trace: Trace, safety_distance: float = 2.0, box_tolerance: float = 1.0) -> dict[str, float | int]:
    """Re-check, from the trace alone, that the swarm stayed in its box and its area and
    that robots kept apart. Only robots alive at a sample count at that sample.

    :param trace: the mission.
    :param safety_distance: pairs closer than this (m) are close.
    :param box_tolerance: a robot-sample violates the box when its Chebyshev distance to
        the HALE exceeds ``swarm_radius + box_tolerance`` (m).
    :return: a dict of plain numbers:

        - ``max_box_excess_m``: max of (Chebyshev distance robot-HALE) - swarm_radius;
          negative if the swarm always stayed strictly inside; ``-inf`` if no robot was
          ever alive.
        - ``box_violations``: robot-samples beyond ``swarm_radius + box_tolerance``.
        - ``max_area_excess_m``: the largest Euclidean distance from an alive robot to
          the area ``[0, W] x [0, H]`` (0 if always inside).
        - ``area_violations``: robot-samples outside the area by more than 1e-9 m.
        - ``min_separation_m``: the closest two alive robots ever were (``inf`` with
          fewer than two).
        - ``close_pairs``: pair approaches: a pair counts once each time it goes from
          ``>= safety_distance`` (or not both alive) to ``< safety_distance``; a pair
          already close at the first sample counts once.
    """
    if not isinstance(trace, Trace):
        raise ValueError(f"containment: expected a Trace, got a {type(trace).__name__}")
    for name, value in (("safety_distance", safety_distance), ("box_tolerance", box_tolerance)):
        if not (isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value) and value >= 0):
            raise ValueError(f"containment: {name} must be a finite distance >= 0 m, got {value!r}")
    try:
        _check_values(trace)
    except ValueError as e:
        raise ValueError(f"containment: {e}") from None
    robots, alive = trace.robots, trace.alive
    n_samples, n = alive.shape

    # The box: Chebyshev distance to the HALE, against the box's half side.
    cheb = np.abs(robots - trace.hale[:, None, :]).max(axis=2)
    excess = cheb[alive] - trace.swarm_radius
    max_box_excess = float(excess.max()) if excess.size else -np.inf
    box_violations = int(np.count_nonzero(excess > box_tolerance))

    # The area: distance to the rectangle, 0 inside.
    outside = np.maximum(np.maximum(-robots, robots - trace.area), 0.0)
    area_excess = np.hypot(outside[..., 0], outside[..., 1])[alive]
    max_area_excess = float(area_excess.max()) if area_excess.size else 0.0
    area_violations = int(np.count_nonzero(area_excess > 1e-9))

    # Pairs, in chunks of time so memory stays bounded for long missions.
    first, second = np.triu_indices(n, k=1)
    min_sep = np.inf
    approaches = 0
    was_close = np.zeros(len(first), dtype=bool)
    for start in range(0, n_samples, _PAIR_CHUNK):
        stop = min(start + _PAIR_CHUNK, n_samples)
        pos = robots[start:stop]
        gap = pos[:, first] - pos[:, second]
        dist = np.hypot(gap[..., 0], gap[..., 1])
        both = alive[start:stop, first] & alive[start:stop, second]
        if both.any():
            min_sep = min(min_sep, float(dist[both].min()))
        close = both & (dist < safety_distance)
        before = np.concatenate([was_close[None], close[:-1]])
        approaches += int(np.count_nonzero(close & ~before))
        was_close = close[-1]

    return {
        "max_box_excess_m": max_box_excess,
        "box_violations": box_violations,
        "max_area_excess_m": max_area_excess,
        "area_violations": area_violations,
        "min_separation_m": min_sep,
        "close_pairs": approaches,
    }
