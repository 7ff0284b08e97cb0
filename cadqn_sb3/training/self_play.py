"""Self-play: every teammate in the conflict env acts with the Q-network being trained."""

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.dqn import DQN


class LiveNetworkTeammates:
    """A teammate policy (see :data:`cadqn_sb3.envs.conflict_env.TeammatePolicy`) that
    reads the live online Q-network of ``model``: masked greedy, and — when ``explore``
    is set — ε-greedy over the *available* actions with the model's current ε."""

    def __init__(self, model: DQN, explore: bool = True, seed: int | None = None):
        self.model = model
        self.explore = explore
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        q_net = self.model.policy.q_net
        with th.no_grad():
            tensors = {k: th.as_tensor(v, device=q_net.device) for k, v in obs.items()}
            actions = q_net._predict(tensors).cpu().numpy()
        if self.explore:
            mask = obs["action_mask"].astype(bool)
            for i in np.flatnonzero(self.rng.random(len(actions)) < self.model.exploration_rate):
                actions[i] = self.rng.choice(np.flatnonzero(mask[i]))
        return actions


class SelfPlayCallback(BaseCallback):
    """Hands the model's live Q-network to every env that has teammates.

    List it under ``callback:`` in the zoo YAML. The training envs' teammates act
    ε-greedily (when ``explore``); the envs of any ``EvalCallback`` in the same run (as
    rl-zoo adds for ``--eval-freq``) get greedy teammates, so that evaluation and
    ``best_model.zip`` score the policy playing every robot. Envs without
    ``set_teammate_policy`` (e.g. the conflict-free game) are left alone. The teammates
    share the network instance, so this needs in-process envs (``DummyVecEnv``,
    rl-zoo's default).

    :param explore: training teammates explore ε-greedily (over available actions) with
        the model's current ε, as the presented robot does.
    """

    def __init__(self, explore: bool = True, verbose: int = 0):
        super().__init__(verbose)
        self.explore = explore

    def _on_training_start(self) -> None:
        seed = None if self.model.seed is None else self.model.seed + 7919
        self._hand_over(self.training_env, LiveNetworkTeammates(self.model, self.explore, seed))
        for eval_env in _eval_envs(self.locals.get("callback")):
            self._hand_over(eval_env, LiveNetworkTeammates(self.model, explore=False))

    def _hand_over(self, env: VecEnv, teammates: LiveNetworkTeammates) -> None:
        if not env.has_attr("set_teammate_policy"):
            return
        env.env_method("set_teammate_policy", teammates)
        if self.verbose:
            print(f"self-play: {env.num_envs} env(s) drive teammates with the live Q-network (explore={teammates.explore})")

    def _on_step(self) -> bool:
        return True


def _eval_envs(callback: BaseCallback | None) -> list[VecEnv]:
    """The evaluation envs of every ``EvalCallback`` inside ``callback`` (a CallbackList tree)."""
    if callback is None:
        return []
    if isinstance(callback, EvalCallback):
        return [callback.eval_env]
    if isinstance(callback, CallbackList):
        return [env for c in callback.callbacks for env in _eval_envs(c)]
    return []
