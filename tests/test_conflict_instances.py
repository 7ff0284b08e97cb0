"""Random, always-solvable conflict-game instances: the generator, its documented
distribution, the optimal return, and instance validation."""

from collections import Counter
from itertools import product

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from cadqn_sb3.core import CLOCKWISE
from cadqn_sb3.envs.conflict_board import configurations, optimal_joint_action, steps_to_goal
from cadqn_sb3.envs.conflict_game import ConflictGame
from cadqn_sb3.envs.conflict_instances import (
    TARGET_COORDS,
    ConflictInstance,
    goal_choices,
    goal_node,
    optimal_return,
    sample_instance,
    targets_for_goal,
)

ROBOT_COUNTS = (2, 3, 4)
NEIGHBOURHOOD = list(product(range(-1, 3), repeat=2))
# Generous: the draws are seeded, so this only guards against a seed that happens to be unlucky.
P_MIN = 1e-4


def nearest_board_node(target):
    """Index of the board node at the smallest Euclidean distance, asserting it is unique."""
    d = np.linalg.norm(CLOCKWISE - np.asarray(target), axis=1)
    best = np.flatnonzero(d == d.min())
    assert len(best) == 1, f"tie at {target}"
    return int(best[0])


def draws(n, count, seed):
    rng = np.random.default_rng(seed)
    return [sample_instance(rng, n) for _ in range(count)]


# -- neighbourhood and goal nodes ----------------------------------------------------------


def test_targets_lie_in_the_4x4_neighbourhood_around_the_board():
    assert TARGET_COORDS == (-1, 0, 1, 2)


@pytest.mark.parametrize("target", NEIGHBOURHOOD)
def test_goal_node_is_the_unique_nearest_board_node(target):
    assert goal_node(target) == nearest_board_node(target)
    assert goal_node(np.array(target)) == goal_node(target)


@pytest.mark.parametrize("goal", range(4))
def test_targets_for_goal_are_the_four_neighbourhood_nodes_nearest_it(goal):
    expected = {t for t in NEIGHBOURHOOD if nearest_board_node(t) == goal}
    assert len(targets_for_goal(goal)) == 4
    assert set(targets_for_goal(goal)) == expected
    assert tuple(int(c) for c in CLOCKWISE[goal]) in targets_for_goal(goal)


def test_targets_for_goal_literal():
    assert set(targets_for_goal(0)) == {(-1, -1), (0, -1), (-1, 0), (0, 0)}
    assert set(targets_for_goal(2)) == {(1, 1), (2, 1), (1, 2), (2, 2)}


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_goal_choices_are_the_reachable_configurations_except_the_start(n):
    for start in configurations(n):
        choices = goal_choices(start)
        assert start not in choices
        assert len(choices) == len(set(choices)) == {2: 11, 3: 11, 4: 3}[n]
        assert all(steps_to_goal(start, g) for g in choices)  # reachable and >= 1 step
        unreachable = [c for c in configurations(n) if c != start and c not in choices]
        assert all(steps_to_goal(start, c) is None for c in unreachable)


# -- the generator -------------------------------------------------------------------------


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_sampled_instances_are_legal_solvable_and_unsolved(n):
    for inst in draws(n, 1000, seed=n):
        inst.validate()
        assert inst.n_robots == n
        assert len(set(inst.start)) == n
        assert len(set(inst.goals)) == n
        assert all(t in NEIGHBOURHOOD for t in inst.targets)
        assert inst.goals == tuple(nearest_board_node(t) for t in inst.targets)
        assert inst.start != inst.goals
        assert steps_to_goal(inst.start, inst.goals) >= 1


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(ROBOT_COUNTS))
def test_every_sampled_instance_is_solvable(seed, n):
    inst = sample_instance(np.random.default_rng(seed), n)
    inst.validate()
    assert steps_to_goal(inst.start, inst.goals) >= 1


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_sample_instance_is_a_function_of_the_generator_state(n):
    assert draws(n, 50, seed=7) == draws(n, 50, seed=7)
    assert draws(n, 50, seed=7) != draws(n, 50, seed=8)


@pytest.mark.parametrize("n", [0, 1, 5, -2])
def test_sample_instance_rejects_robot_counts_outside_2_to_4(n):
    with pytest.raises(ValueError, match="n_robots"):
        sample_instance(np.random.default_rng(0), n)


# -- the documented distribution -----------------------------------------------------------


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_start_placements_are_uniform(n):
    starts = configurations(n)
    counts = Counter(inst.start for inst in draws(n, 3000, seed=100 + n))
    assert set(counts) == set(starts)
    assert stats.chisquare([counts[s] for s in starts]).pvalue > P_MIN


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_goal_configurations_are_uniform_among_goal_choices_of_the_start(n):
    sample = draws(n, 6000, seed=200 + n)
    counts = Counter((inst.start, inst.goals) for inst in sample)
    starts = Counter(inst.start for inst in sample)
    cells = [(s, g) for s in configurations(n) for g in goal_choices(s)]
    assert set(counts) <= set(cells)
    observed = [counts[c] for c in cells]
    expected = [starts[s] / len(goal_choices(s)) for s, _ in cells]
    # The start marginals come from the data: one degree of freedom fewer per start.
    assert stats.chisquare(observed, expected, ddof=len(configurations(n)) - 1).pvalue > P_MIN


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_targets_are_uniform_among_targets_for_goal(n):
    pairs = Counter((g, t) for inst in draws(n, 2000, seed=300 + n) for g, t in zip(inst.goals, inst.targets, strict=True))
    goals = Counter()
    for (g, _), c in pairs.items():
        goals[g] += c
    cells = [(g, t) for g in range(4) for t in targets_for_goal(g)]
    assert set(pairs) <= set(cells)
    observed = [pairs[c] for c in cells]
    expected = [goals[g] / len(targets_for_goal(g)) for g, _ in cells]
    assert stats.chisquare(observed, expected, ddof=3).pvalue > P_MIN


def test_a_lopsided_distribution_would_fail_the_chi_square_check():
    # Guards the tests above against being unable to fail: a goal choice biased towards
    # its first option must be rejected at the same threshold with the same sample size.
    rng = np.random.default_rng(0)
    observed = np.bincount(np.minimum(rng.integers(0, 12, size=6000), 10), minlength=11)
    assert stats.chisquare(observed).pvalue < P_MIN


# -- optimal return ------------------------------------------------------------------------

PAPER_EXAMPLE = ConflictInstance(start=(0, 1), targets=((1, -1), (0, 1)))


@pytest.mark.parametrize(
    "inst, steps",
    [
        (PAPER_EXAMPLE, 2),  # R1 follows into R2's node as R2 goes round the other way
        (ConflictInstance(start=(0, 1), targets=((1, 0), (2, 2))), 1),
        (ConflictInstance(start=(0, 1), targets=((1, 0), (0, 0))), 3),  # swapping: go round
        (ConflictInstance(start=(0, 1, 2, 3), targets=((1, 1), (0, 1), (0, 0), (1, 0))), 2),
    ],
)
def test_optimal_return_is_one_minus_a_tenth_per_step(inst, steps):
    inst.validate()
    assert steps_to_goal(inst.start, inst.goals) == steps
    assert optimal_return(inst) == pytest.approx(1 - 0.1 * steps)
    assert optimal_return(inst) == pytest.approx(0.9 - 0.1 * (steps - 1))


def test_optimal_return_uses_the_given_penalty_and_bonus():
    assert optimal_return(PAPER_EXAMPLE, step_penalty=0.2, success_bonus=2.0) == pytest.approx(2.0 - 0.2 * 2)


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_optimal_return_is_at_most_the_papers_0_9(n):
    assert max(optimal_return(inst) for inst in draws(n, 500, seed=400 + n)) <= 0.9 + 1e-12


@pytest.mark.parametrize("n", ROBOT_COUNTS)
def test_optimal_return_is_what_the_solver_earns_in_the_game(n):
    game = ConflictGame(n)
    for inst in draws(n, 100, seed=500 + n):
        game.reset(options={"instance": inst})
        total, done = 0.0, False
        while not done:
            plan = optimal_joint_action(game.config, inst.goals)
            _, rewards, terms, truncs, _ = game.step(dict(zip(game.agents, plan, strict=True)))
            total += rewards["robot_0"]
            done = terms["robot_0"] or truncs["robot_0"]
        assert terms["robot_0"]
        assert total == pytest.approx(optimal_return(inst))


def test_optimal_return_rejects_an_unsolvable_instance():
    reversed_order = ConflictInstance(start=(0, 1, 2), targets=((0, 0), (1, 1), (1, 0)))
    with pytest.raises(ValueError, match="unsolvable"):
        optimal_return(reversed_order)


# -- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "start, targets, match",
    [
        pytest.param((0,), ((1, 1),), "n_robots", id="one-robot"),
        pytest.param((0, 1, 2, 3, 0), ((0, 0),) * 5, "n_robots", id="five-robots"),
        pytest.param((0, 1), ((1, 1),), "target", id="too-few-targets"),
        pytest.param((0, 1), ((1, 1), (0, 1), (1, 0)), "target", id="too-many-targets"),
        pytest.param((0, 0), ((1, 1), (0, 1)), "start", id="shared-start-node"),
        pytest.param((0, 4), ((1, 1), (0, 1)), "start", id="start-node-off-board"),
        pytest.param((-1, 1), ((1, 1), (0, 1)), "start", id="negative-start-node"),
        pytest.param((0, 1), ((3, 0), (0, 1)), "targets", id="target-beyond-the-ring"),
        pytest.param((0, 1), ((1, 1), (-2, 1)), "targets", id="target-beyond-the-ring-negative"),
        pytest.param((0, 1), ((0, 0), (-1, -1)), "goal", id="shared-goal-node"),
        pytest.param((0, 1, 2), ((0, 0), (1, 1), (1, 0)), "unreachable", id="reversed-cyclic-order"),
        pytest.param((0, 1, 2, 3), ((1, 0), (0, 0), (1, 1), (0, 1)), "unreachable", id="four-robot-swap"),
    ],
)
def test_validate_rejects_bad_instances(start, targets, match):
    with pytest.raises(ValueError, match=match):
        ConflictInstance(start=start, targets=targets).validate()


def test_validate_rejects_an_instance_that_is_already_solved():
    with pytest.raises(ValueError):
        ConflictInstance(start=(0, 1), targets=((0, 0), (1, 0))).validate()


def test_validate_accepts_the_paper_example():
    PAPER_EXAMPLE.validate()
    assert PAPER_EXAMPLE.goals == (1, 3)
    assert PAPER_EXAMPLE.n_robots == 2


def test_instances_are_immutable_and_hashable():
    with pytest.raises(AttributeError):
        PAPER_EXAMPLE.start = (1, 0)
    assert hash(PAPER_EXAMPLE) == hash(ConflictInstance(start=(0, 1), targets=((1, -1), (0, 1))))
