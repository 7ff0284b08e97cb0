"""The configuration study: missions at random valid configurations, CA-DQN with its
safety layer on and off and the coalition baseline (layer on and off) on the same
configurations and worlds.

Configuration ``i`` is drawn by :func:`random_config` from its own generator,
``numpy.random.default_rng((CONFIG_SEED, i))``, over what ``cadqn mission`` accepts:
areas 60-325 m a side, 2-20 robots, 1-30 targets, MRT share 0-1 with need 2-3, box half
side 10-25 m, grid 5-9 nodes a side, r_g 12-30 m, r_l 8-15 m, uniform or clustered
targets, either search rule, decision period 0.5 or 1 s, search pace 5-12 m/s. Its time
limit is three passes of the coverage sweep at the search pace, plus 20 s a target, plus
120 s (at most the mission's step limit). A draw the runtime refuses (a setting that
cannot work, e.g. an MRT needing more robots than the swarm has) is a row marked
``refused``: the study counts refusals and reports them.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime.config import SEARCH_RULES, MissionConfig
from cadqn_sb3.runtime.limits import MISSION_LIMITS
from cadqn_sb3.runtime.mission import mission_sweep, run_mission
from cadqn_sb3.studies.study import setting_label

#: The generator seed of the configurations (configuration ``i`` draws from ``(CONFIG_SEED, i)``).
CONFIG_SEED = 20261222
#: The planners compared: name -> (planner, safety layer).
VARIANTS = {
    "cadqn-on": ("cadqn", True),
    "cadqn-off": ("cadqn", False),
    "coalition-on": ("coalition", True),
    "coalition-off": ("coalition", False),
}


def _share_done(rows: list[dict[str, str]]) -> float | None:
    """The share of ``rows`` that completed, %."""
    return 100.0 * sum(r["success"] == "True" for r in rows) / len(rows) if rows else None


def random_config(index: int) -> dict[str, Any]:
    """The ``MissionConfig`` keywords of configuration ``index`` (time limit included);
    they may still be refused by ``MissionConfig``."""
    rng = np.random.default_rng((CONFIG_SEED, index))
    values = {
        "area": (round(float(rng.uniform(60, 325)), 1), round(float(rng.uniform(60, 325)), 1)),
        "n_robots": int(rng.integers(2, 21)),
        "n_targets": int(rng.integers(1, 31)),
        "mrt_share": round(float(rng.uniform(0, 1)), 3),
        "mrt_need": int(rng.integers(2, 4)),
        "swarm_radius": round(float(rng.uniform(10, 25)), 2),
        "grid_size": int(rng.integers(5, 10)),
        "r_global": round(float(rng.uniform(12, 30)), 2),
        "r_local": round(float(rng.uniform(8, 15)), 2),
        "layout": str(rng.choice(["uniform", "clustered"])),
        "search": str(rng.choice(["coverage", "spread"])),
        "decision_period": float(rng.choice([0.5, 1.0])),
        "search_speed": round(float(rng.uniform(5, 12)), 2),
    }
    probe = MissionConfig(**{**values, "n_robots": max(values["n_robots"], values["mrt_need"])})
    one_pass = len(mission_sweep(probe)) / 2.0  # the sweep holds two passes, 1 m a point
    limit = 3 * one_pass / probe.search_speed + 20 * values["n_targets"] + 120
    values["time_limit"] = round(min(limit, MISSION_LIMITS["steps"] * probe.dt), 1)
    return values


@dataclass(frozen=True)
class ConfigSweep:
    """Completion, time and close approaches over random valid configurations.

    :param n_configs: configurations drawn (refused ones included).
    """

    n_configs: int = 200
    name: str = "config_sweep"
    title: str = "Random valid configurations: CA-DQN (layer on/off) vs the coalition"
    paper: str = "not in the paper: every accepted configuration should complete"
    default_runs: int = 1
    axes: tuple[str, ...] = ("config", "variant")

    def settings(self) -> list[dict[str, Any]]:
        """Every (configuration, planner variant)."""
        return [{"config": i, "variant": v} for i in range(self.n_configs) for v in VARIANTS]

    def describe(self, setting: dict[str, Any]) -> str:
        """The configuration's keywords and the variant."""
        return f"{setting_label(setting)},{json.dumps(random_config(setting['config']), sort_keys=True)}"

    def run(self, setting: dict[str, Any], seed: int, resources: Any) -> dict[str, Any]:
        """One mission of the configuration with the variant's planner; ``resources``: the policies."""
        planner, safety = VARIANTS[setting["variant"]]
        values = random_config(setting["config"])
        row = {
            **setting,
            "configuration": json.dumps(values, sort_keys=True),
            "n_robots": values["n_robots"],
            "search": values["search"],
        }
        try:
            cfg = MissionConfig(**values, planner=planner, safety=safety)
        except ValueError as err:
            return {
                **row,
                "refused": str(err),
                "success": None,
                "completion_time_s": None,
                "close_pairs": None,
                "targets_neutralised": None,
                "n_targets": values["n_targets"],
                "time_limit_s": values["time_limit"],
            }
        result = run_mission(cfg, make_planner(planner, resources if planner == "cadqn" else None), seed)
        summary = result.summary()
        return {
            **row,
            "refused": "",
            "success": result.success,
            "completion_time_s": result.completion_time,
            "close_pairs": result.collisions,
            "targets_neutralised": summary["targets_neutralised"],
            "n_targets": cfg.n_targets,
            "time_limit_s": cfg.time_limit,
        }

    def summarise(self, settings: list[dict[str, Any]], rows: list[dict[str, str]]) -> list[dict[str, Any]]:
        """Per variant: configurations run, refused, % completed of the accepted ones (all,
        and by search rule), the time ratio to the coalition (layer on) where both
        completed (median, max, share above 3x), and close pairs per mission."""
        by = {(int(r["config"]), r["variant"]): r for r in rows}
        configs = sorted({int(r["config"]) for r in rows})
        out = []
        for variant in VARIANTS:
            mine = [by[(i, variant)] for i in configs if (i, variant) in by]
            accepted = [r for r in mine if not r["refused"]]
            done = [r for r in accepted if r["success"] == "True"]
            ratios = []
            for r in done:
                base = by.get((int(r["config"]), "coalition-on"))
                if base is not None and base["success"] == "True":
                    ratios.append(float(r["completion_time_s"]) / float(base["completion_time_s"]))
            out.append(
                {
                    "variant": variant,
                    "configs": len(mine),
                    "refused": len(mine) - len(accepted),
                    "completed_pct": 100.0 * len(done) / len(accepted) if accepted else None,
                    **{
                        f"completed_pct_{rule}": _share_done([r for r in accepted if r["search"] == rule])
                        for rule in SEARCH_RULES
                    },
                    "time_ratio_median": float(np.median(ratios)) if ratios else None,
                    "time_ratio_max": max(ratios) if ratios else None,
                    "ratio_above_3x": sum(x > 3 for x in ratios),
                    "close_pairs_mean": float(np.mean([float(r["close_pairs"]) for r in accepted])) if accepted else None,
                }
            )
        return out

    def plot(self, summary: list[dict[str, Any]], path: Path) -> Path:
        """Two panels: % completed and the median time ratio to the coalition, per variant."""
        from cadqn_sb3.studies.figures import _pyplot

        plt = _pyplot()
        fig, (ax_c, ax_r) = plt.subplots(1, 2, figsize=(10, 4))
        names = [row["variant"] for row in summary]
        ax_c.bar(names, [row["completed_pct"] or 0.0 for row in summary], color="tab:blue")
        ax_c.axhline(99.0, color="k", ls="--", lw=1, label="target 99 %")
        ax_c.set_ylabel("accepted configurations completed, %")
        ax_c.set_ylim(0, 105)
        ax_c.legend(loc="lower right")
        ratios = [row["time_ratio_median"] if row["time_ratio_median"] is not None else math.nan for row in summary]
        ax_r.bar(names, ratios, color="tab:orange")
        ax_r.axhline(1.5, color="k", ls="--", lw=1, label="target 1.5x")
        ax_r.set_ylabel("completion time / coalition's (median)")
        ax_r.legend(loc="upper right")
        for ax in (ax_c, ax_r):
            ax.tick_params(axis="x", rotation=20)
        fig.suptitle(f"{self.title} ({summary[0]['configs'] if summary else 0} configurations)")
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        return path
