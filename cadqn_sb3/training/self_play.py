"""Self-play: every teammate in the conflict env acts with the Q-network being trained."""

import argparse
import sys

from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from cadqn_sb3.training.self_play_vec_env import SelfPlayVecEnv
from cadqn_sb3.training.teammates import LiveNetworkTeammates


class SelfPlayCallback(BaseCallback):
    """Hands the model's live Q-network to every env that has teammates.

    List it under ``callback:`` in the zoo YAML. The training envs' teammates act
    ε-greedily (when ``explore``); the envs of any ``EvalCallback`` in the same run (as
    rl-zoo adds for ``--eval-freq``) get greedy teammates, so that evaluation and
    ``best_model.zip`` score the policy playing every robot. Envs without
    ``set_teammate_policy`` (e.g. the conflict-free game) are left alone. The teammates
    share the network instance, so this needs in-process envs (``DummyVecEnv``,
    rl-zoo's default): with subprocess envs (``--vec-env subproc``) it stops training
    before the first step with one line on stderr and ``SystemExit(2)``, as the live
    network cannot be shared with another process. With ``n_envs`` > 1, a
    :class:`~cadqn_sb3.training.SelfPlayVecEnv` around the envs (``vec_env_wrapper`` in
    the YAML) gets the network too and plays all envs' teammates in one forward pass.

    :param explore: training teammates explore ε-greedily (over available actions) with
        the model's current ε, as the presented robot does.
    :param verbose: 1 (default) prints one line at the start of training saying which
        envs got the live network and that evaluations score self-play; 0 is silent.
    """

    def __init__(self, explore: bool = True, verbose: int = 1):
        super().__init__(verbose)
        self.explore = explore
        # rl-zoo builds the YAML's callbacks before its envs: refuse subprocess envs here,
        # before a worker process starts (each one imports torch: half a minute for 8)
        if zoo_vec_env(sys.argv) == "subproc":
            _refuse("SubprocVecEnv (--vec-env subproc)")

    def _on_training_start(self) -> None:
        seed = None if self.model.seed is None else self.model.seed + 7919
        trained = self._hand_over(self.training_env, LiveNetworkTeammates(self.model, self.explore, seed))
        evaluated = sum(
            self._hand_over(eval_env, LiveNetworkTeammates(self.model, explore=False))
            for eval_env in _eval_envs(self.locals.get("callback"))
        )
        if self.verbose and trained:
            # say what the run's evaluations score, as rl_zoo3.enjoy scores something else
            print(
                f"self-play: {trained} training env(s) drive the teammates with the live Q-network"
                f"{' (epsilon-greedy)' if self.explore else ''}; {evaluated} evaluation env(s) score every robot"
                " greedy on it, as `cadqn evaluate` does"
            )

    def _hand_over(self, env: VecEnv, teammates: LiveNetworkTeammates) -> int:
        """Set ``teammates`` in every env of ``env`` that has teammates; how many envs that was."""
        if not env.has_attr("set_teammate_policy"):
            return 0
        wrappers = []
        base = env
        while isinstance(base, VecEnvWrapper):
            wrappers.append(base)
            base = base.venv
        if not isinstance(base, DummyVecEnv):
            _refuse(type(base).__name__)
        env.env_method("set_teammate_policy", teammates)
        for wrapper in wrappers:
            if isinstance(wrapper, SelfPlayVecEnv):  # plays every env's teammates in one batch
                wrapper.set_teammate_policy(teammates)
        return env.num_envs

    def _on_step(self) -> bool:
        return True


def zoo_vec_env(argv: list[str]) -> str | None:
    """The ``--vec-env`` an rl-zoo command line ``argv`` asks for (None if not given)."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--vec-env")
    return parser.parse_known_args(argv[1:])[0].vec_env


def _refuse(envs: str) -> None:
    """A usage error of the command (rl-zoo's ``--vec-env``), not a bug: one line, exit 2."""
    print(
        f"SelfPlayCallback: the teammates act with the live Q-network being trained, which cannot be shared "
        f"with the worker processes of {envs}; use in-process envs (--vec-env dummy, the default)",
        file=sys.stderr,
    )
    raise SystemExit(2)


def _eval_envs(callback: BaseCallback | None) -> list[VecEnv]:
    """The evaluation envs of every ``EvalCallback`` inside ``callback`` (a CallbackList tree)."""
    if callback is None:
        return []
    if isinstance(callback, EvalCallback):
        return [callback.eval_env]
    if isinstance(callback, CallbackList):
        return [env for c in callback.callbacks for env in _eval_envs(c)]
    return []
