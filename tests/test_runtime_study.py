"""The runtime targets on the paper's comparison setting (SPEC section 9), 50 seeded
missions per swarm size with the shipped policies: the same missions
``benchmarks/mission_targets.py`` tabulates. Long: ``pytest -m slow tests/test_runtime_study.py``.

Targets this runtime meets are asserted; the ones it misses are asserted too, marked
``xfail(strict=True)`` with the measured figure, so a change that meets one shows up as
an unexpected pass (docs/runtime.md, "Measured results")."""

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig, run_mission
from cadqn_sb3.runtime.policies import load_policy_pair

SEEDS = range(50)
SIZES = [3, 6, 10, 15]
COMPARISON = MissionConfig(area=(90.0, 90.0), n_targets=15, r_global=20.0, swarm_radius=15.0, time_limit=300.0)


@cache
def missions(n_robots: int, safety: bool) -> tuple:
    cfg = replace(COMPARISON, n_robots=n_robots, safety=safety)
    pair = load_policy_pair("extended", "default")
    return tuple(run_mission(cfg, make_planner("cadqn", pair), seed) for seed in SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("n_robots", SIZES)
def test_with_the_safety_layer_no_pair_comes_closer_than_2_m(n_robots):
    assert sum(r.collisions for r in missions(n_robots, True)) == 0


@pytest.mark.slow
@pytest.mark.parametrize("safety", [False, True])
@pytest.mark.parametrize("n_robots", SIZES)
def test_every_robot_stays_in_its_box_and_the_area_at_every_step(n_robots, safety):
    for r in missions(n_robots, safety):
        assert r.containment["box_violations"] == 0 and r.containment["area_violations"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("n_robots", SIZES)
def test_board_mates_agree_on_the_nodes(n_robots):
    pairs = sum(r.diagnostics["board_pairs"] for r in missions(n_robots, False))
    same = sum(r.diagnostics["board_pairs"] * (r.diagnostics["state_agreement_nodes"] or 0) for r in missions(n_robots, False))
    assert same / pairs >= 0.95


MISSED = "missed: measured in docs/runtime.md, Measured results"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=MISSED)
@pytest.mark.parametrize("n_robots", SIZES)
def test_without_the_safety_layer_at_most_005_close_pairs_per_mission(n_robots):
    assert np.mean([r.collisions for r in missions(n_robots, False)]) <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize("n_robots", [3, 6, 10, pytest.param(15, marks=pytest.mark.xfail(strict=True, reason=MISSED + " (98 %)"))])
def test_every_mission_completes_without_the_safety_layer(n_robots):
    assert all(r.success for r in missions(n_robots, False))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=MISSED)
@pytest.mark.parametrize("n_robots", SIZES)
def test_board_mates_agree_on_the_goal_signs(n_robots):
    rs = missions(n_robots, False)
    pairs = sum(r.diagnostics["board_pairs"] for r in rs)
    same = sum(r.diagnostics["board_pairs"] * (r.diagnostics["state_agreement_signs"] or 0) for r in rs)
    assert same / pairs >= 0.95


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=MISSED)
def test_mission_time_falls_with_swarm_size():
    means = [np.mean([r.time for r in missions(n, False)]) for n in SIZES]
    assert all(a > b for a, b in zip(means, means[1:]))
