"""Score a CA-DQN policy on random game instances against the exact solvers.

Every robot of a conflict game acts with the same policy on its own observation
(decentralised, as in deployment); all episodes run in lockstep so each step is one
batched forward pass. An *actor* is any ``act(states, masks) -> actions`` with raw
states ``(k, d)`` (12 or 2 numbers), bool masks ``(k, 5)``: an SB3 model through
:class:`SB3Actor`, or an exported policy from :mod:`cadqn_sb3.portable`.
"""

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cadqn_sb3.core import Action
from cadqn_sb3.envs.conflict_free_env import ConflictFreeEnv
from cadqn_sb3.envs.conflict_game import ConflictGame
from cadqn_sb3.envs.conflict_instances import optimal_return, sample_instance

if TYPE_CHECKING:
    from stable_baselines3 import DQN

    from cadqn_sb3.training.checkpoint import Checkpoint

Actor = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class ConflictScore:
    """Results of one robot count: rates are fractions of episodes."""

    n_robots: int
    episodes: int
    collision_free: float
    solved: float
    mean_return: float
    mean_optimal_return: float
    mean_gap: float


@dataclass
class ConflictFreeScore:
    """Results of the conflict-free game: reach rate and path length over shortest."""

    n_masked: int
    episodes: int
    reached: float
    mean_path_ratio: float
    mean_return: float


def evaluate_conflict(
    actor: Actor, n_robots: int, episodes: int, seed: int, max_steps: int = 20, batch: int = 2000
) -> ConflictScore:
    """Play ``episodes`` random instances with ``n_robots`` robots, every robot on ``actor``."""
    rng = np.random.default_rng(seed)
    returns, optimal, solved, collided = [], [], [], []
    for start in range(0, episodes, batch):
        games = []
        for _ in range(min(batch, episodes - start)):
            game = ConflictGame(n_robots, max_steps=max_steps)
            game.reset(options={"instance": sample_instance(rng, n_robots)})
            games.append(game)
        totals = np.zeros(len(games))
        outcome = [None] * len(games)
        live = list(range(len(games)))
        while live:
            states = np.stack([games[g].observe(i) for g in live for i in range(n_robots)])
            masks = np.stack([games[g].action_mask(i) for g in live for i in range(n_robots)])
            actions = np.asarray(actor(states, masks)).reshape(len(live), n_robots)
            still = []
            for row, g in enumerate(live):
                game = games[g]
                _, rewards, terms, truncs, infos = game.step(dict(zip(game.agents, actions[row].tolist(), strict=False)))
                first = game.possible_agents[0]
                totals[g] += rewards[first]
                if terms[first] or truncs[first]:
                    outcome[g] = (infos[first]["solved"], infos[first]["collision"])
                else:
                    still.append(g)
            live = still
        for g, game in enumerate(games):
            returns.append(totals[g])
            optimal.append(optimal_return(game.instance))
            solved.append(outcome[g][0])
            collided.append(outcome[g][1])
    returns_arr, optimal_arr = np.array(returns), np.array(optimal)
    return ConflictScore(
        n_robots=n_robots,
        episodes=episodes,
        collision_free=float(1 - np.mean(collided)),
        solved=float(np.mean(solved)),
        mean_return=float(returns_arr.mean()),
        mean_optimal_return=float(optimal_arr.mean()),
        mean_gap=float((optimal_arr - returns_arr).mean()),
    )


def evaluate_conflict_free(
    actor: Actor, episodes: int, seed: int, n_masked: int = 0, grid_size: int = 5, max_steps: int = 40
) -> ConflictFreeScore:
    """Play ``episodes`` random conflict-free instances greedily with ``actor``."""
    env = ConflictFreeEnv(grid_size=grid_size, n_masked=n_masked)
    rng_seed = np.random.SeedSequence(seed)
    reached, ratios, returns = [], [], []
    for child in rng_seed.spawn(episodes):
        obs, _ = env.reset(seed=int(child.generate_state(1)[0]))
        shortest = env.shortest_path()
        total, steps, done = 0.0, 0, False
        while not done and steps < max_steps:
            action = int(np.asarray(actor(obs["state"][None], obs["action_mask"][None].astype(bool))).reshape(-1)[0])
            obs, reward, done, _, _ = env.step(action)
            total += reward
            steps += 1
        reached.append(done)
        returns.append(total)
        if done:
            ratios.append(steps / shortest)
    return ConflictFreeScore(
        n_masked=n_masked,
        episodes=episodes,
        reached=float(np.mean(reached)),
        mean_path_ratio=float(np.mean(ratios)) if ratios else float("nan"),
        mean_return=float(np.mean(returns)),
    )


#: The robot counts and masked-node counts scored unless told otherwise.
ROBOT_COUNTS = (2, 3, 4)
MASKED_COUNTS = (0, 2)


def evaluate_actor(
    actor: Actor,
    game: str,
    episodes: int,
    seed: int,
    robots: Sequence[int] = ROBOT_COUNTS,
    masked: Sequence[int] = MASKED_COUNTS,
) -> list[ConflictScore] | list[ConflictFreeScore]:
    """The scores ``cadqn evaluate`` reports: one per robot count (conflict game, the
    draws seeded ``seed + n``) or per masked-node count (conflict-free, ``seed + m``).

    :param game: ``"conflict"`` or ``"conflict_free"``, the game ``actor`` plays.
    """
    if game == "conflict":
        return [evaluate_conflict(actor, n, episodes, seed=seed + n) for n in robots]
    if game == "conflict_free":
        return [evaluate_conflict_free(actor, episodes, seed=seed + m, n_masked=m) for m in masked]
    raise ValueError(f"game must be 'conflict' or 'conflict_free', got {game!r}")


def score_table(scores: Sequence[ConflictScore] | Sequence[ConflictFreeScore]) -> str:
    """The scores as ``cadqn evaluate`` prints them: a header line and one line per score."""
    if scores and isinstance(scores[0], ConflictScore):
        lines = [f"{'robots':>6} {'episodes':>8} {'collision-free':>14} {'solved':>8} {'return':>8} {'optimum':>8} {'gap':>7}"]
        lines += [
            f"{s.n_robots:>6} {s.episodes:>8} {s.collision_free:>14.2%} {s.solved:>8.2%} "
            f"{s.mean_return:>8.3f} {s.mean_optimal_return:>8.3f} {s.mean_gap:>7.3f}"
            for s in scores
        ]
    else:
        lines = [f"{'masked':>6} {'episodes':>8} {'reached':>8} {'path/shortest':>13} {'return':>8}"]
        lines += [
            f"{s.n_masked:>6} {s.episodes:>8} {s.reached:>8.2%} {s.mean_path_ratio:>13.3f} {s.mean_return:>8.3f}"
            for s in scores
        ]
    return "\n".join(lines)


def evaluation_report(
    checkpoint: str, actor, seed: int, scores: Sequence[ConflictScore] | Sequence[ConflictFreeScore]
) -> dict:
    """The JSON report of ``cadqn evaluate --json``: what was scored and its scores.

    :param checkpoint: the checkpoint's path as the report names it.
    :param actor: the scored actor (its ``game`` and ``obs_mode`` are recorded).
    """
    return {
        "checkpoint": checkpoint,
        "game": actor.game,
        "obs_mode": actor.obs_mode,
        "seed": seed,
        "scores": [asdict(s) for s in scores],
    }


class SB3Actor:
    """An :data:`Actor` over a trained SB3 DQN with a CA-DQN policy (masked greedy)."""

    def __init__(self, model):
        import torch as th

        from cadqn_sb3.core.observation import network_input
        from cadqn_sb3.policies import CADQNPolicy

        if not isinstance(model.policy, CADQNPolicy):
            raise ValueError(f"checkpoint policy is {type(model.policy).__name__}, not a CA-DQN policy")
        self._th = th
        self._network_input = network_input
        self.model = model
        self.game = model.policy.architecture
        size = int(model.observation_space["state"].shape[0])
        self.obs_mode = "extended" if (self.game == "conflict" and size == 17) else "paper"
        self.state_size = size - (5 if self.obs_mode == "extended" else 0)

    def __call__(self, states: np.ndarray, masks: np.ndarray) -> np.ndarray:
        th = self._th
        inputs = self._network_input(states, masks, self.obs_mode)
        q_net = self.model.policy.q_net
        with th.no_grad():
            obs = {"state": th.as_tensor(inputs), "action_mask": th.as_tensor(masks.astype(np.int8))}
            return q_net._predict(obs).cpu().numpy()


def load_checkpoint(path: Path, trust: bool = False) -> tuple["DQN | Checkpoint", SB3Actor]:
    """The model in the SB3 checkpoint ``path`` and its :class:`SB3Actor`; ``ValueError``
    in one line unless it is a loadable CA-DQN checkpoint. Nothing is unpickled unless
    ``trust`` (see :mod:`cadqn_sb3.training.checkpoint`)."""
    from cadqn_sb3.training.checkpoint import load_model

    model = load_model(Path(path), trust=trust)
    try:
        return model, SB3Actor(model)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def stay_actor(states: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """An actor that always stays (a baseline for tests and sanity checks)."""
    return np.full(len(states), int(Action.STAY))
