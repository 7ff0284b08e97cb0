"""Latency of one CA-DQN decision: the numpy policy runner vs onnxruntime vs SB3.

All three decide on the same conflict state (the paper's worked example) in the same
process: the exported policy through ``portable.Policy.act``, the ONNX model through
onnxruntime (network input, run, masked argmax) and the SB3 checkpoint through
``model.predict(obs, deterministic=True)``. Each is timed call by call over many
repetitions, in interleaved rounds so that machine noise hits all alike; the table gives
median times and the ratio to SB3. Target: runner, one decision <= 0.1 x SB3.

    python benchmarks/policy_latency.py                  # an untrained model built here
    python benchmarks/policy_latency.py --checkpoint logs/dqn/CADQN-Conflict-v0_1/CADQN-Conflict-v0.zip
"""

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

TARGET_RATIO = 0.1
#: The paper's worked example: R1 top-left (mask LEFT/UP off), target up-right; R2 top-right.
STATE = np.array([1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0], dtype=np.float32)
MASK = np.array([False, False, True, True, True])


def untrained_checkpoint(folder: Path, obs_mode: str) -> Path:
    """Save an untrained CA-DQN conflict model in ``folder``; return its path."""
    import gymnasium as gym
    from stable_baselines3 import DQN

    import cadqn_sb3
    from cadqn_sb3.policies import ConflictPolicy
    from cadqn_sb3.training.replay_buffer import MaskedDictReplayBuffer

    env = gym.make(cadqn_sb3.CONFLICT_ENV_ID, obs_mode=obs_mode)
    model = DQN(ConflictPolicy, env, replay_buffer_class=MaskedDictReplayBuffer, buffer_size=100, seed=0)
    path = folder / "model.zip"
    model.save(path)
    return path


def call_times(fn: Callable[[], object], repeats: int) -> list[float]:
    """Per-call wall times of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--checkpoint", type=Path, help="an SB3 .zip of a CA-DQN conflict policy (default: untrained, built here)"
    )
    parser.add_argument(
        "--obs-mode", choices=("paper", "extended"), default="extended", help="for the built model (default: extended)"
    )
    parser.add_argument("--repeats", type=int, default=2000, help="timed calls per method and size, in total (default: 2000)")
    parser.add_argument("--rounds", type=int, default=10, help="interleaved rounds the calls are split into (default: 10)")
    parser.add_argument("--batch", type=int, default=64, help="robots decided in one batched call (default: 64)")
    args = parser.parse_args(argv)

    from stable_baselines3 import DQN

    from cadqn_sb3 import portable
    from cadqn_sb3.core.observation import network_input
    from cadqn_sb3.export import export_checkpoint
    from cadqn_sb3.export.onnx_export import INPUT_NAME, onnx_session

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        checkpoint = args.checkpoint or untrained_checkpoint(folder, args.obs_mode)
        exported = export_checkpoint(checkpoint, folder / "policy", onnx=True)
        policy = portable.load(exported.header)
        if policy.game != "conflict":
            parser.error(f"--checkpoint must hold a conflict policy, got a {policy.game} policy")
        session = onnx_session(exported.onnx.read_bytes())
        model = DQN.load(checkpoint, device="cpu")

    def sb3_obs(states: np.ndarray, masks: np.ndarray) -> dict[str, np.ndarray]:
        return {"state": network_input(states, masks, policy.obs_mode), "action_mask": masks.astype(np.int8)}

    def onnx_act(states: np.ndarray, masks: np.ndarray) -> np.ndarray:
        x = network_input(states, masks, policy.obs_mode).reshape(-1, policy.input_size)
        q = session.run(None, {INPUT_NAME: x})[0]
        return np.where(masks.reshape(-1, 5), q, -np.inf).argmax(axis=1)

    cases = {}
    for size, states, masks in (
        (1, STATE, MASK),
        (args.batch, np.repeat(STATE[None], args.batch, 0), np.repeat(MASK[None], args.batch, 0)),
    ):
        obs = sb3_obs(states, masks)
        methods = {
            "runner": lambda s=states, m=masks: policy.act(s, m),
            "onnxruntime": lambda s=states, m=masks: onnx_act(s, m),
            "sb3 predict": lambda o=obs: model.predict(o, deterministic=True)[0],
        }
        actions = {name: np.asarray(fn()).reshape(-1) for name, fn in methods.items()}
        if len({a.tobytes() for a in actions.values()}) != 1:
            raise SystemExit(f"the methods disagree on the action: {actions}")
        cases[size] = methods

    times: dict[tuple[int, str], list[float]] = {}
    per_round = max(1, args.repeats // args.rounds)
    for _ in range(args.rounds):
        for size, methods in cases.items():
            for name, fn in methods.items():
                times.setdefault((size, name), []).extend(call_times(fn, per_round))

    sizes = list(cases)
    print(f"policy latency, {per_round * args.rounds} calls each, median (checkpoint: {args.checkpoint or 'untrained'})")
    print(f"{'method':<12} " + " ".join(f"{f'{n} robot(s)':>14} {'x SB3':>7}" for n in sizes))
    for name in cases[1]:
        row = []
        for size in sizes:
            t = float(np.median(times[(size, name)]))
            ref = float(np.median(times[(size, "sb3 predict")]))
            row.append(f"{t * 1e6:>11.1f} us {t / ref:>7.3f}")
        print(f"{name:<12} " + " ".join(row))
    ratio = float(np.median(times[(1, "runner")]) / np.median(times[(1, "sb3 predict")]))
    verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
    print(f"runner one decision / SB3 predict = {ratio:.3f} ({verdict} the target <= {TARGET_RATIO})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
