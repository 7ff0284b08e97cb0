"""Mission simulation speed: simulated seconds per wall second, and robot decisions per
second, with 3, 6 and 15 robots on one core (the runtime's target: >= 200x real time with 15;
aim 1000x).

Runs whole missions on the paper's comparison setting (90 x 90 m, 15 targets, r_g 20 m,
30 x 30 m swarm box, 300 s limit) and divides the simulated time by the wall time of
``run_mission`` (set-up and pictures excluded, policy evaluation included). Numbers are
ratios measured in this run; the machine is shared, so compare rows of one run.

    python benchmarks/mission_speed.py                  # shipped policies
    python benchmarks/mission_speed.py --policies double  # the tests' greedy stand-in
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core, before numpy loads its BLAS

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from cadqn_sb3.planners import make_planner  # noqa: E402
from cadqn_sb3.runtime import MissionConfig, run_mission  # noqa: E402
from cadqn_sb3.runtime.policies import PolicyPair, load_policy_pair  # noqa: E402


def policies(kind: str) -> PolicyPair:
    """The shipped policies, or the tests' greedy double."""
    if kind == "double":
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
        from test_runtime_doubles import greedy_pair

        return greedy_pair()
    return load_policy_pair("extended", "default")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[3, 6, 15], help="swarm sizes (default: 3 6 15)")
    parser.add_argument("--seeds", type=int, default=3, help="missions per swarm size (default: 3)")
    parser.add_argument(
        "--policies", choices=("shipped", "double"), default="shipped", help="policies to run (default: shipped)"
    )
    parser.add_argument(
        "--decision-period",
        type=float,
        default=MissionConfig().decision_period,
        help="decision clock period, s (default: the mission default)",
    )
    args = parser.parse_args()
    try:
        pair = policies(args.policies)
    except ValueError as err:
        print(f"mission_speed: {err} (use --policies double for the stand-in)", file=sys.stderr)
        return 2
    print(f"policies: {args.policies}; decision period {args.decision_period:g} s; {args.seeds} missions per row; one thread")
    print(f"{'robots':>6} {'sim s':>8} {'wall s':>8} {'x real time':>12} {'decisions/s':>12} {'completed':>10}")
    for n in args.robots:
        sim = wall = decisions = done = 0
        for seed in range(args.seeds):
            cfg = MissionConfig(n_robots=n, decision_period=args.decision_period)
            t0 = time.perf_counter()
            result = run_mission(cfg, make_planner(cfg.planner, pair), seed)
            wall += time.perf_counter() - t0
            sim += result.time
            decisions += result.decisions
            done += result.success
        print(f"{n:>6} {sim:>8.1f} {wall:>8.2f} {sim / wall:>12.0f} {decisions / wall:>12.0f} {done:>7}/{args.seeds}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
