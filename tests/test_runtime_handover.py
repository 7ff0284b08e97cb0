"""Node handover: a flagged move starts only once its goal node is vacated, judged from
the robots' positions alone; a mission's held robot does not run into the one it waits
for, and without the rule it does."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.runtime import Commands, Mission, MissionConfig, Observation, PlannerSetup
from cadqn_sb3.runtime.handover import HANDOVER_RADIUS, LEAVING_RADIUS, RECEDE_SPEED, Handover

DT = 0.1
GOAL = np.array([10.0, 10.0])


def _goals(n: int) -> np.ndarray:
    """The goal of each waiting robot (all share GOAL)."""
    return np.repeat(GOAL[None], n, axis=0)


def test_a_move_waits_while_a_robot_stands_on_its_goal_and_starts_once_it_is_gone():
    h = Handover(2, DT)
    h.start(np.array([True, False]))
    positions = np.array([[5.5, 10.0], [10.3, 10.0]])  # robot 1 on robot 0's goal
    assert h.held(_goals(1), positions).tolist() == [0]
    assert h.held(_goals(1), positions).tolist() == [0] and h.holds == 2
    positions[1] = GOAL + [0.0, HANDOVER_RADIUS + 0.1]  # gone (it went the other way)
    assert h.held(_goals(1), positions).size == 0 and not h.waiting.any()
    assert h.held(_goals(0), positions).size == 0 and h.holds == 2  # released for good


def test_a_robot_leaving_the_node_releases_the_move_one_close_by_or_standing_does_not():
    step = RECEDE_SPEED * DT
    h = Handover(2, DT)
    h.start(np.array([True, False]))
    near = LEAVING_RADIUS + 0.2
    positions = np.array([[5.5, 10.0], GOAL + [0.0, near]])
    assert h.held(_goals(1), positions).tolist() == [0]  # first look: not known to be leaving
    assert h.held(_goals(1), positions).tolist() == [0]  # standing off its node: not leaving
    positions[1] = GOAL + [0.0, near + 2 * step]
    assert h.held(_goals(1), positions).size == 0  # receding beyond LEAVING_RADIUS: leaving
    h.start(np.array([True, False]))
    positions[1] = GOAL + [0.0, LEAVING_RADIUS - 0.5]
    h.held(_goals(1), positions)
    positions[1] = GOAL + [0.0, LEAVING_RADIUS - 0.2]  # receding, but still on the node
    assert h.held(_goals(1), positions).tolist() == [0]


def test_a_robot_never_holds_its_own_move_and_an_unflagged_one_is_never_held():
    h = Handover(3, DT)
    h.start(np.array([True, False, False]))
    positions = np.array([GOAL, GOAL, [0.0, 0.0]])  # robot 0 already there; robot 1 too
    held = h.held(_goals(1), positions)
    assert held.tolist() == [0]  # held by robot 1 only
    positions[1] = [30.0, 30.0]
    assert h.held(_goals(1), positions).size == 0  # itself on its goal does not hold it
    h.start(np.zeros(3, bool))
    assert h.held(_goals(0), positions).size == 0 and h.holds == 1


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 20), st.floats(0, 20)), min_size=2, max_size=8),
    st.lists(st.booleans(), min_size=8, max_size=8),
)
def test_on_first_look_exactly_the_moves_with_another_robot_within_the_radius_are_held(points, flags):
    positions = np.array(points)
    n = len(positions)
    flagged = np.array(flags[:n])
    h = Handover(n, DT)
    h.start(flagged)
    goals = positions[::-1].copy() + 0.7  # someone else's neighbourhood, mostly
    held = set(h.held(goals[flagged], positions).tolist())
    for i in range(n):
        others = [j for j in range(n) if j != i]
        crowded = any(np.hypot(*(goals[i] - positions[j])) <= HANDOVER_RADIUS for j in others)
        assert (i in held) == bool(flagged[i] and crowded)


class TwoRobots:
    """Robot 0 is sent onto robot 1's spot (flagged as a handover move if ``wait``);
    robot 1 holds it for ``hold`` s, then goes away."""

    keeps_swarm_box = False

    def __init__(self, wait: bool, hold: float):
        self.wait, self.hold = wait, hold
        self.decisions = self.messages = 0

    def reset(self, setup: PlannerSetup) -> None:
        self.spot = setup.starts[1].copy()

    def decide(self, obs: Observation) -> Commands:
        goal = np.array([self.spot, self.spot if obs.time < self.hold else self.spot + [0.0, 20.0]])
        return Commands(goal, np.zeros(2, bool), np.full(2, obs.time + 0.4), np.array([self.wait, False]))

    def diagnostics(self) -> dict:
        return {}


@pytest.mark.parametrize("wait", [True, False])
def test_in_a_mission_the_held_robot_keeps_off_the_one_it_waits_for(wait):
    cfg = MissionConfig(n_robots=2, n_targets=1, area=(60.0, 60.0), time_limit=8.0, safety=False, planner="two-robots")
    mission = Mission(cfg, TwoRobots(wait, hold=4.0))
    result = mission.run(seed=0)
    gaps = np.hypot(*(result.trace.robots[:, 0] - result.trace.robots[:, 1]).T)
    if wait:
        assert result.collisions == 0 and gaps.min() > 2.0 and result.handover_holds > 0
        # once robot 1 has gone, robot 0 takes its spot
        assert np.hypot(*(result.trace.robots[-1, 0] - mission.planner.spot)) < 1.0
    else:
        assert result.collisions >= 1 and result.handover_holds == 0
