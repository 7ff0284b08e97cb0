"""The PettingZoo mission env's overhead: env steps per second with 3 and 15 robots, and
the wall time of CA-DQN flying whole missions through ``SwarmMission`` as a ratio to
``cadqn mission``'s own loop (``run_mission``) on the same missions (target <= 1.5x).

Both sides fly the same seeds on the comparison setting (90 x 90 m, 15 targets, 300 s)
with the shipped policies and produce the same trace (tests/test_swarm_mission_env.py);
the env adds building every agent's observation vector and the dict plumbing. Runs
alternate (runtime, env, runtime, ...) and the ratio uses the sums; one core.

    .venv/bin/python benchmarks/mission_env_step.py --seeds 5
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core, before numpy loads its BLAS

import argparse  # noqa: E402
import time  # noqa: E402

from cadqn_sb3.envs.swarm_mission import SwarmMission, cadqn_actions  # noqa: E402
from cadqn_sb3.planners import make_planner  # noqa: E402
from cadqn_sb3.runtime import MissionConfig, run_mission  # noqa: E402
from cadqn_sb3.runtime.policies import load_policy_pair  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[3, 15], help="swarm sizes (default: 3 15)")
    parser.add_argument("--seeds", type=int, default=5, help="missions per size, seeds 0.. (default: 5)")
    args = parser.parse_args()
    if args.seeds < 1 or any(n < 1 for n in args.robots):
        parser.error("--seeds and --robots must be >= 1")
    policies = load_policy_pair()
    print(f"{'robots':>6} {'runtime s':>10} {'env s':>8} {'env steps/s':>12} {'agent steps/s':>14} {'env / runtime':>14}")
    for n in args.robots:
        cfg = MissionConfig(n_robots=n)
        env = SwarmMission(cfg)
        loop_s = env_s = 0.0
        steps = agent_steps = 0
        for seed in range(args.seeds):
            start = time.perf_counter()
            run_mission(cfg, make_planner("cadqn", policies), seed)
            loop_s += time.perf_counter() - start
            start = time.perf_counter()
            obs, _ = env.reset(seed=seed)
            while env.agents:
                agent_steps += len(env.agents)
                obs, *_ = env.step(cadqn_actions(policies, obs, cfg.grid_size))
                steps += 1
            env_s += time.perf_counter() - start
        print(
            f"{n:>6} {loop_s:>10.2f} {env_s:>8.2f} {steps / env_s:>12.0f} {agent_steps / env_s:>14.0f} "
            f"{env_s / loop_s:>13.2f}x"
        )


if __name__ == "__main__":
    main()
