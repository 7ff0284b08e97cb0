"""Environment steps per second of the two CA-DQN games against CartPole-v1.

Every env is built with ``gym.make`` (so with the same wrappers rl-zoo uses) and stepped
in this one process with random *valid* actions: the games' actions are drawn with the
action mask from the observation, CartPole's uniformly. Episodes are reset as they end;
the reset time counts. CartPole is timed first and last and the mean is the reference,
since these machines are noisy and only ratios within one run mean anything.

Usage: ``.venv/bin/python benchmarks/env_step.py [--seconds 3] [--seed 0]``
"""

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import cadqn_sb3
from cadqn_sb3.core import Action

STAY = int(Action.STAY)


def stay_teammates(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The trivial teammate policy: every teammate stays."""
    return np.full(len(obs["state"]), STAY)


def steps_per_second(make: Callable[[], gym.Env], seconds: float, seed: int) -> float:
    """Step the env from ``make()`` for about ``seconds`` of wall time; return steps/s."""
    env = make()
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    masked = isinstance(obs, dict) and "action_mask" in obs
    steps = 0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        for _ in range(100):
            action = env.action_space.sample(mask=obs["action_mask"]) if masked else env.action_space.sample()
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                obs, _ = env.reset()
        steps += 100
        now = time.perf_counter()
        if now >= deadline:
            env.close()
            return steps / (now - start)


def conflict(n_robots: int, teammates: Callable | None = None) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        env = gym.make(cadqn_sb3.CONFLICT_ENV_ID, n_robots=n_robots)
        env.unwrapped.set_teammate_policy(teammates)
        return env

    return make


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="wall time per env, in seconds (default: 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every env and its action sampler (default: 0)")
    args = parser.parse_args()
    if args.seconds <= 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")

    cases: list[tuple[str, Callable[[], gym.Env]]] = []
    for n in (2, 3, 4):
        cases.append((f"{cadqn_sb3.CONFLICT_ENV_ID} n_robots={n}, solver teammates", conflict(n)))
        cases.append((f"{cadqn_sb3.CONFLICT_ENV_ID} n_robots={n}, STAY-callable teammates", conflict(n, stay_teammates)))
    cases.append((f"{cadqn_sb3.CONFLICT_FREE_ENV_ID} 5x5, n_masked=0", lambda: gym.make(cadqn_sb3.CONFLICT_FREE_ENV_ID)))
    cases.append(
        (f"{cadqn_sb3.CONFLICT_FREE_ENV_ID} 5x5, n_masked=3", lambda: gym.make(cadqn_sb3.CONFLICT_FREE_ENV_ID, n_masked=3))
    )

    def cartpole() -> gym.Env:
        return gym.make("CartPole-v1")

    first = steps_per_second(cartpole, args.seconds, args.seed)
    rates = [(name, steps_per_second(make, args.seconds, args.seed)) for name, make in cases]
    last = steps_per_second(cartpole, args.seconds, args.seed)
    reference = (first + last) / 2

    rows = [("CartPole-v1 (first)", first), ("CartPole-v1 (last)", last), *rates]
    width = max(len(name) for name, _ in rows)
    print(f"{'env':<{width}}  {'steps/s':>10}  {'x CartPole':>10}")
    print(f"{'-' * width}  {'-' * 10}  {'-' * 10}")
    for name, rate in rows:
        print(f"{name:<{width}}  {rate:>10,.0f}  {rate / reference:>10.3f}")
    print(f"\nreference: mean CartPole-v1 rate {reference:,.0f} steps/s; {args.seconds:g} s per env, seed {args.seed}")


if __name__ == "__main__":
    main()
