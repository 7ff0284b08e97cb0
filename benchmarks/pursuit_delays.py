"""Where CA-DQN's mission time goes after a target is seen: for every target, when a
robot first senses it, when it first lies inside the swarm box (CA-DQN only) and when it
is neutralised, beside the coalition baseline's sighting-to-neutralisation delay.
Comparison setting (90 x 90 m, 15 targets, r_g 20 m, 30 x 30 m box, 300 s), safety layer
on, shipped policies.

A target seen outside the box comes in only when the swarm moves there (the pursuit of
`runtime/search.py`, or a later pass of the sweep): ``late`` counts the targets that
entered the box more than ``LATE`` s after their first sighting. Of the time after the
last target's first sighting, the decisions at which no live target lay inside the box
(the swarm on its way to one) are counted apart from those with one (servicing).

    python benchmarks/pursuit_delays.py --seeds 20 --robots 3 6 15
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one thread a worker, before numpy loads its BLAS

from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402
from mission_rows import row_options, run_rows  # noqa: E402

from cadqn_sb3.planners import USES_POLICIES, make_planner  # noqa: E402
from cadqn_sb3.runtime import Mission, MissionConfig  # noqa: E402
from cadqn_sb3.runtime.policies import load_policy_pair  # noqa: E402

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)
#: A target entering the box this long after its first sighting counts as ``late``, s.
LATE = 20.0


def one(args: tuple[str, int, int]) -> dict:
    """One mission: ``(planner, robots, seed)`` -> each target's first sighting, first
    time inside the box (NaN for the coalition) and neutralisation, and the mission time."""
    planner, n, seed = args
    cfg = replace(BASE, n_robots=n, planner=planner)
    mission = Mission(cfg, make_planner(planner, load_policy_pair() if planner in USES_POLICIES else None))
    seen = np.full(cfg.n_targets, np.nan)
    in_box = np.full(cfg.n_targets, np.nan)
    box_empty: list[float] = []

    def decided(obs, commands):
        seen[np.isnan(seen) & obs.readings.seen.any(axis=0)] = obs.time
        if planner in USES_POLICIES:
            inside = (np.abs(mission.targets.positions - obs.hale) <= cfg.swarm_radius).all(axis=1)
            in_box[np.isnan(in_box) & inside] = obs.time
            if not np.count_nonzero(inside & mission.targets.live):
                box_empty.append(obs.time)

    result = mission.run(seed, on_decision=decided)
    # decisions after the last first sighting at which no live target lay inside the box
    idle = cfg.decision_period * np.count_nonzero(np.array(box_empty) >= np.nanmax(seen))
    return {
        "seen": seen,
        "in_box": in_box,
        "neutralised": result.neutralised_at,
        "time": result.time,
        "success": result.success,
        "box_empty": idle,
    }


def summary(missions: list[dict]) -> str:
    """One table row's figures (means over missions and their targets)."""
    seen = np.concatenate([m["seen"] for m in missions])
    done = np.concatenate([m["neutralised"] for m in missions])
    in_box = np.concatenate([m["in_box"] for m in missions])
    entered = np.maximum(in_box - seen, 0.0)  # a target the box passed before any robot saw it: 0
    late = np.count_nonzero(entered > LATE) if not np.all(np.isnan(in_box)) else None
    after_last = np.mean([m["time"] - np.nanmax(m["seen"]) for m in missions])
    box = "-" if late is None else f"{np.nanmean(entered):.1f} | {late} of {len(seen)}"
    empty = "-" if late is None else f"{np.mean([m['box_empty'] for m in missions]):.1f}"
    return (
        f"{100 * np.mean([m['success'] for m in missions]):.0f} | {np.mean([m['time'] for m in missions]):.1f} | "
        f"{np.mean([np.nanmax(m['seen']) for m in missions]):.1f} | {after_last:.1f} | {empty} | "
        f"{np.nanmean(done - seen):.1f} | {box}"
    )


def main() -> int:
    args = row_options(__doc__.splitlines()[0])
    rows = [(planner, n) for n in args.robots for planner in ("cadqn", "coalition")]
    print(
        "planner | robots | complete % | mean time s | last target first seen, s | time after it, s | "
        "of it, no live target in the box, s | seen -> neutralised, s | seen -> in box, s | in box > 20 s after seen"
    )
    for (planner, n), missions in zip(rows, run_rows(one, rows, args.seeds, args.workers), strict=True):
        print(f"{planner} | {n} | " + summary(missions))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
