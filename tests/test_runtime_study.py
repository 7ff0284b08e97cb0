"""The runtime targets on the paper's comparison setting, 50 seeded
missions per swarm size with the shipped policies: the same missions
``benchmarks/mission_targets.py`` tabulates. Long: ``pytest -m slow tests/test_runtime_study.py``.

Targets this runtime meets are asserted; the ones it misses are asserted too, marked
``xfail(strict=True)`` with the measured figure, so a change that meets one shows up as
an unexpected pass (docs/benchmarks.md, "Mission targets")."""

import itertools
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


#: The targets' fault setting (benchmarks/mission_targets.py --faults).
FAULTS = dict(noise=3.0, miss_prob=0.3, fail=((0, 30.0),))


@cache
def missions(n_robots: int, safety: bool, faults: bool = False, planner: str = "cadqn", handover: bool = True) -> tuple:
    cfg = replace(
        COMPARISON, n_robots=n_robots, safety=safety, planner=planner, handover=handover, **(FAULTS if faults else {})
    )
    pair = load_policy_pair("extended", "default") if planner == "cadqn" else None
    return tuple(run_mission(cfg, make_planner(planner, pair), seed) for seed in SEEDS)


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
@pytest.mark.xfail(strict=True, reason="missed: 52 / 58 / 63 / 60 % (each robot's lead from its own memory)")
@pytest.mark.parametrize("n_robots", SIZES)
def test_board_mates_agree_on_the_nodes(n_robots):
    pairs = sum(r.diagnostics["board_pairs"] for r in missions(n_robots, False))
    same = sum(r.diagnostics["board_pairs"] * (r.diagnostics["state_agreement_nodes"] or 0) for r in missions(n_robots, False))
    assert same / pairs >= 0.95


MISSED = "missed: measured in docs/benchmarks.md, Mission targets"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="missed: 1.47 / 1.69 / 1.86 / 1.73 times fewer (3 / 6 / 10 / 15 robots)")
@pytest.mark.parametrize("n_robots", SIZES)
def test_the_node_handover_at_least_halves_the_close_pairs_without_the_layer(n_robots):
    with_it = np.mean([r.collisions for r in missions(n_robots, False)])
    without = np.mean([r.collisions for r in missions(n_robots, False, handover=False)])
    assert with_it <= without / (1.5 if n_robots == 3 else 2.0)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=MISSED)
@pytest.mark.parametrize("n_robots", SIZES)
def test_without_the_safety_layer_at_most_005_close_pairs_per_mission(n_robots):
    assert np.mean([r.collisions for r in missions(n_robots, False)]) <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize("safety", [False, True])
@pytest.mark.parametrize("n_robots", SIZES)
def test_every_mission_completes(n_robots, safety):
    assert all(r.success for r in missions(n_robots, safety))


@pytest.mark.slow
@pytest.mark.parametrize("n_robots", SIZES)
def test_the_safety_layer_changes_at_most_10_percent_of_robot_steps(n_robots):
    rs = missions(n_robots, True)
    assert sum(r.interventions for r in rs) / sum(r.robot_steps for r in rs) <= 0.10


@pytest.mark.slow
@pytest.mark.parametrize(
    "safety",
    [
        False,
        pytest.param(
            True,
            marks=pytest.mark.xfail(strict=True, reason=MISSED + " (98 % with 6: the last target under the failed robot)"),
        ),
    ],
)
def test_with_faults_every_6_robot_mission_completes(safety):
    assert all(r.success for r in missions(6, safety, faults=True))


@pytest.mark.slow
@pytest.mark.parametrize("safety", [False, True])
def test_with_faults_at_least_95_percent_of_15_robot_missions_complete(safety):
    assert np.mean([r.success for r in missions(15, safety, faults=True)]) >= 0.95


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=MISSED)
def test_cadqn_is_at_least_as_fast_as_the_coalition_with_3_robots():
    assert np.mean([r.time for r in missions(3, True)]) <= np.mean([r.time for r in missions(3, True, planner="coalition")])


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
    assert all(a > b for a, b in itertools.pairwise(means))
