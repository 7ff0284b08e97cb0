"""Training throughput: SB3 DQN steps/s on CADQN-Conflict-v0 (self-play teammates on the
live network) against CartPole-v1 with the same network, buffer and settings, one process.

CartPole is given the same Dict(state, action_mask) interface (mask all ones) so that both
runs use the identical CA-DQN policy class and masked replay buffer; only the env differs.
Each ``--n-envs`` N runs both envs as N in-process envs (``DummyVecEnv`` with SB3's Monitor,
as rl-zoo builds them) at one gradient step per 4 transitions (train_freq 4 with one env,
train_freq 1 and N/4 gradient steps with N); the conflict envs' teammates are one batched
forward pass (``SelfPlayVecEnv``, as zoo_configs/dqn.yml has it). Runs alternate
(CartPole, conflict, CartPole, ...) and each ratio uses the median of each.

    .venv/bin/python benchmarks/train_fps.py --steps 8000 --repeats 3 --n-envs 1 8
"""

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import cadqn_sb3
from cadqn_sb3.policies import ConflictPolicy
from cadqn_sb3.training import MaskedDictReplayBuffer, SelfPlayCallback, SelfPlayVecEnv

SETTINGS = dict(
    learning_rate=1e-3,
    buffer_size=50_000,
    learning_starts=500,
    batch_size=64,
    gamma=0.9,
    target_update_interval=500,
    exploration_fraction=0.3,
    exploration_final_eps=0.05,
    policy_kwargs=dict(net_arch=[64, 64, 64, 64]),
)
#: Transitions per gradient step, whatever the number of envs.
TRANSITIONS_PER_GRADIENT_STEP = 4


class DictCartPole(gym.ObservationWrapper):
    """CartPole-v1 with the CA-DQN observation interface: Dict(state, action_mask of ones)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        n = int(env.action_space.n)
        self.observation_space = spaces.Dict({"state": env.observation_space, "action_mask": spaces.MultiBinary(n)})
        self._mask = np.ones(n, dtype=np.int8)

    def observation(self, observation):
        return {"state": observation.astype(np.float32), "action_mask": self._mask}


def schedule(n_envs: int) -> dict[str, int]:
    """train_freq and gradient_steps for one gradient step per 4 transitions with ``n_envs`` envs."""
    if n_envs < 1 or (n_envs > 1 and n_envs % TRANSITIONS_PER_GRADIENT_STEP):
        raise SystemExit(f"--n-envs must be 1 or a multiple of {TRANSITIONS_PER_GRADIENT_STEP}, got {n_envs}")
    if n_envs == 1:
        return {"train_freq": TRANSITIONS_PER_GRADIENT_STEP, "gradient_steps": 1}
    return {"train_freq": 1, "gradient_steps": n_envs // TRANSITIONS_PER_GRADIENT_STEP}


def make_envs(name: str, n_envs: int) -> VecEnv:
    """``n_envs`` envs of run ``name`` ("CartPole-v1" or "<conflict id> n_robots=N")."""
    if name == "CartPole-v1":
        return make_vec_env(lambda: DictCartPole(gym.make("CartPole-v1")), n_envs=n_envs, seed=0)
    n = int(name.rsplit("=", 1)[1])
    kwargs = {"n_robots": n, "render_mode": None}
    return SelfPlayVecEnv(make_vec_env(cadqn_sb3.CONFLICT_ENV_ID, n_envs=n_envs, seed=0, env_kwargs=kwargs))


def steps_per_second(env: VecEnv, steps: int, self_play: bool) -> float:
    model = DQN(
        ConflictPolicy,
        env,
        replay_buffer_class=MaskedDictReplayBuffer,
        seed=0,
        device="cpu",
        **SETTINGS,
        **schedule(env.num_envs),
    )
    start = time.perf_counter()
    model.learn(steps, callback=SelfPlayCallback(verbose=0) if self_play else None)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="training steps (transitions) per run (default: 8000)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each env (default: 3)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    parser.add_argument(
        "--n-envs",
        type=int,
        nargs="+",
        default=[1, 8],
        help="numbers of envs to measure, 1 or multiples of 4 (default: 1 8; make train uses 8)",
    )
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    for n_envs in args.n_envs:
        schedule(n_envs)  # check before any run
    names = ["CartPole-v1"] + [f"{cadqn_sb3.CONFLICT_ENV_ID} n_robots={n}" for n in (2, 3, 4)]
    print(f"{'run':<36} {'n_envs':>6} {'steps/s (median)':>16} {'x CartPole':>10}")
    for n_envs in args.n_envs:
        rates: dict[str, list[float]] = {name: [] for name in names}
        for _ in range(args.repeats):
            for name in names:
                rates[name].append(steps_per_second(make_envs(name, n_envs), args.steps, name != "CartPole-v1"))
        ref = float(np.median(rates["CartPole-v1"]))
        for name, values in rates.items():
            med = float(np.median(values))
            print(f"{name:<36} {n_envs:>6} {med:>16,.0f} {med / ref:>10.3f}")
    print(f"{args.repeats} runs of {args.steps} steps each, torch threads {args.threads}; target ratio >= 0.9")


if __name__ == "__main__":
    main()
