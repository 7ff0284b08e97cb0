"""The coalition planner's protocol step by step, on hand-made sensor readings: who
requests, who answers, who is invited, message counts, deconfliction, sequential visits
by distinct members and the return to search."""

import numpy as np

from cadqn_sb3.baselines.coalition import IDLE, MEMBER, WAITING, CoalitionPlanner
from cadqn_sb3.runtime import MissionConfig, Observation, PlannerSetup
from cadqn_sb3.runtime.sensors import TargetReadings
from cadqn_sb3.runtime.sweep import sweep_path
from cadqn_sb3.runtime.world import Visit

V_MAX = 15.0
PATH = sweep_path((90.0, 90.0), 32.0, 10.0)


def planner(n: int, kinds=(0,), types: int = 1, **options) -> CoalitionPlanner:
    capacity = np.full((n, types), 10, dtype=np.int64)
    cfg = MissionConfig(n_robots=n, n_resource_types=types, v_max=V_MAX, planner="coalition", decision_period=0.5, **options)
    p = CoalitionPlanner()
    starts = np.full((n, 2), cfg.start_size / 2)  # every robot on the sweep itself
    p.reset(PlannerSetup(cfg, np.array(kinds), capacity, starts, PATH, np.random.default_rng(0)))
    return p


def readings(robots: np.ndarray, targets: np.ndarray, seen: list[list[bool]]) -> TargetReadings:
    dist = np.hypot(*(robots[:, None, :] - targets[None, :, :]).transpose(2, 0, 1))
    return TargetReadings(np.array(seen), np.broadcast_to(targets, (len(robots),) + targets.shape).copy(), dist)


def tick(p: CoalitionPlanner, t: float, robots, targets, seen, need, visits=()) -> np.ndarray:
    n = len(robots)
    obs = Observation(
        t,
        robots.mean(axis=0),
        np.zeros(2),
        robots,
        np.zeros(n),
        np.ones(n, bool),
        np.zeros((n, n), bool),
        readings(robots, targets, seen),
        np.array(need),
        list(visits),
    )
    commands = p.decide(obs)
    assert not commands.relative.any()  # the baseline flies in the world, not in a swarm frame
    return commands.goal


# robot 0 sees an MRT (need 2) at (10, 0); robot 1 is 11.2 m from it, robot 2 20 m
ROBOTS = np.array([[0.0, 0.0], [0.0, 5.0], [30.0, 0.0]])
TARGET = np.array([[10.0, 0.0]])


def test_request_responses_and_invitation_of_the_two_earliest():
    p = planner(3)
    tick(p, 0.0, ROBOTS, TARGET, [[True], [False], [False]], [2])
    # one request (robot 0 coordinates); robots 1 and 2 answer; robot 0's own answer is no message
    assert p.message_counts == {"request": 1, "response": 2, "invitation": 0}
    assert p.mode.tolist() == [WAITING] * 3
    assert [(q.robot, round(q.arrival, 3)) for q in p.pending[0].respondents] == [(0, 0.667), (1, 0.745), (2, 1.333)]
    waypoints = tick(p, 0.5, ROBOTS, TARGET, [[True], [False], [True]], [2])
    # one step later: the two earliest arrivals are invited, robot 2 goes back to search
    assert p.coalitions == [(0.5, 0, [0, 1])]
    assert p.message_counts == {"request": 1, "response": 2, "invitation": 1}
    assert p.messages == 4
    assert p.mode.tolist() == [MEMBER, MEMBER, IDLE]
    np.testing.assert_allclose(waypoints[:2], [TARGET[0], TARGET[0]])
    np.testing.assert_allclose(waypoints[2], p.sweeps[2].path[(p.sweeps[2].progress + 10) % len(PATH)])


def test_a_tracked_target_is_ignored_by_the_others():
    p = planner(3)
    tick(p, 0.0, ROBOTS, TARGET, [[True], [False], [False]], [2])
    tick(p, 0.5, ROBOTS, TARGET, [[True], [True], [True]], [2])
    tick(p, 1.0, ROBOTS, TARGET, [[True], [True], [True]], [2])
    assert p.message_counts["request"] == 1  # robot 2 sees it at 0.5 s and 1 s, and keeps quiet
    assert p.mode[2] == IDLE


def test_members_visit_in_sequence_and_return_to_search():
    p = planner(3)
    tick(p, 0.0, ROBOTS, TARGET, [[True], [False], [False]], [2])
    tick(p, 0.5, ROBOTS, TARGET, [[True], [True], [True]], [2])
    tick(p, 1.0, ROBOTS, TARGET, [[True], [True], [True]], [1], [Visit(1.0, 0, 0)])  # robot 0 first
    assert p.mode.tolist() == [IDLE, MEMBER, IDLE]  # robot 1 still owes its visit
    tick(p, 1.5, ROBOTS, TARGET, [[True], [True], [True]], [0], [Visit(1.4, 0, 1)])
    assert p.mode.tolist() == [IDLE, IDLE, IDLE]
    assert p.messages == 4


def test_a_robot_that_visited_a_target_does_not_answer_for_it():
    p = planner(2)
    tick(p, 0.0, ROBOTS[:2], TARGET, [[True], [True]], [1], [Visit(0.0, 0, 1)])
    assert p.message_counts == {"request": 2, "response": 0, "invitation": 0}  # both detect; only robot 0 can help
    assert [q.robot for q in p.pending[0].respondents] == [0]


def test_each_robot_answers_only_the_request_it_would_reach_first():
    p = planner(3, kinds=(0, 0))
    targets = np.array([[10.0, 0.0], [30.0, 5.0]])
    tick(p, 0.0, ROBOTS, targets, [[True, False], [False, False], [False, True]], [1, 1])
    assert [q.robot for q in p.pending[0].respondents] == [0, 1]
    assert [q.robot for q in p.pending[1].respondents] == [2]
    assert p.message_counts == {"request": 2, "response": 1, "invitation": 0}
    tick(p, 0.5, ROBOTS, targets, [[True, False], [False, False], [False, True]], [1, 1])
    assert p.coalitions == [(0.5, 0, [0]), (0.5, 1, [2])]
    assert p.mode.tolist() == [MEMBER, IDLE, MEMBER]


def test_an_expired_coalition_frees_the_target_for_a_new_request():
    p = planner(2)
    tick(p, 0.0, ROBOTS[:2], TARGET, [[True], [False]], [1])
    tick(p, 0.5, ROBOTS[:2], TARGET, [[True], [False]], [1])
    assert p.mode.tolist() == [MEMBER, IDLE]
    late = p.tracked_until[:, 0].max() + 0.5  # robot 0 never got there (say it failed)
    tick(p, late, ROBOTS[:2], TARGET, [[False], [True]], [1])
    assert p.message_counts["request"] == 2  # robot 1 requests anew
    assert p.mode.tolist() == [WAITING, WAITING]  # robot 0 left the stale coalition and answers again


def test_a_broadcast_beyond_the_range_is_not_heard():
    """With a 5 m range robot 2 (30 m away) hears no request and does not answer."""
    p = planner(3, comm_range=5.0)
    tick(p, 0.0, ROBOTS, TARGET, [[True], [False], [False]], [2])
    assert [q.robot for q in p.pending[0].respondents] == [0, 1]
    assert p.mode[2] == IDLE and p.tracked_until[2, 0] == -np.inf


def test_lost_messages_are_counted_but_not_delivered():
    """Every broadcast lost: requests and responses are still sent (and counted), but
    only the coordinator's own answer reaches it."""
    p = planner(3, comm_loss=0.999999)
    tick(p, 0.0, ROBOTS, TARGET, [[True], [False], [False]], [2])
    assert p.message_counts["response"] == 0  # nobody heard the request, so nobody answered
    assert [q.robot for q in p.pending[0].respondents] == [0]
