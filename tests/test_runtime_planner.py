"""The steppable mission and the planner interface: a scripted planner drives it through
the protocol; the CA-DQN grid rule gives two robots that sense each other the same board;
the goal oracle (a diagnostic) gives board mates their own goals."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.planners import PLANNER_FACTORIES, make_planner
from cadqn_sb3.runtime import CadqnPlanner, Commands, Mission, MissionConfig, Observation, Planner, PlannerSetup, run_mission
from cadqn_sb3.runtime.context_grid import assign_nodes, build_lattice
from cadqn_sb3.runtime.robot_plan import RobotPlan
from doubles import greedy_pair

CFG = MissionConfig(n_robots=3, n_targets=2, area=(50.0, 50.0), time_limit=20.0, safety=False)


class ScriptedPlanner:
    """Sends every robot to one fixed world point, and records what it was shown."""

    keeps_swarm_box = False

    def __init__(self, point):
        self.point = np.asarray(point, float)
        self.decisions = self.messages = 0
        self.seen: list[Observation] = []

    def reset(self, setup: PlannerSetup) -> None:
        self.setup = setup

    def decide(self, obs: Observation) -> Commands:
        self.seen.append(obs)
        n = len(obs.robots)
        self.decisions += n
        return Commands(np.repeat(self.point[None], n, axis=0), np.zeros(n, bool), np.full(n, obs.time + 5.0))

    def diagnostics(self) -> dict:
        return {"scripted": True}


def test_a_scripted_planner_drives_the_mission_through_the_protocol():
    planner = ScriptedPlanner([25.0, 25.0])
    assert isinstance(planner, Planner)
    result = Mission(CFG, planner).run(seed=0)
    ticks = round(CFG.time_limit / CFG.decision_period)
    assert len(planner.seen) == ticks and planner.seen[1].time == pytest.approx(CFG.decision_period)
    assert planner.setup.starts.shape == (3, 2) and planner.setup.config is CFG
    assert result.decisions == 3 * ticks and result.summary()["diagnostics"] == {"scripted": True}
    # all three went to the point (no safety layer: they may overlap there)
    assert np.hypot(*(result.trace.robots[-1] - [25.0, 25.0]).T).max() < 1.0
    assert len(result.trace.t) == round(CFG.time_limit / CFG.dt) + 1


@pytest.mark.parametrize("name", sorted(PLANNER_FACTORIES))
def test_a_mission_records_the_planner_by_its_own_name(name):
    planner = make_planner(name, greedy_pair())
    assert planner.name == name
    other = "coalition" if name == "cadqn" else "cadqn"
    result = run_mission(replace(CFG, planner=other, time_limit=1.0), planner, seed=0)
    assert result.config.planner == result.summary()["config"]["planner"] == name


def test_a_planner_without_a_name_is_recorded_under_the_configs():
    mission = Mission(replace(CFG, planner="scripted"), ScriptedPlanner([1.0, 1.0]))
    assert mission.config.planner == "scripted"
    assert Mission(CFG, ScriptedPlanner([1.0, 1.0])).config is CFG


def test_run_calls_its_hooks_after_every_decision_and_every_step():
    decided, stepped = [], []
    result = Mission(CFG, ScriptedPlanner([25.0, 25.0])).run(
        seed=0,
        on_decision=lambda obs, commands: decided.append((obs.time, commands)),
        on_step=lambda m: stepped.append(m.time),
    )
    ticks, steps = round(CFG.time_limit / CFG.decision_period), round(CFG.time_limit / CFG.dt)
    assert [t for t, _ in decided] == pytest.approx(np.arange(ticks) * CFG.decision_period)
    assert all(np.array_equal(c.goal, np.full((3, 2), 25.0)) for _, c in decided)
    assert stepped == pytest.approx(np.arange(1, steps + 1) * CFG.dt)
    assert result.summary() == run_mission(CFG, ScriptedPlanner([25.0, 25.0]), seed=0).summary()


def test_stepping_before_reset_or_after_the_end_is_refused():
    mission = Mission(CFG, ScriptedPlanner([1.0, 1.0]))
    with pytest.raises(RuntimeError, match="reset"):
        mission.step()
    mission.run(seed=1)
    with pytest.raises(RuntimeError, match="mission is over"):
        mission.step()


def test_commands_of_the_wrong_shape_are_refused():
    mission = Mission(CFG, ScriptedPlanner([1.0, 1.0]))
    mission.reset(seed=1)
    with pytest.raises(ValueError, match="commands must be"):
        mission.command(Commands(np.zeros((2, 2)), np.zeros(2, bool), np.zeros(2)))


def test_a_planner_that_keeps_the_box_never_leads_a_robot_out_of_it():
    """A planner asking for a point far outside the box: the references stay in it."""
    planner = ScriptedPlanner([49.0, 49.0])
    planner.keeps_swarm_box = True
    assert Mission(CFG, planner).run(seed=3).containment["box_violations"] == 0


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.integers(2, 6))
def test_two_robots_that_sense_each_other_build_the_same_board(seed, n):
    """Robots near (within 1 m of) distinct nodes of the HALE's lattice: whichever of two
    robots that sense each other applies the rule, to itself and the neighbours it senses,
    each gets the same node from both."""
    rng = np.random.default_rng(seed)
    hale = rng.uniform(20, 70, 2)
    lattice = build_lattice(hale, 5, 4.5, 15.0, (90.0, 90.0))
    nodes = rng.choice(len(lattice.positions), size=n, replace=False)
    robots = lattice.positions[nodes] + rng.uniform(-1.0, 1.0, (n, 2))
    near = np.hypot(*(robots[:, None] - robots[None]).transpose(2, 0, 1)) <= 10.0
    views = {}
    for k in range(n):
        team = np.concatenate([[k], np.flatnonzero(near[k] & (np.arange(n) != k))])
        views[k] = dict(zip(team.tolist(), assign_nodes(lattice, robots[team], team).tolist(), strict=True))
    for k in range(n):
        for m in views[k]:
            assert views[k][m] == views[m][m] == nodes[m]


class RandomGoals(ScriptedPlanner):
    """Sends every robot to its own random point, world or HALE-relative, anywhere (even
    far outside the box and the area), every decision."""

    keeps_swarm_box = True

    def __init__(self, seed: int):
        super().__init__([0.0, 0.0])
        self.rng = np.random.default_rng(seed)

    def decide(self, obs: Observation) -> Commands:
        n = len(obs.robots)
        self.decisions += n
        goal = self.rng.uniform(-80.0, 130.0, (n, 2))
        return Commands(goal, self.rng.uniform(size=n) < 0.5, obs.time + self.rng.uniform(0.1, 3.0, n))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 8), safety=st.booleans())
def test_no_command_takes_a_robot_out_of_its_box_or_the_area(seed, n, safety):
    """Whatever a box-keeping planner commands, every robot stays inside the box (1 m
    tolerance) and the area at every 0.1 s step, checked from the trace."""
    cfg = MissionConfig(n_robots=n, n_targets=2, mrt_share=0.0, area=(50.0, 40.0), time_limit=15.0, safety=safety)
    check = Mission(cfg, RandomGoals(seed)).run(seed=seed).containment
    assert check["box_violations"] == 0 and check["area_violations"] == 0


def test_the_goal_oracle_makes_every_board_pairs_goal_signs_agree():
    """``mate_goals="oracle"`` (a diagnostic) makes board pairs' goal signs agree (all but
    the pairs whose nodes disagree); the default infers them, and agrees no more often."""
    cfg = MissionConfig(n_robots=10, n_targets=8, area=(60.0, 60.0), time_limit=40.0, safety=False)
    inferred = run_mission(cfg, CadqnPlanner(greedy_pair()), seed=3).diagnostics
    oracle = run_mission(cfg, CadqnPlanner(greedy_pair(), mate_goals="oracle"), seed=3).diagnostics
    assert inferred["board_pairs"] > 0 and oracle["board_pairs"] > 0
    assert inferred["state_agreement_signs"] <= oracle["state_agreement_signs"]
    assert oracle["state_agreement_signs"] >= oracle["state_agreement_nodes"] - 1e-9


def test_an_unknown_mate_goal_model_is_refused():
    with pytest.raises(ValueError, match="mate_goals must be one of"):
        CadqnPlanner(None, mate_goals="telepathy")


def board_plan(conflict: bool, board: dict) -> RobotPlan:
    """A plan that holds only an SI verdict and a board (the rest is STAY in place)."""
    stay = np.arange(5) == 4
    return RobotPlan(
        conflict=conflict,
        origin=(0, 0) if conflict else None,
        state=np.zeros(2),
        mask=stay,
        allowed=stay,
        destinations=[],
        own=(0, 0),
        goal=(0, 0),
        board=board,
        neighbours=[],
        targets=[],
    )


def test_board_pairs_lists_each_robot_and_planned_board_mate():
    from cadqn_sb3.runtime.cadqn_planner import board_pairs, goal_signs

    plans = {
        0: board_plan(True, {1: ((1, 1), (2, 1)), 2: ((0, 1), (0, 0))}),
        1: board_plan(True, {0: ((0, 0), (1, 0))}),
        2: None,  # no node left: never a pair
        3: board_plan(False, {}),
    }
    assert [(k, m) for k, _, m, _ in board_pairs(plans)] == [(0, 1), (1, 0)]
    assert all(mate is plans[m] for _, _, m, mate in board_pairs(plans))
    assert goal_signs((3, 1), (1, 1)) == (1, 0) and goal_signs((0, 0), (1, 2)) == (-1, -1)
