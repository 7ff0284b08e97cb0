"""The coalition baseline in a whole mission: same world and kinematics as CA-DQN
(``planner="coalition"``), sequential MRT visits by distinct robots, counted messages,
seeds, and ``cadqn mission --planner coalition``."""

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig, run_mission
from doubles import greedy_pair

ALL_MRT = MissionConfig(
    n_robots=4, n_targets=5, mrt_share=1.0, mrt_need=3, area=(50.0, 50.0), time_limit=120.0, planner="coalition"
)


@pytest.fixture(scope="module")
def result():
    return run_mission(ALL_MRT, make_planner(ALL_MRT.planner, greedy_pair()), seed=3)


def test_a_coalition_mission_completes_without_collisions_and_counts_its_messages(result):
    assert result.success and result.collisions == 0 and result.min_separation >= ALL_MRT.safety_distance
    # at least, per target: one request, the responses of the two other members, one invitation
    assert result.messages >= 4 * ALL_MRT.n_targets
    assert result.summary()["messages"] == result.messages and result.summary()["config"]["planner"] == "coalition"
    assert "conflict_decisions" not in result.summary()["diagnostics"]


def test_every_mrt_is_visited_in_sequence_by_distinct_robots(result):
    for j, need in enumerate(result.trace.initial_need):
        visits = [(t, i) for t, jj, i in result.visits if jj == j]
        assert need == 3 and len(visits) == 3
        assert len({i for _, i in visits}) == 3
        assert [t for t, _ in visits] == sorted(t for t, _ in visits)


def test_same_seed_same_coalition_mission():
    a = run_mission(
        replace(ALL_MRT, time_limit=20.0), make_planner(replace(ALL_MRT, time_limit=20.0).planner, greedy_pair()), seed=5
    )
    b = run_mission(
        replace(ALL_MRT, time_limit=20.0), make_planner(replace(ALL_MRT, time_limit=20.0).planner, greedy_pair()), seed=5
    )
    np.testing.assert_array_equal(a.trace.robots, b.trace.robots)
    assert a.messages == b.messages


def test_the_planners_face_the_same_world_and_only_the_coalition_talks():
    cadqn = run_mission(
        replace(ALL_MRT, planner="cadqn", time_limit=5.0),
        make_planner(replace(ALL_MRT, planner="cadqn", time_limit=5.0).planner, greedy_pair()),
        seed=4,
    )
    coalition = run_mission(
        replace(ALL_MRT, time_limit=5.0), make_planner(replace(ALL_MRT, time_limit=5.0).planner, greedy_pair()), seed=4
    )
    np.testing.assert_array_equal(cadqn.trace.targets, coalition.trace.targets)
    np.testing.assert_array_equal(cadqn.trace.robots[0], coalition.trace.robots[0])
    assert cadqn.messages == 0


def test_an_unknown_planner_names_the_valid_ones():
    with pytest.raises(ValueError, match=r"planner must be one of \('cadqn', 'coalition'\), got 'x'"):
        make_planner("x")


def test_cadqn_mission_planner_coalition_prints_its_messages():
    args = ["--planner", "coalition", "--robots", "3", "--targets", "4", "--area", "50", "50", "--time-limit", "60"]
    out = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3.cli", "mission", *args], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "planner coalition" in out.stdout and "success: True" in out.stdout
    messages = int(out.stdout.split("messages: ")[1].split()[0])
    assert messages > 0
    bad = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3.cli", "mission", "--planner", "x"], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and "--planner" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
