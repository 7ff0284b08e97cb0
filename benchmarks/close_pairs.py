"""Why CA-DQN robots come closer than the safety distance: every close-pair onset of
missions run with the safety layer off, classified from the two robots' last plans
(``CadqnPlanner.last_plans``) and their motion since that decision.

Comparison setting (90 x 90 m, 15 targets, 30 x 30 m box, 300 s), shipped policies. A
close pair is counted as the mission counts it (two operational robots newly closer than
the safety distance). Classes, first match wins:

* ``start``: within the first ``START_TIME`` s (robots leaving their spawn points).
* ``unplanned``: one of the two made no plan at the last decision (no node left).
* ``unsensed``: the two did not sense each other at the last decision.
* ``target``: one or both were sent to a target point (a deformed node on a target,
  world-fixed) -- ``target-both`` when both were (robots converging on targets).
* ``policy``: the planned moves collide (same destination cell, or a swap) and the two
  are mutual board mates whose states agree: a conflict-policy error.
* ``disagree``: planned moves collide, mutual board mates, states disagree (the node or
  goal one gives the other is not the other's own).
* ``one-sided``: planned moves collide, one has the other on its board but not vice versa
  (the other is an off-board neighbour to it, or on another board).
* ``free``: planned moves collide, neither has the other on its board (right of way
  should have kept them apart).
* ``follow``: destinations apart, but one entered the node the other was leaving (the
  leaver lagged: turning, or the mover was faster).
* ``off-node``: destinations apart, and one of them was more than ``OFF_NODE`` m from its
  node at the decision (motion lag from earlier).
* ``motion``: destinations apart, both near their nodes, paths still met.

Each onset is also tagged ``search`` or ``target`` phase: whether either robot knew a
live target inside the swarm box at the decision.

    PYTHONPATH=. python benchmarks/close_pairs.py --seeds 10 --robots 3 6 15
"""

import argparse
import json
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

from cadqn_sb3.core import MOVES
from cadqn_sb3.runtime import CadqnPlanner, Mission, MissionConfig
from cadqn_sb3.runtime.cadqn_planner import MATE_GOALS
from cadqn_sb3.runtime.config import RIGHT_OF_WAY
from cadqn_sb3.runtime.context_grid import build_lattice
from cadqn_sb3.runtime.policies import load_policy_pair
from cadqn_sb3.runtime.robot_plan import RobotPlan

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0, safety=False)
CLASSES = (
    "start",
    "unplanned",
    "unsensed",
    "target",
    "target-both",
    "policy",
    "disagree",
    "one-sided",
    "free",
    "follow",
    "off-node",
    "motion",
)
#: Onsets before this time count as ``start``, s.
START_TIME = 3.0
#: A robot this far from its node at a decision is off its node, m.
OFF_NODE = 1.0


def chosen_cell(plan: RobotPlan, goal: np.ndarray, relative: bool, hale: np.ndarray) -> tuple[int, int] | None:
    """The cell of the action a robot's command came from (None: a target point that
    matches no action)."""
    point = goal + hale if relative else goal
    for a in np.flatnonzero(plan.allowed)[::-1]:  # STAY last in MOVES, checked first: ties go to it
        dest, on_target = plan.destinations[a]
        if on_target != (not relative):
            continue
        if np.allclose(dest, point, atol=1e-6):
            return plan.own[0] + int(MOVES[a, 0]), plan.own[1] + int(MOVES[a, 1])
    return None


def classify(snap: dict, i: int, j: int, time: float) -> str:
    """The class of the onset of pair ``(i, j)`` at ``time`` (see the module doc)."""
    if time < START_TIME:
        return "start"
    plans = snap["plans"]
    pi, pj = plans.get(i), plans.get(j)
    if pi is None or pj is None:
        return "unplanned"
    if not snap["near"][i, j]:
        return "unsensed"
    rel = snap["relative"]
    if not rel[i] and not rel[j]:
        return "target-both"
    if not rel[i] or not rel[j]:
        return "target"
    ci, cj = snap["cells"][i], snap["cells"][j]
    collide = ci == cj or (ci == pj.own and cj == pi.own)
    if collide:
        i_has, j_has = j in pi.board, i in pj.board
        if i_has and j_has and pi.origin == pj.origin:
            agree = pi.board[j] == (pj.own, pj.goal) and pj.board[i] == (pi.own, pi.goal)
            return "policy" if agree else "disagree"
        return "one-sided" if (i_has or j_has) else "free"
    if ci == pj.own or cj == pi.own:
        return "follow"
    if max(snap["off"][i], snap["off"][j]) > OFF_NODE:
        return "off-node"
    return "motion"


def snapshot(cfg: MissionConfig, planner: CadqnPlanner, obs, commands) -> dict:
    """What the classifier needs of one decision."""
    lattice = build_lattice(obs.hale, cfg.grid_size, cfg.spacing, cfg.swarm_radius, cfg.area)
    plans = planner.last_plans
    cells, off = {}, np.zeros(cfg.n_robots)
    for k, p in plans.items():
        if p is None:
            continue
        cells[k] = chosen_cell(p, commands.goal[k], bool(commands.relative[k]), obs.hale)
        off[k] = float(np.hypot(*(obs.robots[k] - lattice.positions[lattice.node(*p.own)])))
    mem = planner.beliefs
    inside = np.all(np.abs(mem.position - obs.hale) <= cfg.swarm_radius, axis=2)
    busy = (mem.known & (mem.need > 0) & inside).any(axis=1)
    return {
        "plans": plans,
        "near": obs.near.copy(),
        "relative": np.asarray(commands.relative).copy(),
        "cells": cells,
        "off": off,
        "busy": busy,
    }


def run(
    cfg: MissionConfig, seed: int, policies, mate_goals: str = "inferred"
) -> tuple[list[tuple[str, str, float, int, int]], dict]:
    """Close-pair onsets of one mission as (class, phase, time, i, j), and its summary."""
    planner = CadqnPlanner(policies, mate_goals=mate_goals)
    n = cfg.n_robots
    state = {"close": np.zeros((n, n), dtype=bool), "snap": None}
    onsets = []

    def decided(obs, commands):
        state["snap"] = snapshot(cfg, planner, obs, commands)

    def stepped(mission):
        snap, pos, alive = state["snap"], mission.robots.position, mission.robots.alive
        d = np.hypot(*(pos[None] - pos[:, None]).transpose(2, 0, 1))
        now = (d < cfg.safety_distance) & alive[:, None] & alive[None, :]
        np.fill_diagonal(now, False)
        for i, j in zip(*np.nonzero(np.triu(now & ~state["close"])), strict=True):
            phase = "target" if snap["busy"][i] or snap["busy"][j] else "search"
            onsets.append((classify(snap, int(i), int(j), mission.time), phase, mission.time, int(i), int(j)))
        state["close"] = now

    res = Mission(cfg, planner).run(seed, on_decision=decided, on_step=stepped)
    assert res.collisions == len(onsets), (res.collisions, len(onsets))
    return onsets, {"success": res.success, "time": res.time}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=10, help="missions per swarm size (seeds 0..N-1)")
    p.add_argument("--robots", type=int, nargs="+", default=[3, 6, 15], help="swarm sizes")
    p.add_argument("--right-of-way", default=BASE.right_of_way, choices=RIGHT_OF_WAY)
    p.add_argument(
        "--mate-goals",
        default="inferred",
        choices=MATE_GOALS,
        help="the mates' goals a robot reads: inferred (default) or the oracle diagnostic (benchmarks/goal_oracle.py)",
    )
    p.add_argument("--json", type=Path, default=None, help="write every onset here")
    a = p.parse_args()
    policies = load_policy_pair()
    out = {}
    print(
        "robots | missions | complete % | mean time s | close pairs / mission | "
        + " | ".join(CLASSES)
        + " | search | target phase"
    )
    for n in a.robots:
        cfg = replace(BASE, n_robots=n, right_of_way=a.right_of_way)
        onsets, runs = [], []
        for seed in range(a.seeds):
            found, summary = run(cfg, seed, policies, a.mate_goals)
            onsets += [(seed, *o) for o in found]
            runs.append(summary)
        by_class = Counter(o[1] for o in onsets)
        by_phase = Counter(o[2] for o in onsets)
        complete = 100 * np.mean([r["success"] for r in runs])
        mean_time = np.mean([r["time"] for r in runs])
        print(
            f"{n} | {a.seeds} | {complete:.0f} | {mean_time:.1f} | {len(onsets) / a.seeds:.2f} | "
            + " | ".join(str(by_class[c]) for c in CLASSES)
            + f" | {by_phase['search']} | {by_phase['target']}"
        )
        out[n] = {"runs": runs, "onsets": onsets}
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
