"""``cadqn games``: play one episode of each training game and save it as pictures."""

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import cadqn_sb3
from cadqn_sb3.cli.args import int_in, seed
from cadqn_sb3.cli.commands import SUMMARIES
from cadqn_sb3.files import atomic_path, check_output_folder


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "games",
        help=SUMMARIES["games"],
        description="Play one episode of CADQN-Conflict-v0 (all robots on the exact solver's plan) "
        "and of CADQN-ConflictFree-v0 (a shortest-path walker), print them as text and save a PNG strip of each.",
    )
    p.add_argument("--out", type=Path, default=Path("out/games"), help="folder for the PNGs (default: out/games)")
    p.add_argument("--seed", type=seed, default=0, help="episode seed, >= 0 (default: 0)")
    p.add_argument("--n-robots", type=int, default=3, choices=(2, 3, 4), help="robots in the conflict game (default: 3)")
    p.add_argument(
        "--masked", type=int_in(0, 23), default=3, help="masked nodes in the 5 x 5 conflict-free game, 0..23 (default: 3)"
    )
    p.set_defaults(handler=run)


def _episode(env: gym.Env, seed: int, choose) -> list[np.ndarray]:
    env.reset(seed=seed)
    frames = [env.unwrapped.render_rgb()]
    print(env.unwrapped.render_ansi())
    done = False
    while not done:
        _, reward, terminated, truncated, _ = env.step(choose(env.unwrapped))
        print(env.unwrapped.render_ansi(), f"reward {reward:+.1f}\n")
        frames.append(env.unwrapped.render_rgb())
        done = terminated or truncated
    return frames


def _strip(frames: list[np.ndarray]) -> np.ndarray:
    gap = np.full((frames[0].shape[0], 6, 3), 255, dtype=np.uint8)
    return np.concatenate([x for f in frames for x in (f, gap)][:-1], axis=1)


def run(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from cadqn_sb3.envs.conflict_board import optimal_joint_action

    check_output_folder(args.out, "--out")
    conflict = gym.make(cadqn_sb3.CONFLICT_ENV_ID, n_robots=args.n_robots)
    free = gym.make(cadqn_sb3.CONFLICT_FREE_ENV_ID, n_masked=args.masked)
    frames = _episode(
        conflict,
        args.seed,
        lambda env: optimal_joint_action(env.game.config, env.game.instance.goals)[env.robot],
    )
    with atomic_path(args.out / "conflict_episode.png") as tmp:
        plt.imsave(tmp, _strip(frames))

    frames = _episode(free, args.seed, _shortest_step)
    with atomic_path(args.out / "conflict_free_episode.png") as tmp:
        plt.imsave(tmp, _strip(frames))
    print(f"wrote {args.out / 'conflict_episode.png'} and {args.out / 'conflict_free_episode.png'}")
    return 0


def _shortest_step(env) -> int:
    """An action on a shortest path to the target (first in action order)."""
    from cadqn_sb3.core import MOVES
    from cadqn_sb3.envs.conflict_free_env import shortest_path_length

    here = env.shortest_path()
    mask = env.action_masks()
    for a in np.flatnonzero(mask[:-1]):
        nxt = (env.position[0] + int(MOVES[a, 0]), env.position[1] + int(MOVES[a, 1]))
        if shortest_path_length(nxt, env.target, env.width, env.height, env.blocked) == here - 1:
            return int(a)
    return 4
