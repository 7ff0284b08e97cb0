"""What agreeing on the board mates' goals is worth: CA-DQN with the goals each robot
infers for its mates (what a robot can know) beside an oracle in which every conflict
state reads the mates' own goals (``CadqnPlanner(mate_goals="oracle")``: a diagnostic,
no robot can read its mates' minds), safety layer off, comparison setting (90 x 90 m,
15 targets, r_g 20 m, 30 x 30 m box, 300 s), shipped policies.

If the oracle's close pairs are no fewer than the inferred goals' ones, the goal signs'
disagreement is not what brings robots closer than the safety distance, and a conflict
game retrained on the runtime's information model (uncertain mate goals) cannot buy
more than the oracle does (docs/benchmarks.md, "What the mates' goals are worth").

    python benchmarks/goal_oracle.py --seeds 20 --robots 3 6 15
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one thread a worker, before numpy loads its BLAS

from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402
from mission_rows import row_options, run_rows  # noqa: E402

from cadqn_sb3.runtime import CadqnPlanner, MissionConfig, run_mission  # noqa: E402
from cadqn_sb3.runtime.cadqn_planner import MATE_GOALS  # noqa: E402
from cadqn_sb3.runtime.policies import load_policy_pair  # noqa: E402

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0, safety=False)


def one(args: tuple[str, int, int]) -> dict:
    """One mission: ``(mate_goals, robots, seed)`` -> its figures."""
    mate_goals, n, seed = args
    result = run_mission(replace(BASE, n_robots=n), CadqnPlanner(load_policy_pair(), mate_goals=mate_goals), seed)
    d = result.diagnostics
    return {
        "success": result.success,
        "time": result.time,
        "close": result.collisions,
        "signs": d["state_agreement_signs"],
        "boards": d["state_agreement_boards"],
    }


def share(rows: list[dict], key: str) -> float:
    """The mean of an agreement share over the missions that had board pairs, %."""
    return 100 * float(np.nanmean([np.nan if r[key] is None else r[key] for r in rows]))


def main() -> int:
    args = row_options(__doc__.splitlines()[0])
    rows = [(mode, n) for n in args.robots for mode in MATE_GOALS]
    print(
        "mate goals | robots | missions | complete % | mean time s | close pairs / mission | goal signs agree % | same board %"
    )
    for (mode, n), rs in zip(rows, run_rows(one, rows, args.seeds, args.workers), strict=True):
        print(
            f"{mode} | {n} | {len(rs)} | {100 * np.mean([r['success'] for r in rs]):.0f} | "
            f"{np.mean([r['time'] for r in rs]):.1f} | {np.mean([r['close'] for r in rs]):.2f} | "
            f"{share(rs, 'signs'):.1f} | {share(rs, 'boards'):.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
