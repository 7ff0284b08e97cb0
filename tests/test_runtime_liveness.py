"""Liveness: every accepted configuration completes within a bound derived from it.

The bound is the one the configuration study uses: three passes of the sweep at the
search pace, plus 20 s a target, plus 120 s. Small areas and swarms keep the property
test fast; the configuration study (``cadqn study config_sweep``) covers the rest.
"""

from dataclasses import replace

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.mission import mission_sweep, run_mission
from cadqn_sb3.runtime.policies import load_policy_pair

POLICIES = load_policy_pair()


def completion_bound(cfg: MissionConfig) -> float:
    """Three passes of the sweep at the search pace, 20 s a target, and 120 s."""
    return 3 * (len(mission_sweep(cfg)) / 2) / cfg.search_speed + 20 * cfg.n_targets + 120


@st.composite
def small_configs(draw) -> MissionConfig:
    n = draw(st.integers(2, 6))
    return MissionConfig(
        n_robots=n,
        n_targets=draw(st.integers(1, 6)),
        mrt_share=draw(st.sampled_from((0.0, 0.5, 1.0))),
        mrt_need=draw(st.integers(2, min(3, n))),
        area=(draw(st.floats(60, 120)), draw(st.floats(60, 120))),
        swarm_radius=draw(st.floats(10, 20)),
        grid_size=draw(st.integers(5, 7)),
        search=draw(st.sampled_from(("coverage", "spread"))),
        layout=draw(st.sampled_from(("uniform", "clustered"))),
        safety=draw(st.booleans()),
    )


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=small_configs(), seed=st.integers(0, 1000))
def test_every_small_configuration_completes_within_its_bound(cfg, seed):
    bound = completion_bound(cfg)
    result = run_mission(replace(cfg, time_limit=bound), make_planner("cadqn", POLICIES), seed)
    assert result.success, f"{int(sum(result.neutralised_at != result.neutralised_at))} targets left after {bound:.0f} s"
