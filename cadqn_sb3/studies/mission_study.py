"""Monte Carlo studies over whole missions: a base :class:`MissionConfig` and the axes
to sweep (e.g. swarm size x planner). One row per mission: the key columns, every
:class:`MissionConfig` field, and every result field of ``MissionResult.summary()``.

The *mission time* the figures and summaries report is the simulated time of a mission:
its completion time if every target was neutralised, else the time limit (a censored
time, as the paper's "average simulation time"); the share of missions completed is
reported beside it, and the mean completion time of the completed missions separately.
"""

import itertools
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from cadqn_sb3.planners import USES_POLICIES, make_planner
from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.mission import run_mission
from cadqn_sb3.studies.figures import mission_figure
from cadqn_sb3.studies.study import setting_label


def sample_std(values: np.ndarray) -> float:
    """The sample standard deviation (``ddof=1``) of ``values``; NaN for a single value,
    which has none (written ``nan`` in the summary, drawn without an error bar)."""
    return float(values.std(ddof=1)) if values.size > 1 else float("nan")


#: Summary fields that are not results (they are the mission's settings).
_SKIP = {"config", "seed"}


@dataclass(frozen=True)
class MissionStudy:
    """A sweep of missions: ``base`` config, ``axes`` (field -> values; the first is the
    figure's x axis, a second one its series), the paper's setting and result.

    :param x_scale: factor from the first axis' value to the figure's x (100 for a share in %).
    :param x_label: the figure's x axis label.
    """

    name: str
    title: str
    paper: str
    base: MissionConfig
    axes_values: dict[str, tuple]
    default_runs: int
    x_label: str
    x_scale: float = 1.0

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(self.axes_values)

    def settings(self) -> list[dict[str, Any]]:
        """Every combination of the axis values, first axis slowest."""
        names = list(self.axes_values)
        return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*self.axes_values.values())]

    def config(self, setting: dict[str, Any]) -> MissionConfig:
        """The mission config of a setting."""
        return replace(self.base, **setting)

    def describe(self, setting: dict[str, Any]) -> str:
        """The full mission config of the setting."""
        return repr(self.config(setting))

    def run(self, setting: dict[str, Any], seed: int, resources: Any) -> dict[str, Any]:
        """One mission; ``resources`` is the :class:`PolicyPair` (for the planners that use it)."""
        cfg = self.config(setting)
        result = run_mission(
            cfg, make_planner(cfg.planner, resources if cfg.planner in USES_POLICIES else None), seed
        ).summary()
        row = dict(result["config"])
        row.update({k: v for k, v in result.items() if k not in _SKIP})
        return row

    def summarise(self, settings: list[dict[str, Any]], rows: list[dict[str, str]]) -> list[dict[str, Any]]:
        """Per setting: runs, % completed, mission time mean/std (s, failures at the time
        limit), completion time of the completed missions mean/std, messages, collisions,
        safety interventions and distance. The std is the sample std (:func:`sample_std`:
        NaN from one value)."""
        out = []
        for setting in settings:
            mine = [r for r in rows if r["setting"] == setting_label(setting)]
            if not mine:
                continue
            done = np.array([r["success"] == "True" for r in mine])
            times = np.array([float(r["simulated_time_s"]) for r in mine])
            completed = times[done]
            out.append(
                {
                    **setting,
                    "runs": len(mine),
                    "completed_pct": 100.0 * float(done.mean()),
                    "time_mean_s": float(times.mean()),
                    "time_std_s": sample_std(times),
                    "completion_mean_s": float(completed.mean()) if completed.size else None,
                    "completion_std_s": sample_std(completed) if completed.size else None,
                    "messages_mean": float(np.mean([float(r["messages"]) for r in mine])),
                    "collisions_total": int(sum(int(r["collisions"]) for r in mine)),
                    "interventions_mean": float(np.mean([float(r["safety_interventions"]) for r in mine])),
                    "distance_mean_m": float(np.mean([float(r["total_distance_m"]) for r in mine])),
                    "time_limit_s": float(json.loads(mine[0]["time_limit"])),
                }
            )
        return out

    def plot(self, summary: list[dict[str, Any]], path: Path) -> Path:
        """Mean +- std mission time and % completed against the first axis."""
        x_axis, *series = self.axes
        return mission_figure(summary, path, self.title, x_axis, series[0] if series else None, self.x_label, self.x_scale)
