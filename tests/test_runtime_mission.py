"""Whole missions with the test double: completion, no collisions, MRT sequencing,
determinism across processes, failures, noise, the numpy-only import, bad options."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig, PolicyPair, run_mission
from doubles import GreedyPolicy, greedy_pair

TESTS = Path(__file__).resolve().parent
SMALL = MissionConfig(n_robots=3, n_targets=5, area=(50.0, 50.0), time_limit=120.0)


@pytest.fixture(scope="module")
def small_result():
    return run_mission(SMALL, make_planner(SMALL.planner, greedy_pair()), seed=1)


def test_a_small_mission_completes_without_collisions(small_result):
    r = small_result
    assert r.success and r.completion_time is not None and r.completion_time <= SMALL.time_limit
    assert r.collisions == 0 and r.min_separation >= SMALL.safety_distance
    assert np.isfinite(r.neutralised_at).all() and r.completion_time == pytest.approx(np.nanmax(r.neutralised_at))
    assert r.messages == 0
    assert r.distance.shape == (3,) and (r.distance > 0).all()
    assert r.trace.robots.shape[1:] == (3, 2) and len(r.trace.t) == len(r.trace.hale)


def test_every_visit_is_by_a_distinct_robot_in_order(small_result):
    r = small_result
    for j, need in enumerate(r.trace.initial_need):
        visits = [(t, i) for t, jj, i in r.visits if jj == j]
        assert len(visits) == need  # exactly L_j visits
        assert len({i for _, i in visits}) == len(visits)  # no robot hits a target twice
        assert [t for t, _ in visits] == sorted(t for t, _ in visits)  # in sequence
        assert r.neutralised_at[j] == visits[-1][0]


def test_summary_is_json_ready(small_result):
    s = json.loads(json.dumps(small_result.summary()))
    assert s["success"] and s["collisions"] == 0 and s["messages"] == 0
    assert len(s["neutralised_at_s"]) == SMALL.n_targets


def test_same_seed_same_trajectory_and_different_seed_differs(small_result):
    again = run_mission(SMALL, make_planner(SMALL.planner, greedy_pair()), seed=1)
    np.testing.assert_array_equal(again.trace.robots, small_result.trace.robots)
    other = run_mission(replace(SMALL, time_limit=5.0), make_planner("cadqn", greedy_pair()), seed=2)
    assert not np.array_equal(other.trace.targets, small_result.trace.targets)


MISSION_SCRIPT = """
import hashlib, sys
sys.path.insert(0, {tests!r})
from doubles import greedy_pair
from cadqn_sb3.runtime import MissionConfig, run_mission
from cadqn_sb3.planners import make_planner
config = MissionConfig(n_robots=3, n_targets=5, area=(50.0, 50.0), time_limit=30.0, noise=1.0, miss_prob=0.1)
r = run_mission(config, make_planner("cadqn", greedy_pair()), seed=7)
print(hashlib.sha256(r.trace.robots.tobytes()).hexdigest())
print(sorted(m for m in ("torch", "stable_baselines3", "gymnasium") if m in sys.modules))
"""

BLOCKER = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("torch", "stable_baselines3", "gymnasium"):
            raise ImportError(f"{name} is not installed on this robot")
sys.meta_path.insert(0, Block())
"""


def _run(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return out.stdout.split("\n")


def test_same_seed_same_trajectory_across_processes():
    code = MISSION_SCRIPT.format(tests=str(TESTS))
    assert _run(code)[0] == _run(code)[0]


def test_the_runtime_needs_no_torch_sb3_or_gymnasium():
    """Importing the runtime and running a mission imports none of them; with them made
    unimportable (a robot computer) the mission runs just the same. (``import cadqn_sb3``
    itself registers the Gymnasium envs when Gymnasium is installed, so the plain run
    only checks torch and SB3.)"""
    code = MISSION_SCRIPT.format(tests=str(TESTS))
    plain = _run(code)
    assert "torch" not in plain[1] and "stable_baselines3" not in plain[1]
    blocked = _run(BLOCKER + code)
    assert blocked[0] == plain[0] and blocked[1] == "[]"


def test_a_failed_robot_stops_and_the_others_finish():
    cfg = replace(SMALL, n_robots=4, fail=((2, 10.0),))
    r = run_mission(cfg, make_planner(cfg.planner, greedy_pair()), seed=1)
    tr = r.trace
    after = tr.t >= 10.0
    assert np.ptp(tr.robots[after, 2], axis=0).max() == 0.0  # robot 2 never moves again
    assert not tr.alive[after, 2].any() and tr.alive[~after, 2].all()
    assert r.failed == [2] and r.success and r.collisions == 0
    assert all(i != 2 for t, _, i in r.visits if t > 10.0)


def test_noise_and_missed_detections_still_complete():
    r = run_mission(replace(SMALL, noise=3.0, miss_prob=0.3), make_planner("cadqn", greedy_pair()), seed=3)
    assert r.success and r.collisions == 0


def test_clustered_heterogeneous_mission_with_resources():
    cfg = replace(
        SMALL, layout="clustered", n_clusters=2, n_resource_types=2, capacity=5, mrt_share=0.4, mrt_need=3, n_robots=4
    )
    r = run_mission(cfg, make_planner(cfg.planner, greedy_pair()), seed=4)
    assert r.success and r.collisions == 0
    assert sum(r.trace.initial_need) == 2 * 3 + 3 * 1


def test_the_papers_spread_search_is_available():
    r = run_mission(replace(SMALL, search="spread", time_limit=20.0), make_planner("cadqn", greedy_pair()), seed=1)
    assert r.collisions == 0 and r.time <= 20.0


def test_policies_for_the_wrong_game_are_refused():
    with pytest.raises(ValueError, match="conflict policy must be a 'conflict' policy"):
        PolicyPair(GreedyPolicy("conflict_free"), GreedyPolicy("conflict_free"))
    with pytest.raises(ValueError, match="conflict-free policy must be"):
        PolicyPair(GreedyPolicy("conflict"), GreedyPolicy("conflict"))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"n_robots": 0}, "n_robots must be an integer >= 1, got 0"),
        ({"n_targets": -2}, "n_targets must be an integer >= 1"),
        ({"mrt_need": 1}, "mrt_need must be an integer >= 2"),
        ({"r_global": 0.0}, "r_global must be a finite number > 0"),
        ({"r_local": float("nan")}, "r_local must be a finite number > 0"),
        ({"mrt_share": 1.5}, "mrt_share must be a finite number >= 0 and <= 1"),
        ({"miss_prob": 1.0}, "miss_prob must be a finite number >= 0 and < 1"),
        ({"area": (90.0, 0.0)}, "area must be two finite lengths > 0 m"),
        ({"layout": "grid"}, "layout must be one of"),
        ({"search": "random"}, "search must be one of"),
        ({"layout": "clustered", "cluster_radius": 50.0}, "cluster_radius must be below half"),
        ({"r_local": 3.0}, "r_local must be >= the safety guard distance"),
        ({"fail": ((3, 1.0),), "n_robots": 3}, "fail: robot must be an index 0..2"),
        ({"fail": ((0, -1.0),)}, "fail: time must be"),
        ({"grid_size": 1}, "grid_size must be an integer >= 2"),
        ({"n_robots": 2, "mrt_need": 3}, "mrt_need must be <= n_robots (2)"),
        ({"n_robots": 2.5}, "n_robots must be an integer"),
        ({"handover": "on"}, "handover must be True or False, got 'on'"),
        ({"safety": 1}, "safety must be True or False, got 1"),
    ],
)
def test_bad_options_are_refused_naming_the_option(changes, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        MissionConfig(**changes)


def test_a_robot_failed_at_the_start_never_acts():
    """Every robot but one failed at 0 s: none of them ever moves or visits a target."""
    cfg = replace(SMALL, n_robots=4, fail=tuple((i, 0.0) for i in range(3)), time_limit=30.0)
    r = run_mission(cfg, make_planner("cadqn", greedy_pair()), seed=2)
    assert all(i == 3 for _, _, i in r.visits)
    assert np.ptp(r.trace.robots[:, :3], axis=0).max() == 0.0


def test_every_robot_stays_inside_its_box_and_the_area(small_result):
    """Checked from the trace alone, every 0.1 s."""
    c = small_result.containment
    assert c["box_violations"] == 0 and c["area_violations"] == 0
    assert small_result.trace.t[1] == pytest.approx(SMALL.dt)


def test_the_summary_reports_the_safety_layer_and_state_agreement(small_result):
    s = small_result.summary()
    assert s["safety_layer"] is True and 0.0 <= s["safety_intervention_share"] <= 1.0
    for key in ("state_agreement_nodes", "state_agreement_signs", "state_agreement_boards", "board_pairs"):
        assert key in s["diagnostics"]
    assert "box_violations" in s


def test_with_the_safety_layer_off_nothing_intervenes():
    r = run_mission(replace(SMALL, safety=False, time_limit=30.0), make_planner("cadqn", greedy_pair()), seed=1)
    assert r.interventions == 0 and r.summary()["safety_layer"] is False
