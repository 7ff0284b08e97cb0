"""Self-play with vectorised envs: every env's teammates in one forward pass of the live network."""

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from cadqn_sb3.training.teammates import LiveNetworkTeammates


class SelfPlayVecEnv(VecEnvWrapper):
    """Plays the teammates of all the conflict envs of a ``DummyVecEnv`` with one batched
    forward pass of the network being trained, instead of one forward pass per env.

    List it in the zoo YAML as ``vec_env_wrapper: cadqn_sb3.training.SelfPlayVecEnv``
    beside ``n_envs``; :class:`~cadqn_sb3.training.SelfPlayCallback` hands it the live
    network (rl-zoo wraps the evaluation envs too, whose teammates it makes greedy). Before
    each step it reads every env's teammate observations, takes the masked greedy actions
    of all of them at once and lets :meth:`LiveNetworkTeammates.explored` explore env by
    env, so the actions are the ones the envs would have played one by one. Until it has
    a teammate policy (e.g. in ``rl_zoo3.enjoy``, or for the conflict-free env) it only
    passes the steps through.
    """

    def __init__(self, venv: VecEnv):
        super().__init__(venv)
        self.teammates: LiveNetworkTeammates | None = None
        self._games: list = []

    def set_teammate_policy(self, teammates: LiveNetworkTeammates | None) -> None:
        """Play every env's teammates with ``teammates`` from the next step on (None: the
        envs' own teammate policies). Needs in-process envs (a ``DummyVecEnv`` below)."""
        base = self.venv
        while isinstance(base, VecEnvWrapper):
            base = base.venv
        if teammates is not None and not isinstance(base, DummyVecEnv):
            raise TypeError(f"SelfPlayVecEnv needs in-process envs (DummyVecEnv), got {type(base).__name__}")
        self.teammates = teammates
        self._games = [env.unwrapped for env in base.envs] if teammates is not None else []

    def step_async(self, actions: np.ndarray) -> None:
        if self.teammates is not None:
            self._play_teammates()
        self.venv.step_async(actions)

    def _play_teammates(self) -> None:
        """Set every env's next teammate actions from one forward pass."""
        obs = [game.teammate_observations() for game in self._games]
        batch = {key: np.concatenate([o[key] for o in obs]) for key in obs[0]}
        actions = self.teammates.greedy(batch)
        start = 0
        for game, o in zip(self._games, obs, strict=True):
            stop = start + len(o["action_mask"])
            game.set_next_teammate_actions(self.teammates.explored(actions[start:stop], o["action_mask"]))
            start = stop

    def step_wait(self) -> VecEnvStepReturn:
        return self.venv.step_wait()

    def reset(self):
        return self.venv.reset()
