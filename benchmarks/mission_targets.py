"""The runtime's mission targets, measured: the comparison setting (90 x 90 m, 15
targets, r_g 20 m, 30 x 30 m box, 300 s), ``--seeds`` missions per swarm size, for CA-DQN
with the safety layer off and on, with the node handover off beside on (layer off), and
the coalition baseline (same search pace, start, time limit). Prints one row per
(planner, handover, safety, size) and writes them as JSON.

    .venv/bin/python benchmarks/mission_targets.py --seeds 50 --json out/mission_targets.json
    .venv/bin/python benchmarks/mission_targets.py --seeds 50 --faults   # 3 m noise, 30 % missed, robot 0 fails at 30 s
"""

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from cadqn_sb3.planners import USES_POLICIES, make_planner
from cadqn_sb3.runtime import MissionConfig, run_mission
from cadqn_sb3.runtime.policies import load_policy_pair

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)
#: The targets' fault setting.
FAULTS = {"noise": 3.0, "miss_prob": 0.3, "fail": ((0, 30.0),)}
#: (planner, right of way, node handover, safety layer) rows.
ROWS = (
    ("cadqn", "off-board", True, False),
    ("cadqn", "off-board", False, False),
    ("cadqn", "mutual", True, False),
    ("cadqn", "all", True, False),
    ("cadqn", "off-board", True, True),
    ("cadqn", "all", True, True),
    ("coalition", "off-board", True, True),
)


def label(planner: str, way: str, handover: bool) -> str:
    """A row's planner column: ``cadqn/RIGHT_OF_WAY`` (``, no handover`` when off)."""
    if planner != "cadqn":
        return planner
    return f"cadqn/{way}" + ("" if handover else ", no handover")


def one(args: tuple) -> dict:
    planner, way, handover, safety, n, seed, faults = args
    cfg = replace(
        BASE, n_robots=n, planner=planner, right_of_way=way, handover=handover, safety=safety, **(FAULTS if faults else {})
    )
    policies = load_policy_pair() if planner in USES_POLICIES else None
    s = run_mission(cfg, make_planner(planner, policies), seed).summary()
    s.update(s.pop("diagnostics"))
    return {
        "planner": planner,
        "right_of_way": way,
        "handover": handover,
        "safety": safety,
        "n": n,
        **{
            k: s.get(k)
            for k in (
                "success",
                "simulated_time_s",
                "collisions",
                "min_separation_m",
                "safety_intervention_share",
                "handover_hold_share",
                "box_violations",
                "area_violations",
                "max_box_excess_m",
                "max_area_excess_m",
                "state_agreement_nodes",
                "state_agreement_signs",
                "state_agreement_boards",
                "board_pairs",
                "messages",
            )
        },
    }


def table(rows: list[dict]) -> list[dict]:
    out = []
    for planner, way, handover, safety in ROWS:
        for n in sorted({r["n"] for r in rows}):
            mine = [
                r
                for r in rows
                if (r["planner"], r["right_of_way"], r["handover"], r["safety"], r["n"]) == (planner, way, handover, safety, n)
            ]
            if not mine:
                continue
            pairs = sum(r["board_pairs"] or 0 for r in mine)

            def weighted(key, mine=mine, pairs=pairs):
                return (sum((r[key] or 0) * (r["board_pairs"] or 0) for r in mine) / pairs) if pairs else None

            out.append(
                {
                    "planner": label(planner, way, handover),
                    "safety": "on" if safety else "off",
                    "robots": n,
                    "missions": len(mine),
                    "complete_pct": 100 * np.mean([r["success"] for r in mine]),
                    "time_mean_s": float(np.mean([r["simulated_time_s"] for r in mine])),
                    "close_pairs_per_mission": float(np.mean([r["collisions"] for r in mine])),
                    "min_separation_m": float(np.min([r["min_separation_m"] for r in mine])),
                    "intervention_share_pct": 100 * float(np.mean([r["safety_intervention_share"] for r in mine])),
                    "handover_hold_pct": 100 * float(np.mean([r["handover_hold_share"] for r in mine])),
                    "box_violations": None
                    if mine[0]["box_violations"] is None
                    else int(sum(r["box_violations"] for r in mine)),
                    "area_violations": int(sum(r["area_violations"] for r in mine)),
                    "agreement_nodes_pct": None
                    if weighted("state_agreement_nodes") is None
                    else 100 * weighted("state_agreement_nodes"),
                    "agreement_signs_pct": None
                    if weighted("state_agreement_signs") is None
                    else 100 * weighted("state_agreement_signs"),
                    "agreement_boards_pct": None
                    if weighted("state_agreement_boards") is None
                    else 100 * weighted("state_agreement_boards"),
                    "messages_mean": float(np.mean([r["messages"] for r in mine])),
                }
            )
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=50)
    p.add_argument("--sizes", type=int, nargs="+", default=[3, 6, 10, 15])
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--faults", action="store_true", help="the fault setting, default CA-DQN with and without the layer")
    a = p.parse_args()
    rows = ROWS if not a.faults else (("cadqn", "off-board", True, False), ("cadqn", "off-board", True, True))
    jobs = [(pl, way, ho, sf, n, s, a.faults) for pl, way, ho, sf in rows for n in a.sizes for s in range(a.seeds)]
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(one, jobs, chunksize=4))
    summary = table(rows)
    cols = list(summary[0])
    print(" | ".join(cols))
    for r in summary:
        print(" | ".join(f"{v:.2f}" if isinstance(v, float) else str(v) for v in r.values()))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"summary": summary, "missions": rows}, indent=1))


if __name__ == "__main__":
    main()
