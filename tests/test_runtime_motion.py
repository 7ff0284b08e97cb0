"""Robot kinematics and PI tracking, the safety layer's guarantee, the HALE, sensing and
the world's visit rules (MRT sequencing)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.runtime import MissionConfig
from cadqn_sb3.runtime.hale import Hale
from cadqn_sb3.runtime.robots import RobotStates, advance, command_heading, drive_speed, pi_velocity, turn, wrap_angle
from cadqn_sb3.runtime.safety import SafetyLayer
from cadqn_sb3.runtime.sensors import StillnessTracker, sense_targets
from cadqn_sb3.runtime.world import Targets, start_positions, target_layout

LIMITS = MissionConfig().motion


def step(state: RobotStates, waypoints: np.ndarray, safety: SafetyLayer | None = None) -> np.ndarray:
    """One control step toward fixed waypoints (reference = waypoint, no feed-forward)."""
    psi_d, command = command_heading(state, pi_velocity(state, waypoints, np.zeros_like(waypoints), LIMITS))
    if safety is not None:
        psi_d = safety.deflect(
            state.position, psi_d, np.where(state.alive, np.minimum(command, LIMITS.v_max) * LIMITS.dt, 0.0)
        )
    turn(state, psi_d, LIMITS)
    speed = drive_speed(state, psi_d, command, LIMITS)
    if safety is not None:
        speed = safety.limit(state.position, state.heading, speed)
    advance(state, speed, LIMITS)
    return speed


def test_speed_and_heading_rate_stay_within_the_limits():
    rng = np.random.default_rng(0)
    state = RobotStates.at(rng.uniform(0, 50, (20, 2)), rng.uniform(-np.pi, np.pi, 20))
    for _ in range(100):
        before = state.heading.copy()
        speed = step(state, rng.uniform(-200, 200, (20, 2)))
        assert np.all(speed <= LIMITS.v_max + 1e-12) and np.all(speed >= 0)
        assert np.all(np.abs(wrap_angle(state.heading - before)) <= LIMITS.omega_max * LIMITS.dt + 1e-12)


def test_pi_tracking_reaches_the_waypoint_and_stops():
    state = RobotStates.at(np.array([[0.0, 0.0]]), np.array([np.pi]))  # facing away
    goal = np.array([[20.0, 10.0]])
    for _ in range(300):
        step(state, goal)
    assert np.hypot(*(state.position[0] - goal[0])) < 0.02 and state.speed[0] < 0.01


def test_a_robot_turns_before_it_drives():
    state = RobotStates.at(np.array([[0.0, 0.0]]), np.array([np.pi]))
    assert step(state, np.array([[10.0, 0.0]]))[0] == 0.0  # heading error > 90 degrees: no speed


def test_a_failed_robot_does_not_move():
    state = RobotStates.at(np.array([[0.0, 0.0]]), np.array([0.0]))
    state.alive[0] = False
    for _ in range(10):
        step(state, np.array([[10.0, 0.0]]))
    assert state.position.tolist() == [[0.0, 0.0]] and state.heading[0] == 0.0


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 12))
def test_the_safety_layer_never_lets_robots_closer_than_the_safety_distance(seed, n):
    """Robots started at least the safety distance apart, driven at random waypoints
    (through each other's places), never come closer than the safety distance."""
    rng = np.random.default_rng(seed)
    safe = 2.0
    state = RobotStates.at(start_positions(rng, n, 15.0, safe), rng.uniform(-np.pi, np.pi, n))
    layer = SafetyLayer(safe, LIMITS.v_max, LIMITS.dt)
    waypoints = state.position[rng.permutation(n)]
    for k in range(150):
        if k % 20 == 0:
            waypoints = rng.uniform(-5, 20, (n, 2))
            state.alive[rng.integers(n)] = rng.uniform() > 0.2  # some robots fail and stand
        step(state, waypoints, layer)
        d = np.hypot(*(state.position[:, None] - state.position[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= safe - 1e-9


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.integers(2, 8), spread=st.floats(2.5, 12.0))
def test_one_capped_step_never_breaks_the_safety_distance(seed, n, spread):
    """From any placement at least the safety distance apart (many pairs just outside
    it), any headings and any speeds up to v_max: after the layer's cap, one step
    leaves every pair at least the safety distance apart; the cap only lowers speeds."""
    rng = np.random.default_rng(seed)
    safe = 2.0
    pos = rng.uniform(0, spread, (n, 2))
    keep = [0]
    for i in range(1, n):
        if all(np.hypot(*(pos[i] - pos[j])) >= safe for j in keep):
            keep.append(i)
    state = RobotStates.at(pos[keep], rng.uniform(-np.pi, np.pi, len(keep)))
    speed = rng.uniform(0, LIMITS.v_max, len(keep)) * (rng.uniform(size=len(keep)) > 0.2)
    layer = SafetyLayer(safe, LIMITS.v_max, LIMITS.dt)
    capped = layer.limit(state.position, state.heading, speed)
    assert np.all(capped <= speed) and np.all(capped >= 0)
    advance(state, capped, LIMITS)
    d = np.hypot(*(state.position[:, None] - state.position[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= safe - 1e-9
    assert layer.slowdowns == int((capped < speed).sum()) == layer.interventions


def test_a_robot_far_from_its_neighbours_is_left_alone():
    """Beyond the guard distance the layer changes nothing, and robots in formation
    4.5 m apart moving together at cruise speed are not slowed."""
    layer = SafetyLayer(2.0, LIMITS.v_max, LIMITS.dt)
    pos = np.array([[0.0, 0.0], [4.5, 0.0], [9.0, 0.0]])
    heading = np.zeros(3)
    speed = np.full(3, 8.0)
    assert layer.limit(pos, heading, speed).tolist() == speed.tolist()
    assert layer.deflect(pos, heading, speed * LIMITS.dt).tolist() == heading.tolist()
    assert layer.interventions == 0


def test_two_robots_meeting_head_on_pass_each_other():
    state = RobotStates.at(np.array([[0.0, 0.0], [30.0, 0.0]]), np.array([0.0, np.pi]))
    layer = SafetyLayer(2.0, LIMITS.v_max, LIMITS.dt)
    goals = np.array([[30.0, 0.0], [0.0, 0.0]])
    for _ in range(200):
        step(state, goals, layer)
    np.testing.assert_allclose(state.position, goals, atol=0.5)  # keep-right resolves it
    assert layer.deflections > 0


def test_the_hale_flies_to_the_centroid_of_the_operational_robots():
    hale = Hale(np.array([0.0, 0.0]), v_max=20.0, gain=2.0)
    robots = np.array([[10.0, 0.0], [20.0, 0.0], [90.0, 90.0]])
    for _ in range(100):
        hale.step(robots, np.array([True, True, False]), 0.1)
    np.testing.assert_allclose(hale.position, [15.0, 0.0], atol=1e-3)


def test_the_hale_is_capped_at_the_search_pace_and_stays_in_its_bounds():
    hale = Hale(np.array([10.0, 10.0]), v_max=8.0, bounds=(np.array([9.0, 9.0]), np.array([81.0, 81.0])))
    robots = np.array([[100.0, 100.0]])
    for _ in range(200):
        hale.step(robots, np.array([True]), 0.1)
        assert np.hypot(*hale.velocity) <= 8.0 + 1e-9
    np.testing.assert_allclose(hale.position, [81.0, 81.0])


def test_the_safety_deflection_does_not_leave_the_allowed_region():
    """A robot at the region's edge pointed at a neighbour is not deflected outward."""
    layer = SafetyLayer(2.0, LIMITS.v_max, LIMITS.dt)
    pos = np.array([[0.5, 10.0], [4.0, 10.0]])
    lo, hi = np.full((2, 2), 0.5), np.full((2, 2), 89.5)
    psi = layer.deflect(pos, np.array([0.0, np.pi]), np.full(2, LIMITS.v_max * LIMITS.dt), lo, hi, LIMITS.v_max * LIMITS.dt)
    assert np.cos(psi[0]) >= -1e-9  # never a heading with a westward (outward) part


def test_stillness_marks_a_robot_failed_only_after_the_patience():
    pos = np.array([[0.0, 0.0], [5.0, 0.0]])
    tracker = StillnessTracker(1, pos, patience=5.0)
    for t in np.arange(0, 6, 0.5):
        pos[0, 0] += 1.0  # robot 0 moves, robot 1 stands
        tracker.update(t, pos, np.ones((1, 2), dtype=bool))
        assert tracker.presumed_failed(t)[0].tolist() == [False, t >= 5.0]


def test_target_noise_shrinks_with_distance():
    rng = np.random.default_rng(1)
    targets = np.array([[0.0, 0.0], [0.0, 0.0]])
    robots = np.array([[1.0, 0.0], [19.0, 0.0]])
    errs = np.array(
        [np.hypot(*(sense_targets(rng, robots, targets, 20.0, 2.0, 0.0).position[:, 0] - targets[0]).T) for _ in range(300)]
    )
    assert errs[:, 0].mean() < 0.2 < errs[:, 1].mean()


def test_missed_detections_happen_at_the_given_rate():
    rng = np.random.default_rng(2)
    seen = np.mean([sense_targets(rng, np.zeros((50, 2)), np.ones((1, 2)), 20.0, 0.0, 0.3).seen.mean() for _ in range(40)])
    assert seen == pytest.approx(0.7, abs=0.03)


def mrt(need: int = 2, kinds=(0,)) -> Targets:
    return Targets(np.array([[0.0, 0.0]]), np.array([need]), np.array(kinds))


def test_an_mrt_is_neutralised_by_distinct_robots_in_sequence():
    targets = mrt(2)
    capacity = np.full((3, 1), 9)
    robots = np.array([[0.5, 0.0], [30.0, 0.0], [40.0, 0.0]])
    for t in range(5):  # robot 0 stays on the target: one visit only
        targets.capture(float(t), robots, capacity, 1.0)
    assert targets.need[0] == 1 and len(targets.visits) == 1
    robots[:] = [[30.0, 0.0], [0.2, 0.0], [0.0, 0.4]]  # two arrive at once: one visit a step
    targets.capture(5.0, robots, capacity, 1.0)
    assert targets.need[0] == 0 and targets.neutralised_at[0] == 5.0
    assert [(v.time, v.robot) for v in targets.visits] == [(0.0, 0), (5.0, 1)]  # the nearer one
    targets.capture(6.0, robots, capacity, 1.0)
    assert len(targets.visits) == 2  # neutralised: no more visits


def test_a_visit_needs_the_resource_and_uses_it():
    targets = mrt(2, kinds=(1,))
    capacity = np.array([[5, 0], [5, 1]])
    robots = np.array([[0.0, 0.0], [40.0, 0.0]])
    targets.capture(0.0, robots, capacity, 1.0)
    assert targets.need[0] == 2  # robot 0 carries no type-1 resource
    robots[:] = [[40.0, 0.0], [0.0, 0.0]]
    targets.capture(1.0, robots, capacity, 1.0)
    assert targets.need[0] == 1 and capacity[1, 1] == 0


def test_clustered_layout_follows_the_paper():
    rng = np.random.default_rng(3)
    pos = target_layout(rng, 15, (200.0, 200.0), "clustered", n_clusters=4, cluster_radius=10.0)
    assert pos.shape == (15, 2)
    groups = [pos[0:3], pos[3:6], pos[6:9], pos[9:15]]  # floor(15/4) = 3 each, the last takes 6
    for g in groups:
        assert np.hypot(*(g - g.mean(axis=0)).T).max() <= 20.0
    assert np.all((pos >= 0) & (pos <= 200))


def test_uniform_layout_and_starts_are_inside_and_apart():
    rng = np.random.default_rng(4)
    pos = target_layout(rng, 50, (90.0, 60.0))
    assert np.all((pos >= 0) & (pos <= [90, 60]))
    starts = start_positions(rng, 15, 20.0, 6.0)
    d = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 6.0
