"""Masked replay, self-play, TensorBoard metrics and evaluation."""

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import DQN
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import cadqn_sb3  # noqa: F401
from cadqn_sb3.core import Action
from cadqn_sb3.envs.conflict_board import optimal_joint_action
from cadqn_sb3.policies import ConflictFreePolicy, ConflictPolicy
from cadqn_sb3.training import (
    SB3_TAGS,
    TAGS,
    EpisodeMetricsCallback,
    LiveNetworkTeammates,
    MaskedDictReplayBuffer,
    SelfPlayCallback,
    SelfPlayVecEnv,
    relabel_forbidden,
)
from cadqn_sb3.training.evaluation import SB3Actor, evaluate_conflict, evaluate_conflict_free, stay_actor


def test_relabel_replaces_forbidden_actions_with_stay():
    masks = np.array([[1, 0, 1, 0, 1], [0, 1, 1, 0, 1], [1, 1, 1, 1, 1]], dtype=np.int8)
    actions = np.array([1, 1, 3])
    assert relabel_forbidden(masks, actions, 3).tolist() == [Action.STAY, 1, 3]


def test_replay_buffer_never_holds_a_forbidden_action():
    model = DQN(
        ConflictPolicy,
        gym.make("CADQN-Conflict-v0", n_robots=3),
        learning_starts=10_000,  # uniform warm-up only: forbidden actions are drawn often
        replay_buffer_class=MaskedDictReplayBuffer,
        seed=1,
    )
    model.learn(400)
    buf = model.replay_buffer
    masks = buf.observations["action_mask"][: buf.pos, 0].astype(bool)
    actions = buf.actions[: buf.pos, 0, 0].astype(int)
    assert masks[np.arange(len(actions)), actions].all()
    assert (actions == Action.STAY).mean() > 0.3  # the relabelled ones are there


def _obs(env):
    return env.unwrapped._get_obs()


def test_self_play_callback_hands_the_live_network_to_the_teammates():
    env = gym.make("CADQN-Conflict-v0", n_robots=4)
    model = DQN(ConflictPolicy, env, learning_starts=0, seed=0)
    model.learn(50, callback=SelfPlayCallback())
    teammates = model.get_env().envs[0].unwrapped.teammate_policy
    assert isinstance(teammates, LiveNetworkTeammates)
    assert teammates.model is model and teammates.model.policy.q_net is model.policy.q_net


def test_live_teammates_are_greedy_without_exploration_and_respect_masks():
    env = gym.make("CADQN-Conflict-v0", n_robots=3)
    model = DQN(ConflictPolicy, env, seed=0)
    teammates = LiveNetworkTeammates(model, explore=False)
    env.reset(seed=3)
    game = env.unwrapped.game
    obs = {
        "state": np.stack([game.observe(i) for i in range(3)]),
        "action_mask": np.stack([game.action_mask(i) for i in range(3)]).astype(np.int8),
    }
    greedy = SB3Actor(model)(obs["state"], obs["action_mask"].astype(bool))
    assert teammates(obs).tolist() == greedy.tolist()
    model.exploration_rate = 1.0
    explorer = LiveNetworkTeammates(model, explore=True, seed=0)
    for _ in range(50):
        acts = explorer(obs)
        assert obs["action_mask"][np.arange(3), acts].all()


def test_self_play_leaves_envs_without_teammates_alone():
    model = DQN(ConflictFreePolicy, gym.make("CADQN-ConflictFree-v0"), learning_starts=0)
    model.learn(20, callback=SelfPlayCallback())  # must not raise


def test_metrics_callback_writes_the_documented_tags(tmp_path):
    model = DQN(
        ConflictPolicy,
        gym.make("CADQN-Conflict-v0"),
        learning_starts=0,
        tensorboard_log=str(tmp_path),
        seed=0,
    )
    model.learn(600, callback=[SelfPlayCallback(), EpisodeMetricsCallback()], log_interval=5)
    (run,) = list(tmp_path.iterdir())
    acc = EventAccumulator(str(run))
    acc.Reload()
    scalars = set(acc.Tags()["scalars"])
    assert set(TAGS.values()) | set(SB3_TAGS.values()) <= scalars  # ours beside SB3's own
    assert {t for t in scalars if t.startswith("cadqn/")} == {"cadqn/collision_rate_100"}  # nothing SB3 logs already
    rates = [e.value for e in acc.Scalars(TAGS["collision_rate"])]
    assert all(0.0 <= r <= 1.0 for r in rates)
    assert [e.step for e in acc.Scalars(TAGS["collision_rate"])] == [e.step for e in acc.Scalars(SB3_TAGS["success_rate"])]


def test_metrics_callback_counts_outcomes():
    cb = EpisodeMetricsCallback(window=3)
    records = {}

    class Logger:
        def record(self, key, value):
            records[key] = value

    cb.model = SimpleNamespace(logger=Logger())
    for r, length, success, collision in [
        (0.9, 1, True, False),
        (-1.0, 2, False, True),
        (-0.5, 5, False, False),
        (0.8, 2, True, False),
    ]:
        cb.locals = {
            "dones": [True],
            "infos": [{"episode": {"r": r, "l": length}, "is_success": success, "collision": collision}],
        }
        cb._on_step()
    assert records == {TAGS["collision_rate"]: pytest.approx(1 / 3)}  # the last 3 episodes: one collision


def test_evaluation_of_always_stay_is_collision_free_and_never_solves():
    score = evaluate_conflict(stay_actor, 3, 50, seed=0, max_steps=5)
    assert score.collision_free == 1.0 and score.solved == 0.0
    assert score.mean_return == pytest.approx(-0.5)
    assert score.mean_gap == pytest.approx(score.mean_optimal_return + 0.5)


def test_evaluation_is_seeded():
    model = DQN(ConflictPolicy, gym.make("CADQN-Conflict-v0"), seed=0)
    actor = SB3Actor(model)
    assert evaluate_conflict(actor, 2, 40, seed=7) == evaluate_conflict(actor, 2, 40, seed=7)


def test_conflict_free_evaluation_of_a_shortest_path_walker_is_perfect():
    from cadqn_sb3.core import MOVES

    def walker(states, masks):
        # sign state: step along x first when allowed, else along y
        sx, sy = states[0]
        for a, (dx, dy) in enumerate(MOVES[:4]):
            if masks[0, a] and ((dx != 0 and dx == sx) or (dy != 0 and dy == sy)):
                return np.array([a])
        return np.array([4])

    score = evaluate_conflict_free(walker, 200, seed=0, n_masked=0)
    assert score.reached == 1.0 and score.mean_path_ratio == pytest.approx(1.0)


def test_solver_plan_is_what_default_teammates_play():
    env = gym.make("CADQN-Conflict-v0", n_robots=4)
    env.reset(seed=11)
    u = env.unwrapped
    plan = optimal_joint_action(u.game.config, u.game.instance.goals)
    expected = [plan[i] for i in range(4) if i != u.robot]
    assert u._teammate_actions().tolist() == expected


def _filled_buffer(n_steps, rewards, dones, timeouts=None, gamma=0.5):
    env = gym.make("CADQN-Conflict-v0")
    buf = MaskedDictReplayBuffer(32, env.observation_space, env.action_space, n_envs=1, n_steps=n_steps, gamma=gamma)
    timeouts = timeouts or [False] * len(rewards)
    for t, (r, d, to) in enumerate(zip(rewards, dones, timeouts, strict=True)):
        obs = {"state": np.full((1, 12), t / 100, np.float32), "action_mask": np.ones((1, 5), np.int8)}
        nxt = {"state": np.full((1, 12), (t + 1) / 100, np.float32), "action_mask": np.ones((1, 5), np.int8)}
        buf.add(obs, nxt, np.array([0]), np.array([r]), np.array([d]), [{"TimeLimit.truncated": to}])
    return buf


def test_n_step_returns_sum_discounted_rewards_up_to_termination():
    buf = _filled_buffer(3, rewards=[1.0, 2.0, 4.0, 8.0, 16.0], dones=[False, False, True, False, False])
    s = buf._get_samples(np.array([0, 1, 2, 3]))
    # from 0: 1 + .5*2 + .25*4, episode ends at 2 -> no bootstrap
    # from 1: 2 + .5*4 (ends at 2); from 2: 4 (ends); from 3: 8 + .5*16, then the newest
    # transition is treated as truncated -> bootstrap with gamma**2 from next obs of 4
    assert s.rewards.flatten().tolist() == pytest.approx([3.0, 4.0, 4.0, 16.0])
    assert s.dones.flatten().tolist() == [1.0, 1.0, 1.0, 0.0]
    assert s.discounts.flatten().tolist() == pytest.approx([0.125, 0.25, 0.5, 0.25])
    assert s.next_observations["state"][:, 0].tolist() == pytest.approx([0.03, 0.03, 0.03, 0.05])


def test_n_step_truncation_bootstraps():
    buf = _filled_buffer(
        4,
        rewards=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        dones=[False, True, False, False, False, False],
        timeouts=[False, True, False, False, False, False],
    )
    s = buf._get_samples(np.array([0]))
    assert s.rewards.item() == pytest.approx(1.5) and s.dones.item() == 0.0 and s.discounts.item() == pytest.approx(0.25)


def test_one_step_buffer_is_plain_dict_replay():
    buf = _filled_buffer(1, rewards=[1.0, 2.0], dones=[False, False])
    s = buf._get_samples(np.array([0]))
    assert s.rewards.item() == 1.0 and s.discounts is None


def test_n_steps_must_be_positive():
    env = gym.make("CADQN-Conflict-v0")
    with pytest.raises(ValueError, match="n_steps"):
        MaskedDictReplayBuffer(8, env.observation_space, env.action_space, n_steps=0)


def test_self_play_gives_eval_envs_greedy_live_teammates():
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.env_util import make_vec_env

    eval_env = make_vec_env("CADQN-Conflict-v0", n_envs=1, env_kwargs={"n_robots": 3})
    model = DQN(ConflictPolicy, gym.make("CADQN-Conflict-v0", n_robots=3), learning_starts=0, seed=0)
    model.learn(30, callback=[SelfPlayCallback(), EvalCallback(eval_env, eval_freq=10, n_eval_episodes=2)])
    teammates = eval_env.envs[0].unwrapped.teammate_policy
    assert isinstance(teammates, LiveNetworkTeammates) and teammates.model is model and not teammates.explore


def _self_play_trajectory(batched: bool, steps: int = 150) -> list:
    """Configs of 4 seeded envs over ``steps`` steps with fixed presented actions, the
    teammates on one fresh network at ε = 0.5, per env or batched (SelfPlayVecEnv)."""
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("CADQN-Conflict-v0", n_envs=4, seed=5, env_kwargs={"n_robots": [2, 3, 4], "render_mode": None})
    if batched:
        venv = SelfPlayVecEnv(venv)
    model = DQN(ConflictPolicy, venv, seed=0)
    model.exploration_rate = 0.5
    teammates = LiveNetworkTeammates(model, explore=True, seed=1)
    venv.env_method("set_teammate_policy", teammates)
    if batched:
        venv.set_teammate_policy(teammates)
    venv.reset()
    rng = np.random.default_rng(2)
    games = [env.unwrapped for env in venv.unwrapped.envs]
    trajectory = []
    for _ in range(steps):
        _, rewards, dones, _ = venv.step(rng.integers(0, 5, size=4))
        trajectory.append(([g.game.config for g in games], rewards.tolist(), dones.tolist()))
    return trajectory


def test_batched_teammates_play_what_each_env_plays_alone():
    assert _self_play_trajectory(batched=True) == _self_play_trajectory(batched=False)


def test_self_play_callback_hands_the_network_to_the_batching_wrapper():
    from stable_baselines3.common.env_util import make_vec_env

    venv = SelfPlayVecEnv(make_vec_env("CADQN-Conflict-v0", n_envs=3, env_kwargs={"n_robots": 3}))
    model = DQN(ConflictPolicy, venv, learning_starts=0, train_freq=1, seed=0)
    played = []
    venv._play_teammates = lambda original=venv._play_teammates: played.append(1) or original()
    model.learn(30, callback=SelfPlayCallback())
    assert isinstance(venv.teammates, LiveNetworkTeammates) and venv.teammates.model is model
    assert len(played) == 10  # one batched forward pass per step of the 3 envs


def test_batching_wrapper_without_a_network_leaves_the_default_teammates():
    from stable_baselines3.common.env_util import make_vec_env

    venv = SelfPlayVecEnv(make_vec_env("CADQN-Conflict-v0", n_envs=2, seed=0))
    venv.reset()
    for _ in range(10):  # solver teammates, as in rl_zoo3.enjoy
        venv.step(np.full(2, int(Action.STAY)))
    assert venv.teammates is None
