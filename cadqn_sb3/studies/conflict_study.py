"""The paper's collision-avoidance study: random conflict cases on the 2x2 board, every
robot acting with the exported conflict policy, scored by
:func:`cadqn_sb3.training.evaluation.evaluate_conflict` (the paper: 99.43 % of 10,000
cases collision-free).

A *run* here is a batch of ``CASES_PER_RUN`` cases (its own seed), so the default 20
runs give the paper's 10,000 cases per setting, spread over the workers and resumable
like the mission studies. The evaluation module comes with the training package, so this
study (alone among them) imports Gymnasium, SB3 and torch, though it plays the exported
numpy policy.
"""

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadqn_sb3.studies.figures import conflict_figure
from cadqn_sb3.studies.study import setting_label

CASES_PER_RUN = 500
PAPER_COLLISION_FREE_PCT = 99.43


@dataclass(frozen=True)
class ConflictStudy:
    """Collision-free share of random conflict cases, per conflict policy and robot count.

    :param policies: conflict policies to score (shipped names or exported paths).
    :param robot_counts: robots on the board (2, 3, 4).
    """

    policies: tuple[str, ...] = ("paper", "extended")
    robot_counts: tuple[int, ...] = (2, 3, 4)
    name: str = "conflict_collisions"
    title: str = "Conflict policy: collision-free share of random conflict cases"
    paper: str = "10,000 random conflict cases: 99.43 % collision-free"
    default_runs: int = 10_000 // CASES_PER_RUN
    axes: tuple[str, ...] = ("policy", "n_robots")

    def settings(self) -> list[dict[str, Any]]:
        """Every (policy, robot count)."""
        return [{"policy": p, "n_robots": n} for p in self.policies for n in self.robot_counts]

    def describe(self, setting: dict[str, Any]) -> str:
        """The policy, the robot count and the batch size."""
        return f"{setting_label(setting)},cases={CASES_PER_RUN}"

    def run(self, setting: dict[str, Any], seed: int, resources: Any) -> dict[str, Any]:
        """Score ``CASES_PER_RUN`` cases; ``resources`` maps policy name -> loaded policy."""
        from cadqn_sb3.training.evaluation import evaluate_conflict

        score = asdict(evaluate_conflict(resources[setting["policy"]].act, setting["n_robots"], CASES_PER_RUN, seed))
        return {**setting, **{k: v for k, v in score.items() if k != "n_robots"}}

    def summarise(self, settings: list[dict[str, Any]], rows: list[dict[str, str]]) -> list[dict[str, Any]]:
        """Per setting, pooled over its runs: cases, % collision-free, % solved, mean return
        and mean gap to the exact optimum."""
        out = []
        for setting in settings:
            mine = [r for r in rows if r["setting"] == setting_label(setting)]
            if not mine:
                continue
            cases = np.array([int(r["episodes"]) for r in mine])

            def pooled(key: str, cases=cases, mine=mine) -> float:
                return float(np.dot(cases, [float(r[key]) for r in mine]) / cases.sum())

            out.append(
                {
                    **setting,
                    "runs": len(mine),
                    "cases": int(cases.sum()),
                    "collision_free_pct": 100.0 * pooled("collision_free"),
                    "solved_pct": 100.0 * pooled("solved"),
                    "mean_return": pooled("mean_return"),
                    "mean_gap": pooled("mean_gap"),
                }
            )
        return out

    def plot(self, summary: list[dict[str, Any]], path: Path) -> Path:
        """Bars of the collision-free share against the paper's 99.43 %."""
        return conflict_figure(summary, path, PAPER_COLLISION_FREE_PCT)
