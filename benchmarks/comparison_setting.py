"""The comparison setting's mission targets, measured in one table: the paper's CA-DQN vs
coalition setting (90 x 90 m, 15 targets, r_g 20 m, 30 x 30 m box, 300 s), CA-DQN and the
coalition baseline each with the safety layer on and off, ``--seeds`` missions per swarm
size (seeds 0..N-1, the same worlds for every variant).

Per (variant, size): the share of missions completed, the mean mission time (the time
limit for a mission that did not complete), its ratio to the coalition's with the same
layer setting, pairs of robots closer than the safety distance per mission, and for
CA-DQN the HALE's mean speed while no robot remembers a live target inside the box (the
swarm searching or making for a target) over the search pace.

    COMPARISON_JSON=out/comparison.json PYTHONPATH=. python benchmarks/comparison_setting.py --seeds 50 --robots 3 6 10 15
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one thread a worker, before numpy loads its BLAS

import json  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from mission_rows import row_options, run_rows  # noqa: E402

from cadqn_sb3.planners import USES_POLICIES, make_planner  # noqa: E402
from cadqn_sb3.runtime import Mission, MissionConfig  # noqa: E402
from cadqn_sb3.runtime.policies import load_policy_pair  # noqa: E402

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)
#: variant -> (planner, safety layer)
VARIANTS = {
    "cadqn-on": ("cadqn", True),
    "cadqn-off": ("cadqn", False),
    "coalition-on": ("coalition", True),
    "coalition-off": ("coalition", False),
}


def searching(planner, cfg: MissionConfig, hale: np.ndarray) -> bool:
    """Whether no robot of the CA-DQN planner remembers a live target inside the box."""
    mem = planner.beliefs
    inside = np.all(np.abs(mem.position - hale) <= cfg.swarm_radius, axis=2)
    return not bool((mem.known & (mem.need > 0) & inside).any())


def one(args: tuple[str, int, int]) -> dict:
    """One mission of ``(variant, robots, seed)``: its summary and, for CA-DQN, the HALE's
    mean speed while searching."""
    variant, n, seed = args
    planner_name, safety = VARIANTS[variant]
    cfg = replace(BASE, n_robots=n, planner=planner_name, safety=safety)
    planner = make_planner(planner_name, load_policy_pair() if planner_name in USES_POLICIES else None)
    speeds, state = [], {"search": True}

    def decided(obs, commands):
        state["search"] = planner_name == "cadqn" and searching(planner, cfg, obs.hale)

    def stepped(mission):
        if state["search"]:
            speeds.append(float(np.hypot(*mission.hale.velocity)))

    s = Mission(cfg, planner).run(seed, on_decision=decided, on_step=stepped).summary()
    return {
        "success": s["success"],
        "time": s["simulated_time_s"],
        "close_pairs": s["collisions"],
        "search_speed": float(np.mean(speeds)) if speeds else None,
    }


def table(rows: list[tuple[str, int]], results: list[list[dict]], pace: float) -> list[dict]:
    """One line per row: completion, time, ratio to the coalition with the same layer, close pairs, search speed."""
    by = dict(zip(rows, results, strict=True))
    out = []
    for variant, n in rows:
        runs = by[variant, n]
        base = by["coalition" + variant.removeprefix("cadqn").removeprefix("coalition"), n]
        time, base_time = np.mean([r["time"] for r in runs]), np.mean([r["time"] for r in base])
        speeds = [r["search_speed"] for r in runs if r["search_speed"] is not None]
        out.append(
            {
                "variant": variant,
                "n_robots": n,
                "missions": len(runs),
                "completed_pct": 100.0 * np.mean([bool(r["success"]) for r in runs]),
                "time_mean_s": float(time),
                "time_std_s": float(np.std([r["time"] for r in runs], ddof=1)) if len(runs) > 1 else None,
                "ratio_to_coalition": float(time / base_time),
                "close_pairs_per_mission": float(np.mean([r["close_pairs"] for r in runs])),
                "search_speed_over_pace": float(np.mean(speeds) / pace) if speeds else None,
            }
        )
    return out


def main() -> None:
    args = row_options(__doc__.splitlines()[0])
    rows = [(variant, n) for variant in VARIANTS for n in args.robots]
    lines = table(rows, run_rows(one, rows, args.seeds, args.workers), BASE.search_speed)
    columns = ("variant", "robots", "complete %", "time, s (mean ± std)", "/ coalition (same layer)")
    columns += ("close pairs / mission", "HALE search speed / pace")
    print("| " + " | ".join(columns) + " |")
    print("|" + " --- |" * len(columns))
    for r in lines:
        speed = "" if r["search_speed_over_pace"] is None else f"{r['search_speed_over_pace']:.2f}"
        std = "" if r["time_std_s"] is None else f" ± {r['time_std_s']:.1f}"
        print(
            f"| {r['variant']} | {r['n_robots']} | {r['completed_pct']:.0f} | {r['time_mean_s']:.1f}{std} | "
            f"{r['ratio_to_coalition']:.2f} | {r['close_pairs_per_mission']:.2f} | {speed} |"
        )
    json_path = os.environ.get("COMPARISON_JSON")
    if json_path:
        Path(json_path).write_text(json.dumps(lines, indent=2) + "\n")


if __name__ == "__main__":
    main()
