"""A Dict replay buffer that records forbidden actions as what the env executed (STAY),
with optional n-step returns."""

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from cadqn_sb3.core import Action


class MaskedDictReplayBuffer(DictReplayBuffer):
    """:class:`DictReplayBuffer` for CA-DQN's ``Dict(state, action_mask)`` observations.

    SB3's ε-greedy (and its warm-up) samples actions uniformly, ignoring the mask; the
    CA-DQN envs execute a forbidden action as a no-op STAY. This buffer stores such an
    action as STAY, so that every stored transition is labelled with the move that was
    really made and ``Q(s, a)`` is only ever fitted for available actions — which matters
    in ``paper`` mode, where one observation stands for corners with different masks.

    SB3 offers n-step returns for flat observations only; ``n_steps > 1`` gives them here
    for Dict observations, with the same rules as SB3's ``NStepReplayBuffer`` (the sum of
    discounted rewards up to the first termination or truncation, bootstrapping with
    ``gamma ** k``). Long n-step returns rely less on bootstrapping through aliased
    ``paper`` observations.

    Set it in a zoo YAML with
    ``replay_buffer_class: "get_class_by_name('cadqn_sb3.training.MaskedDictReplayBuffer')"``
    and ``replay_buffer_kwargs: "dict(n_steps=..., gamma=...)"``.

    :param n_steps: rewards summed per sample (1: plain one-step TD).
    :param gamma: discount of the n-step sum; must equal the model's ``gamma``.
    """

    def __init__(self, *args, n_steps: int = 1, gamma: float = 0.99, **kwargs):
        super().__init__(*args, **kwargs)
        if n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        if n_steps > 1 and self.optimize_memory_usage:
            raise ValueError("n_steps > 1 does not support optimize_memory_usage=True")
        self.n_steps = int(n_steps)
        self.gamma = float(gamma)

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        super().add(obs, next_obs, relabel_forbidden(obs["action_mask"], action, self.n_envs), reward, done, infos)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> DictReplayBufferSamples:
        if self.n_steps == 1:
            return super()._get_samples(batch_inds, env)
        env_indices = np.random.randint(0, self.n_envs, size=(len(batch_inds),))
        # The newest transition may continue past self.pos into stale data: treat it as truncated.
        last = self.pos - 1
        saved = self.timeouts[last].copy()
        self.timeouts[last] = np.logical_or(saved, np.logical_not(self.dones[last]))

        steps = np.arange(self.n_steps)[None, :]
        seq = (batch_inds[:, None] + steps) % self.buffer_size
        rewards = self._normalize_reward(self.rewards[seq, env_indices[:, None]], env)
        ends = np.logical_or(self.dones[seq, env_indices[:, None]], self.timeouts[seq, env_indices[:, None]])
        end = np.where(ends.any(axis=1), ends.argmax(axis=1), self.n_steps - 1)
        within = steps <= end[:, None]
        returns = (rewards * self.gamma ** steps.astype(np.float32) * within).sum(axis=1, keepdims=True)
        discounts = (self.gamma ** within.sum(axis=1, keepdims=True)).astype(np.float32)

        final = (batch_inds + end) % self.buffer_size
        dones = self.dones[final, env_indices] * (1.0 - self.timeouts[final, env_indices])
        self.timeouts[last] = saved

        obs = self._normalize_obs({k: o[batch_inds, env_indices] for k, o in self.observations.items()}, env)
        next_obs = self._normalize_obs({k: o[final, env_indices] for k, o in self.next_observations.items()}, env)
        return DictReplayBufferSamples(
            observations={k: self.to_torch(v) for k, v in obs.items()},
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations={k: self.to_torch(v) for k, v in next_obs.items()},
            dones=self.to_torch(dones[:, None].astype(np.float32)),
            rewards=self.to_torch(returns.astype(np.float32)),
            discounts=self.to_torch(discounts),
        )


def relabel_forbidden(action_mask: np.ndarray, action: np.ndarray, n_envs: int) -> np.ndarray:
    """``action`` with every entry the mask forbids replaced by STAY."""
    mask = np.asarray(action_mask).reshape(n_envs, -1).astype(bool)
    flat = np.asarray(action).reshape(n_envs).astype(np.int64)
    allowed = mask[np.arange(n_envs), flat]
    return np.where(allowed, flat, int(Action.STAY)).reshape(np.shape(action))
