"""Training throughput: SB3 DQN steps/s on CADQN-Conflict-v0 (self-play teammates on the
live network) against CartPole-v1 with the same network, buffer and settings, one process.

CartPole is given the same Dict(state, action_mask) interface (mask all ones) so that both
runs use the identical CA-DQN policy class and masked replay buffer; only the env differs.
Runs alternate (CartPole, conflict, CartPole, ...) and the ratio uses the median of each.

    .venv/bin/python benchmarks/train_fps.py --steps 5000 --repeats 3
"""

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN

import cadqn_sb3
from cadqn_sb3.policies import ConflictPolicy
from cadqn_sb3.training import MaskedDictReplayBuffer, SelfPlayCallback

SETTINGS = dict(
    learning_rate=1e-3, buffer_size=50_000, learning_starts=500, batch_size=64, gamma=0.9,
    target_update_interval=500, train_freq=4, gradient_steps=1, exploration_fraction=0.3,
    exploration_final_eps=0.05, policy_kwargs=dict(net_arch=[64, 64, 64, 64]),
)


class DictCartPole(gym.ObservationWrapper):
    """CartPole-v1 with the CA-DQN observation interface: Dict(state, action_mask of ones)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        n = int(env.action_space.n)
        self.observation_space = spaces.Dict({"state": env.observation_space, "action_mask": spaces.MultiBinary(n)})
        self._mask = np.ones(n, dtype=np.int8)

    def observation(self, observation):
        return {"state": observation.astype(np.float32), "action_mask": self._mask}


def steps_per_second(env: gym.Env, steps: int, self_play: bool) -> float:
    model = DQN(ConflictPolicy, env, replay_buffer_class=MaskedDictReplayBuffer, seed=0, device="cpu", **SETTINGS)
    start = time.perf_counter()
    model.learn(steps, callback=SelfPlayCallback() if self_play else None)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="training steps per run (default: 5000)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each env (default: 3)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    rates: dict[str, list[float]] = {"CartPole-v1": []}
    for n in (2, 3, 4):
        rates[f"{cadqn_sb3.CONFLICT_ENV_ID} n_robots={n}"] = []
    for _ in range(args.repeats):
        for name in rates:
            if name == "CartPole-v1":
                rates[name].append(steps_per_second(DictCartPole(gym.make("CartPole-v1")), args.steps, False))
            else:
                n = int(name.rsplit("=", 1)[1])
                rates[name].append(steps_per_second(gym.make(cadqn_sb3.CONFLICT_ENV_ID, n_robots=n), args.steps, True))
    ref = float(np.median(rates["CartPole-v1"]))
    print(f"{'run':<36} {'steps/s (median)':>16} {'x CartPole':>10}")
    for name, values in rates.items():
        med = float(np.median(values))
        print(f"{name:<36} {med:>16,.0f} {med / ref:>10.3f}")
    print(f"{args.repeats} runs of {args.steps} steps each, torch threads {args.threads}; target ratio >= 0.7")


if __name__ == "__main__":
    main()
