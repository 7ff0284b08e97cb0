"""The network being trained as a teammate policy: masked greedy, ε-greedy when exploring."""

import numpy as np
import torch as th
from stable_baselines3.dqn import DQN


class LiveNetworkTeammates:
    """A teammate policy (see :data:`cadqn_sb3.envs.conflict_env.TeammatePolicy`) that
    reads the live online Q-network of ``model``: masked greedy, and — when ``explore``
    is set — ε-greedy over the *available* actions with the model's current ε.

    Calling it is :meth:`greedy` then :meth:`explored` on one batch;
    :class:`~cadqn_sb3.training.SelfPlayVecEnv` calls :meth:`greedy` once for every env's
    teammates and :meth:`explored` env by env, which draws the same random numbers in the
    same order as calling it env by env.
    """

    def __init__(self, model: DQN, explore: bool = True, seed: int | None = None):
        self.model = model
        self.explore = explore
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return self.explored(self.greedy(obs), obs["action_mask"])

    def greedy(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Masked greedy actions of a batch of observations: one forward pass."""
        q_net = self.model.policy.q_net
        with th.no_grad():
            tensors = {k: th.as_tensor(v, device=q_net.device) for k, v in obs.items()}
            return q_net._predict(tensors).cpu().numpy()

    def explored(self, actions: np.ndarray, action_mask: np.ndarray) -> np.ndarray:
        """``actions`` with each row replaced, with probability ε, by a uniformly drawn
        available action (unchanged without exploration)."""
        if not self.explore:
            return actions
        mask = np.asarray(action_mask).astype(bool)
        for i in np.flatnonzero(self.rng.random(len(actions)) < self.model.exploration_rate):
            actions[i] = self.rng.choice(np.flatnonzero(mask[i]))
        return actions
