"""Why board mates' goal signs disagree: for every (robot, board mate) pair of every
conflict decision, whether the signs of the goal the robot gives its mate are the mate's
own (``state_agreement_signs``), and where they are not, why.

Comparison setting (90 x 90 m, 15 targets, r_g 20 m, 30 x 30 m box, 300 s), safety layer
on, shipped policies. Classes of a disagreeing pair, from the two robots' allocations of
that decision (``Beliefs.waiting``) and the targets they make for (``Intentions.target``):

* ``allocation``: one robot's allocation gives the mate a target and the other's gives
  it another target or none (they sense or remember different targets);
* ``same target``: both give the mate one target, whose node lies elsewhere in the two
  grids (noisy target positions, different deformations);
* ``search, pursuits differ``: neither gives the mate a target, and the two search for
  different goals (one pursues a remembered target outside the box that the other does
  not, or the two pursue different ones);
* ``search, same goal``: neither gives the mate a target and both search for the same
  goal (a pursued target remembered at different positions, so the heading differs).

    python benchmarks/sign_disagreements.py --seeds 20 --robots 3 6 15
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one thread a worker, before numpy loads its BLAS

from collections import Counter  # noqa: E402
from dataclasses import replace  # noqa: E402

from mission_rows import row_options, run_rows  # noqa: E402

from cadqn_sb3.planners import make_planner  # noqa: E402
from cadqn_sb3.runtime import Mission, MissionConfig  # noqa: E402
from cadqn_sb3.runtime.cadqn_planner import board_pairs, goal_signs  # noqa: E402
from cadqn_sb3.runtime.policies import load_policy_pair  # noqa: E402

BASE = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)
CLASSES = ("allocation", "same target", "search, pursuits differ", "search, same goal")


def given(waiting: dict, mate: int) -> int:
    """The target an allocation (``Beliefs.waiting[k]``: ``(target, robot)`` keys) gives
    ``mate``, or -1."""
    return next((j for j, r in waiting if r == mate), -1)


def one(args: tuple[str, int, int]) -> Counter:
    """One mission: the board pairs, those whose signs agree, and each class of the rest."""
    _, n, seed = args
    mission = Mission(replace(BASE, n_robots=n), make_planner("cadqn", load_policy_pair()))
    mission.reset(seed)
    planner, counts = mission.planner, Counter()
    while not mission.done:
        if mission.decision_due:
            obs = mission.observe()
            before = list(planner.beliefs.waiting)
            plans = planner.plan(obs)
            mission.command(planner.commands(obs, plans, planner.act(plans)))
            # an allocation of this decision replaces the robot's dict; one left in place
            # is an earlier decision's (the robot had no target in the box to allocate)
            waiting = [now if now is not old else {} for now, old in zip(planner.beliefs.waiting, before, strict=True)]
            pursuing = planner.intentions.target.tolist()
            for k, plan, m, mate in board_pairs(plans):
                cell, goal = plan.board[m]
                counts["pairs"] += 1
                if goal_signs(goal, cell) == goal_signs(mate.goal, mate.own):
                    counts["agree"] += 1
                    continue
                mine, theirs = given(waiting[k], m), given(waiting[m], m)
                if mine != theirs:
                    counts["allocation"] += 1
                elif mine >= 0:
                    counts["same target"] += 1
                elif pursuing[k] != pursuing[m]:
                    counts["search, pursuits differ"] += 1
                else:
                    counts["search, same goal"] += 1
        mission.advance()
    return counts


def main() -> int:
    args = row_options(__doc__.splitlines()[0])
    rows = [("cadqn", n) for n in args.robots]
    print("robots | board pairs | signs agree % | " + " | ".join(f"{c} %" for c in CLASSES))
    for (_, n), missions in zip(rows, run_rows(one, rows, args.seeds, args.workers), strict=True):
        total = sum(missions, Counter())
        shares = [100 * total[key] / max(total["pairs"], 1) for key in ("agree", *CLASSES)]
        print(f"{n} | {total['pairs']} | " + " | ".join(f"{share:.1f}" for share in shares))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
