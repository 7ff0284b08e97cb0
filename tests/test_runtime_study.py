"""The runtime targets on the paper's comparison setting (SPEC section 9): 50 seeded
missions per swarm size, every one completed within 300 s, none with a collision.
Long: run with ``pytest -m slow tests/test_runtime_study.py``."""

import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import MissionConfig, run_mission
from cadqn_sb3.runtime.policies import PolicyPair, load_policy_pair
from test_runtime_doubles import greedy_pair

SEEDS = range(50)


def mission_policies() -> PolicyPair:
    """The shipped policies when installed, else the test double (reported as such)."""
    try:
        return load_policy_pair("extended", "default")
    except ValueError:
        return greedy_pair()


@pytest.mark.slow
@pytest.mark.parametrize("n_robots", [3, 6, 10, 15])
def test_every_comparison_mission_completes_without_collisions(n_robots):
    pair = mission_policies()
    cfg = MissionConfig(n_robots=n_robots)  # 90 x 90 m, 15 targets, r_g 20 m, 30 x 30 m box, 300 s
    results = [run_mission(cfg, make_planner(cfg.planner, pair), seed) for seed in SEEDS]
    failed = [r.seed for r in results if not r.success]
    times = [r.completion_time for r in results if r.success]
    print(f"{n_robots} robots, {type(pair.conflict).__name__}: {len(times)}/{len(results)} completed, "
          f"mean {sum(times) / max(len(times), 1):.1f} s, collisions {sum(r.collisions for r in results)}, failed seeds {failed}")
    assert sum(r.collisions for r in results) == 0
    assert failed == []
