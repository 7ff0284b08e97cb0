"""Upper bounds on a mission's sizes, and the checks that need several settings at once.

Pure functions of the configuration (no simulation), called from
``MissionConfig.__post_init__``, so that no setting can exhaust memory, make start-up
hang or start robots outside the area. Every message starts with the field's name (the
command line swaps in the option's). The bounds and why they were chosen are in
``docs/decisions.md`` ("Bounded sizes").
"""

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cadqn_sb3.runtime.config import MissionConfig

#: Upper bounds, each far above the paper's settings (15 robots, 15 targets,
#: 200 x 200 m, a 5 x 5 grid, 1200 s at dt = 0.1 s).
MISSION_LIMITS = {
    #: robots; the per-step cost grows with n^2 (a 100-robot mission runs at ~3x real time)
    "n_robots": 100,
    #: targets
    "n_targets": 1000,
    #: resource types
    "n_resource_types": 16,
    #: context grid nodes per side
    "grid_size": 25,
    #: each side of the area, m
    "area": 5000.0,
    #: control steps in a mission (time_limit / dt): bounds run time and the trajectory
    "steps": 20_000,
    #: points of the coverage sweep, about 2 W H / lane spacing at 1 m apart (32 MB)
    "sweep_points": 2_000_000,
    #: every length setting (:data:`LENGTHS`), m: twice the largest area's side
    "length": 10_000.0,
    #: every speed setting (:data:`SPEEDS`), m/s (the paper's robots: 15)
    "speed": 100.0,
}
#: The settings that are lengths (m) and speeds (m/s), bounded by ``MISSION_LIMITS``.
LENGTHS = (
    "cluster_radius",
    "r_global",
    "r_local",
    "swarm_radius",
    "grid_spacing",
    "sweep_spacing",
    "capture_radius",
    "safety_distance",
    "noise",
    "start_size",
    "comm_range",
)
SPEEDS = ("v_max", "search_speed")
#: Start positions are drawn by dart throwing (``world.start_positions``); a robot's
#: dart misses with probability at most ``(placed robots) pi s^2 / side^2`` (s: the start
#: separation). Keeping that at most this much at 1/1.1 of the area's side (the square
#: grows by 10 % after 200 misses in a row) makes a start outside the area a
#: 0.8^200 = 4e-20 event, and placement fast.
START_MISS_BOUND = 0.8


def max_start_robots(side: float, separation: float) -> int:
    """Most robots that :func:`~cadqn_sb3.runtime.world.start_positions` places
    ``separation`` apart inside a square of ``side`` (see :data:`START_MISS_BOUND`)."""
    return 1 + int(START_MISS_BOUND * (side / 1.1) ** 2 / (math.pi * separation**2))


def check_magnitudes(cfg: "MissionConfig") -> None:
    """Raise ``ValueError`` (starting with the field's name) for a length or speed above
    its bound or a decision period longer than the mission, so that nothing derived from
    them (counts of steps, nodes or sweep points) can overflow. Called before the checks
    that combine settings."""
    for names, unit, bound in ((LENGTHS, "m", MISSION_LIMITS["length"]), (SPEEDS, "m/s", MISSION_LIMITS["speed"])):
        for name in names:
            value = getattr(cfg, name)
            if value is not None and value > bound:
                raise ValueError(f"{name} must be at most {bound:g} {unit}, got {value:g}")
    if cfg.decision_period > cfg.time_limit:
        raise ValueError(f"decision_period must be at most the time limit ({cfg.time_limit:g} s), got {cfg.decision_period:g}")


def check_limits(cfg: "MissionConfig") -> None:
    """Raise ``ValueError`` (starting with the field's name) if a ``MissionConfig``
    exceeds :data:`MISSION_LIMITS` or its settings cannot work together."""
    for name in ("n_robots", "n_targets", "n_resource_types", "grid_size"):
        if getattr(cfg, name) > MISSION_LIMITS[name]:
            raise ValueError(f"{name} must be at most {MISSION_LIMITS[name]}, got {getattr(cfg, name)}")
    if cfg.n_clusters is not None and cfg.n_clusters > MISSION_LIMITS["n_targets"]:
        raise ValueError(f"n_clusters must be at most {MISSION_LIMITS['n_targets']}, got {cfg.n_clusters}")
    if max(cfg.area) > MISSION_LIMITS["area"]:
        raise ValueError(f"area must be at most {MISSION_LIMITS['area']:g} m a side, got {cfg.area[0]:g} x {cfg.area[1]:g}")
    steps = cfg.time_limit / cfg.dt
    if steps > MISSION_LIMITS["steps"]:
        raise ValueError(
            f"time_limit must be at most {MISSION_LIMITS['steps']} control steps of {cfg.dt:g} s "
            f"({MISSION_LIMITS['steps'] * cfg.dt:g} s), got {cfg.time_limit:g} s"
        )
    w, h = cfg.area
    points = 2 * (math.ceil(h / cfg.lanes) + 1) * (w + cfg.lanes)
    if points > MISSION_LIMITS["sweep_points"]:
        raise ValueError(
            f"sweep_spacing: lanes {cfg.lanes:g} m apart over a {w:g} x {h:g} m area make a sweep of about "
            f"{points:.3g} points, more than {MISSION_LIMITS['sweep_points']:g}; use wider lanes or a smaller area"
        )
    if cfg.n_clusters is not None and cfg.layout != "clustered":
        raise ValueError(f"n_clusters is used only with layout 'clustered', got layout {cfg.layout!r}")
    if min(cfg.area) < cfg.spacing:
        raise ValueError(
            f"area must be at least the grid spacing ({cfg.spacing:g} m) a side, so the context grid has nodes "
            f"in it, got {w:g} x {h:g}"
        )
    separation = cfg.guard + 1.0
    fit = max_start_robots(min(cfg.area), separation)
    if cfg.n_robots > fit:
        raise ValueError(
            f"n_robots: {cfg.n_robots} robots {separation:g} m apart do not fit in a {w:g} x {h:g} m area "
            f"(at most {fit}); use a larger area or fewer robots"
        )
    seen: dict[int, float] = {}
    for robot, time in cfg.fail:
        if robot in seen:
            raise ValueError(
                f"fail: robot {robot} is failed twice (at {seen[robot]:g} s and {time:g} s); give each robot once"
            )
        seen[robot] = time
