"""One number for "how good is this checkpoint": training's evaluation (rl-zoo's
EvalCallback on envs whose teammates SelfPlayCallback put on the network) scores exactly
what ``cadqn evaluate`` scores — every robot greedy on the policy — while an env left
with its default teammates (what ``rl_zoo3.enjoy`` plays) scores the presented robot
beside the exact solver's plan, a different number (see docs/scoring.md, "Which number")."""

import itertools
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import DQN
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import cadqn_sb3
from cadqn_sb3.envs.conflict_instances import sample_instance
from cadqn_sb3.training import LiveNetworkTeammates
from cadqn_sb3.training.evaluation import SB3Actor, evaluate_conflict

CHECKPOINT = Path(cadqn_sb3.__file__).parent / "pretrained" / "conflict_paper" / "model.zip"
EPISODES, SEED = 300, 11


class FixedInstances(gym.Wrapper):
    """Starts episode k on ``instances[k]`` (the draws ``evaluate_conflict`` makes)."""

    def __init__(self, env: gym.Env, instances: list):
        super().__init__(env)
        self.instances = itertools.cycle(instances)  # the vec env resets once more at the end

    def reset(self, *, seed=None, options=None):
        return self.env.reset(seed=seed, options={"instance": next(self.instances)})


def zoo_style_score(model: DQN, n_robots: int, self_play: bool) -> tuple[float, float]:
    """(mean return, success rate) as rl-zoo's EvalCallback measures them (Monitor +
    DummyVecEnv + ``evaluate_policy``, deterministic) on ``evaluate_conflict``'s instances."""
    rng = np.random.default_rng(SEED)
    instances = [sample_instance(rng, n_robots) for _ in range(EPISODES)]
    env = gym.make(cadqn_sb3.CONFLICT_ENV_ID, n_robots=n_robots, obs_mode="paper")
    env.reset(seed=SEED)  # seeds which robot is presented
    if self_play:  # what SelfPlayCallback hands an EvalCallback's env
        env.unwrapped.set_teammate_policy(LiveNetworkTeammates(model, explore=False))
    successes = []

    def record(local_vars, _globals):
        if local_vars["done"]:
            successes.append(bool(local_vars["info"]["is_success"]))

    returns, _ = evaluate_policy(
        model,
        DummyVecEnv([lambda: Monitor(FixedInstances(env, instances), info_keywords=("is_success",))]),
        n_eval_episodes=EPISODES,
        deterministic=True,
        return_episode_rewards=True,
        callback=record,
    )
    return float(np.mean(returns)), float(np.mean(successes))


@pytest.fixture(scope="module")
def model() -> DQN:
    return DQN.load(CHECKPOINT, device="cpu")


@pytest.mark.parametrize("n_robots", [2, 3])
def test_training_evaluation_scores_what_cadqn_evaluate_scores(model, n_robots):
    score = evaluate_conflict(SB3Actor(model), n_robots, EPISODES, seed=SEED, batch=EPISODES)
    mean_return, success = zoo_style_score(model, n_robots, self_play=True)
    assert mean_return == pytest.approx(score.mean_return, abs=1e-9)
    assert success == pytest.approx(score.solved, abs=1e-12)


def test_default_teammates_score_something_else(model):
    # The default teammates follow the solver's joint plan, re-planned each step on the
    # assumption that the presented robot plays its part; the policy's robot does not
    # always, and the two drift apart. The shipped 12-number policy solves every 4-robot
    # game playing all robots, fewer beside solver teammates (91.3 % for the fine-tuned policy).
    self_play = zoo_style_score(model, 4, self_play=True)
    solver = zoo_style_score(model, 4, self_play=False)
    assert self_play[1] == 1.0 and solver[1] < 0.95
