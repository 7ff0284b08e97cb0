"""What one mission produced: :class:`MissionResult` and its JSON-ready summary."""

import math
from dataclasses import dataclass, field, fields

import numpy as np

from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.trace import Trace


@dataclass
class MissionResult:
    """What one mission produced.

    ``completion_time`` (s) is None unless ``success`` (every target neutralised within the
    time limit); ``neutralised_at`` holds each target's time (NaN if never); ``visits`` the
    counted visits ``(time, target, robot)`` in order; ``collisions`` counts pairs of operational
    robots coming closer than the safety distance (each approach once; with the safety layer
    off too), ``min_separation`` the closest any pair came (m); ``deflections``,
    ``slowdowns`` and ``interventions`` the robot-steps the safety layer turned, slowed,
    and changed either way (:mod:`~cadqn_sb3.runtime.safety`), ``robot_steps`` the operational robot-steps
    (the share's denominator); ``containment`` the trace's box and area check
    (:func:`~cadqn_sb3.runtime.trace.containment`); ``diagnostics`` the planner's own
    figures (CA-DQN: state agreement); ``distance`` each robot's path length (m);
    ``trace`` every control step.
    """

    config: MissionConfig
    seed: int
    success: bool
    completion_time: float | None
    time: float
    neutralised_at: np.ndarray
    visits: list[tuple[float, int, int]]
    collisions: int
    min_separation: float
    deflections: int
    slowdowns: int
    interventions: int
    robot_steps: int
    distance: np.ndarray
    decisions: int
    messages: int
    containment: dict
    diagnostics: dict
    trace: Trace
    failed: list[int] = field(default_factory=list)
    handover_holds: int = 0

    @property
    def intervention_share(self) -> float:
        """Share of operational robot-steps the safety layer changed."""
        return self.interventions / self.robot_steps if self.robot_steps else 0.0

    @property
    def handover_share(self) -> float:
        """Share of operational robot-steps in which a move waited for its node."""
        return self.handover_holds / self.robot_steps if self.robot_steps else 0.0

    def summary(self) -> dict:
        """JSON-ready summary (no trace)."""
        return {
            "seed": self.seed,
            "success": self.success,
            "completion_time_s": self.completion_time,
            "simulated_time_s": round(self.time, 6),
            "targets_neutralised": int(np.isfinite(self.neutralised_at).sum()),
            "n_targets": len(self.neutralised_at),
            "neutralised_at_s": [None if not np.isfinite(t) else round(float(t), 6) for t in self.neutralised_at],
            "visits": [{"time_s": round(t, 6), "target": j, "robot": i} for t, j, i in self.visits],
            "safety_layer": bool(self.config.safety),
            "collisions": self.collisions,
            "min_separation_m": round(self.min_separation, 6) if math.isfinite(self.min_separation) else None,
            "safety_distance_m": self.config.safety_distance,
            "safety_interventions": self.interventions,
            "safety_deflections": self.deflections,
            "safety_slowdowns": self.slowdowns,
            "safety_intervention_share": round(self.intervention_share, 6),
            "handover": bool(self.config.handover),
            "handover_holds": self.handover_holds,
            "handover_hold_share": round(self.handover_share, 6),
            **{k: _jsonable(v) for k, v in self.containment.items()},
            "diagnostics": self.diagnostics,
            "distance_m": [round(float(d), 6) for d in self.distance],
            "total_distance_m": round(float(self.distance.sum()), 6),
            "decisions": self.decisions,
            "messages": self.messages,
            "failed_robots": self.failed,
            "config": {f.name: _jsonable(getattr(self.config, f.name)) for f in fields(self.config)},
        }


def _jsonable(v):
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return round(float(v), 6) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v
