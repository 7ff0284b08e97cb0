"""Parameter-shared PPO on the swarm mission, through SuperSuit and Stable-Baselines3, scored
beside CA-DQN on the same missions.

Every robot is one PettingZoo agent of ``SwarmMission``; SuperSuit turns the agents into
the rows of an SB3 vector env, so one PPO network plays every robot (parameter sharing).
PPO here ignores the action mask (a masked move is a STAY); for masking see
``python -m cadqn_sb3.training.zoo train --algo ppo_mask --env CADQN-Mission-v0 ...``.

    OMP_NUM_THREADS=1 .venv/bin/python examples/ppo_swarm_mission.py --steps 200000 --out out/ppo_mission

writes ``ppo.zip``, ``missions.csv`` (one row per planner and seed) and ``summary.json``;
``--model out/ppo_mission/ppo.zip --out out/ppo_rescored`` scores a saved model again.
"""

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np
import supersuit as ss
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.utils import set_random_seed

from cadqn_sb3.envs.mission_rollout import fly, summarise
from cadqn_sb3.envs.swarm_mission import SwarmMission, cadqn_actions
from cadqn_sb3.files import check_output
from cadqn_sb3.runtime.policies import load_policy_pair

#: The small mission: 3 robots, 5 targets (one MRT) in 50 x 50 m, 120 s, no safety layer
#: (the collisions counted are the policy's own).
SMALL_MISSION = dict(n_robots=3, n_targets=5, area=(50.0, 50.0), time_limit=120.0, safety=False)


def train(steps: int, envs: int, seed: int) -> tuple[PPO, float]:
    """Parameter-shared PPO trained for ``steps`` robot decisions on ``envs`` missions side by side."""
    vec = ss.pettingzoo_env_to_vec_env_v1(SwarmMission(**SMALL_MISSION))
    vec = ss.concat_vec_envs_v1(vec, envs, num_cpus=0, base_class="stable_baselines3")
    # SuperSuit's SB3 wrapper cannot take PPO's seed (its seed() is missing): seed torch and
    # numpy here and the missions by one seeded reset (later resets draw from it)
    set_random_seed(seed)
    vec.venv.reset(seed=seed)
    model = PPO("MlpPolicy", vec, n_steps=256, batch_size=256, n_epochs=5, ent_coef=0.01, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(steps, progress_bar=True)
    return model, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=int, default=200_000, help="PPO agent steps (robot decisions) to train (default: 200000)"
    )
    parser.add_argument("--envs", type=int, default=4, help="missions run side by side (default: 4)")
    parser.add_argument("--eval-seeds", type=int, default=20, help="missions scored per planner, seeds 10000.. (default: 20)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (default: 0)")
    parser.add_argument("--out", type=Path, default=Path("out/ppo_mission"), help="output folder (default: out/ppo_mission)")
    parser.add_argument(
        "--model", type=Path, default=None, help="score this saved PPO .zip instead of training one (default: train)"
    )
    args = parser.parse_args()
    if args.steps < 1 or args.envs < 1 or args.eval_seeds < 1:
        parser.error("--steps, --envs and --eval-seeds must be >= 1")
    if args.model is not None and not args.model.is_file():
        parser.error(f"--model: no such file {args.model}")
    args.out.mkdir(parents=True, exist_ok=True)
    for name in ("ppo.zip", "missions.csv", "summary.json"):
        check_output(args.out / name, f"--out {name}")
    th.set_num_threads(1)

    if args.model is not None:
        model, train_s = PPO.load(args.model, device="cpu"), None
    else:
        model, train_s = train(args.steps, args.envs, args.seed)
        model.save(args.out / "ppo.zip")

    env = SwarmMission(**SMALL_MISSION)
    policies = load_policy_pair()

    def ppo(observations: dict[str, np.ndarray]) -> dict[str, int]:
        agents = list(observations)
        moves, _ = model.predict(np.stack([observations[a] for a in agents]), deterministic=True)
        return {a: int(m) for a, m in zip(agents, moves, strict=True)}

    planners = {"ppo": ppo, "cadqn": lambda obs: cadqn_actions(policies, obs, env.config.grid_size)}
    seeds = range(10_000, 10_000 + args.eval_seeds)
    rows = [{"planner": name} | fly(env, act, s) for name, act in planners.items() for s in seeds]
    with open(args.out / "missions.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    summary = {name: summarise(r for r in rows if r["planner"] == name) for name in planners}
    summary["setting"] = {
        "mission": SMALL_MISSION,
        "ppo_steps": args.steps,
        "envs": args.envs,
        "seed": args.seed,
        "train_s": None if train_s is None else round(train_s, 1),
        "model": str(args.model or args.out / "ppo.zip"),
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, default=list) + "\n")
    for name in planners:
        s = summary[name]
        time_s = "-" if s["mean_time_s"] is None else f"{s['mean_time_s']:.1f}"
        print(
            f"{name:6s} complete {s['complete']:.0%}  mean time {time_s} s  close pairs {s['mean_close_pairs']:.2f}  "
            f"neutralised {s['mean_neutralised']:.1f}/{SMALL_MISSION['n_targets']}"
        )
    trained = f"scored {args.model}" if train_s is None else f"trained {args.steps} steps in {train_s:.0f} s"
    print(f"{trained}; wrote {args.out}/" + ("" if train_s is None else "ppo.zip, ") + "missions.csv, summary.json")


if __name__ == "__main__":
    main()
