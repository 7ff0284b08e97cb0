"""Exact self-play scoring, best-response search and the fine-tune command."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DQN

import cadqn_sb3  # noqa: F401
from cadqn_sb3.core import CLOCKWISE, conflict_states
from cadqn_sb3.envs.conflict_board import NODE_MASK
from cadqn_sb3.envs.conflict_game import COLLISION_REWARD
from cadqn_sb3.policies import ConflictPolicy
from cadqn_sb3.training.best_response import BestResponseSearch
from cadqn_sb3.training.evaluation import SB3Actor, evaluate_conflict
from cadqn_sb3.training.exact_play import (
    ExactGames,
    decisions_of,
    episode_returns,
    states_of,
)
from cadqn_sb3.training.fine_tune import FineTuneConfig, fine_tune, network_q


@pytest.fixture(scope="module")
def two_robots():
    return ExactGames("paper", counts=(2,))


def untrained_model(obs_mode="paper", seed=0):
    return DQN(ConflictPolicy, gym.make("CADQN-Conflict-v0", n_robots=2, obs_mode=obs_mode), seed=seed, device="cpu")


def exact_objective(games, actions, collision_reward):
    means = []
    for n, table in games.tables.items():
        _, outcome, steps = games.trajectories(actions, n)
        means.append(table.weight @ episode_returns(outcome, steps, collision_reward))
    return float(np.mean(means))


@pytest.mark.parametrize("n", [2, 3])
def test_vectorised_states_are_the_core_encoding_on_every_placement(n):
    games = ExactGames("paper", counts=(n,))
    table = games.tables[n]
    rng = np.random.default_rng(n)
    for s in rng.choice(len(table.decision), 300, replace=False):
        nodes = table.configs[table.state_placement[s]]
        targets = table.targets[table.state_tuple[s]]
        expected = conflict_states(CLOCKWISE[nodes], targets)
        got = states_of(nodes[None], targets[None])[0]
        assert np.array_equal(got, expected)
        # and the decision keys point back at those inputs and corners
        assert np.array_equal(games.inputs[games.decision_input[table.decision[s]]], expected)
        assert games.decision_corner[table.decision[s]].tolist() == nodes.tolist()


def test_start_weights_are_the_instance_distribution(two_robots):
    table = two_robots.tables[2]
    assert table.weight.sum() == pytest.approx(1.0)
    stay = np.full(two_robots.n_decisions, 4)
    score = two_robots.score(stay, 2)
    assert (score.collision_free, score.solved, score.mean_return) == (pytest.approx(1.0), 0.0, pytest.approx(-2.0))


@pytest.mark.slow
@pytest.mark.parametrize("obs_mode", ["paper", "extended"])
def test_exact_scores_agree_with_cadqn_evaluate_on_random_instances(obs_mode):
    games = ExactGames(obs_mode, counts=(2, 3))
    model = untrained_model(obs_mode, seed=4)
    actions = decisions_of(games, network_q(model.policy.q_net.q_net, games.inputs))
    for n in (2, 3):
        exact = games.score(actions, n)
        sampled = evaluate_conflict(SB3Actor(model), n, episodes=3000, seed=1)
        for key in ("collision_free", "solved"):
            p = getattr(exact, key)
            assert abs(getattr(sampled, key) - p) <= 4 * np.sqrt(p * (1 - p) / 3000) + 1e-9, (n, key)
        assert sampled.mean_optimal_return == pytest.approx(exact.mean_optimal_return, abs=0.01)
        assert sampled.mean_return == pytest.approx(exact.mean_return, abs=0.08)


def test_masked_argmax_reads_only_available_actions(two_robots):
    q = np.tile(np.arange(5.0), (len(two_robots.inputs), 1))  # STAY best, then DOWN, RIGHT...
    actions = decisions_of(two_robots, q)
    assert (actions == 4).all()
    q[:, 4] = -10.0
    actions = decisions_of(two_robots, q)
    assert NODE_MASK[two_robots.decision_corner, actions].all() and (actions != 4).all()


@pytest.mark.parametrize("collision_reward", [COLLISION_REWARD, -10.0])
def test_search_bookkeeping_matches_a_fresh_exact_score_and_never_gets_worse(two_robots, collision_reward):
    rng = np.random.default_rng(0)
    start = decisions_of(two_robots, rng.normal(size=(len(two_robots.inputs), 5)))
    search = BestResponseSearch(two_robots, start, collision_reward)
    objectives = [search.objective()]
    for _ in range(3):
        search.sweep(rng)
        objectives.append(search.objective())
        assert search.objective() == pytest.approx(exact_objective(two_robots, search.actions, collision_reward))
    assert objectives == sorted(objectives) and objectives[-1] > objectives[0] + 0.5


@pytest.mark.slow
def test_search_from_a_policy_at_its_fixed_point_changes_nothing(two_robots):
    rng = np.random.default_rng(1)
    search = BestResponseSearch(two_robots, decisions_of(two_robots, rng.normal(size=(len(two_robots.inputs), 5))))
    while search.sweep(rng):
        pass
    again = BestResponseSearch(two_robots, search.actions)
    assert again.sweep(np.random.default_rng(2)) == 0
    assert np.array_equal(again.actions, search.actions)


@pytest.mark.slow
def test_fine_tune_makes_the_network_play_the_improved_policy(two_robots):
    model = untrained_model()
    q_net = model.policy.q_net.q_net
    before = two_robots.score(decisions_of(two_robots, network_q(q_net, two_robots.inputs)), 2)
    records = fine_tune(model, FineTuneConfig(counts=(2,), rounds=2), two_robots, progress=False)
    after = two_robots.score(decisions_of(two_robots, network_q(q_net, two_robots.inputs)), 2)
    assert records[-1].fit_misses == 0
    assert after.mean_return == pytest.approx(records[-1].scores[0]["mean_return"])
    assert after.mean_return > before.mean_return + 0.5 and after.solved > 0.9
    # the target network is the trained one, as after a DQN target sync
    for p, q in zip(model.policy.q_net.parameters(), model.policy.q_net_target.parameters(), strict=True):
        assert th.equal(p, q)


@pytest.mark.slow
def test_fine_tune_is_seeded(two_robots):
    weights = []
    for _ in range(2):
        model = untrained_model(seed=5)
        fine_tune(model, FineTuneConfig(counts=(2,), rounds=1, restarts=2, max_sweeps=2, seed=3), two_robots, progress=False)
        weights.append(th.cat([p.flatten() for p in model.policy.q_net.parameters()]))
    assert th.equal(weights[0], weights[1])


def run_command(*args):
    return subprocess.run(
        [sys.executable, "-m", "cadqn_sb3.training.fine_tune", *args], capture_output=True, text=True, timeout=600, check=False
    )


def test_command_writes_a_loadable_checkpoint_and_its_record(tmp_path):
    untrained_model().save(tmp_path / "start.zip")
    out = run_command(
        str(tmp_path / "start.zip"),
        "-f",
        str(tmp_path / "tuned"),
        "--max-sweeps",
        "1",
        "--restarts",
        "1",
        "--rounds",
        "1",
        "--fit-steps",
        "50",
        "--no-progress",
    )
    assert out.returncode == 0, out.stderr[-3000:]
    model = DQN.load(tmp_path / "tuned" / "best_model.zip", device="cpu")
    assert isinstance(model.policy, ConflictPolicy)
    report = json.loads((tmp_path / "tuned" / "fine_tune.json").read_text())
    assert report["obs_mode"] == "paper" and report["config"]["max_sweeps"] == 1
    assert [s["n_robots"] for s in report["rounds"][0]["scores"]] == [2, 3, 4]


@pytest.mark.parametrize(
    "args, words",
    [
        (["missing.zip", "-f", "out"], "checkpoint not found"),
        (["{model}", "-f", "out", "--rounds", "0"], "--rounds must be >= 1"),
        (["{model}", "-f", "out", "--collision-reward", "1"], "--collision-reward < 0"),
    ],
)
def test_command_bad_input_is_one_line_and_exit_2(tmp_path, args, words):
    untrained_model().save(tmp_path / "m.zip")
    out = run_command(*[a.format(model=tmp_path / "m.zip") for a in args])
    assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr
