"""The planner interface: what a mission's decision layer observes and what it commands.

A mission (:class:`~cadqn_sb3.runtime.mission.Mission`) runs the world at ``dt`` and, on
its decision clock, hands the planner an :class:`Observation`; the planner answers with
:class:`Commands` -- for every robot a goal and the time by which to reach it. The
mission turns commands into motion (the robots' controllers) until the next decision.
The runtime names no planner: the command layer maps ``--planner`` names to planner
factories (the CA-DQN stack, :class:`~cadqn_sb3.runtime.cadqn_planner.CadqnPlanner`; the
coalition baseline, :class:`~cadqn_sb3.baselines.coalition.CoalitionPlanner`).

What an observation holds is what the robots could sense, each robot reading only its
own row (a planner that honours the paper's no-communication rule uses nothing else):
its own position and heading, the neighbours its local sensor covers (``near``) and
their exact positions, its global sensor's target readings, the HALE, its own visits.
"""

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.sensors import TargetReadings
from cadqn_sb3.runtime.world import Visit


@dataclass(frozen=True)
class PlannerSetup:
    """What every robot knows before the mission starts.

    :param config: the mission's options.
    :param kinds: ``(M,)`` resource type of each target (read by the sensor on sight).
    :param capacity: ``(N, n_types)`` resources each robot holds (the world decrements it).
    :param starts: ``(N, 2)`` start positions.
    :param sweep: ``(P, 2)`` the search sweep every robot knows in advance, 1 m apart.
    :param rng: the mission's generator, for planners that draw (e.g. message loss).
    """

    config: MissionConfig
    kinds: np.ndarray
    capacity: np.ndarray
    starts: np.ndarray
    sweep: np.ndarray
    rng: np.random.Generator


@dataclass(frozen=True)
class Observation:
    """One decision instant (arrays over robots ``N`` and targets ``M``).

    :param time: s.
    :param hale: ``(2,)`` HALE position (every robot senses it), m.
    :param hale_velocity: ``(2,)`` its velocity, m/s.
    :param robots: ``(N, 2)`` positions (a robot knows its own; ``near`` says whose
        position another robot senses).
    :param headings: ``(N,)`` rad.
    :param alive: ``(N,)`` operational robots (a failed robot decides nothing).
    :param near: ``(N, N)`` local-sensor neighbours.
    :param readings: global-sensor target readings.
    :param need: ``(M,)`` remaining need, read exactly where a target is seen.
    :param visits: the visits counted since the last decision (a robot knows its own).
    """

    time: float
    hale: np.ndarray
    hale_velocity: np.ndarray
    robots: np.ndarray
    headings: np.ndarray
    alive: np.ndarray
    near: np.ndarray
    readings: TargetReadings
    need: np.ndarray
    visits: list[Visit]


@dataclass(frozen=True)
class Commands:
    """What each robot does until the next decision: reach ``goal`` by time ``arrive``.

    :param goal: ``(N, 2)`` goal points, m: world positions, or offsets from the HALE
        where ``relative`` (a node of the HALE-centred grid, which moves with the swarm).
    :param relative: ``(N,)`` bool.
    :param arrive: ``(N,)`` when to be there, s (the controller moves the robot's
        reference point from where it is now to the goal at a constant rate until then,
        and holds it there after).
    :param wait_clear: ``(N,)`` bool or None: a robot flagged starts its move only once
        no other robot stands within ``vacate_radius`` of its goal (it holds its place
        until then, and keeps the move's duration).
    """

    goal: np.ndarray
    relative: np.ndarray
    arrive: np.ndarray
    wait_clear: np.ndarray | None = None


@runtime_checkable
class Planner(Protocol):
    """A mission's decision layer.

    ``decisions``: robot-decisions made so far; ``messages``: messages broadcast (0 for a
    communication-free planner); ``keeps_swarm_box``: whether its robots stay in the
    swarm box around the HALE (the mission then bounds their reference points by it).

    Optionally ``name``: the planner's own name (``"cadqn"``, ``"coalition"``), which the
    mission records as its config's ``planner`` whatever the config says; a planner
    without one is recorded under ``config.planner``.
    """

    decisions: int
    messages: int
    keeps_swarm_box: bool

    def reset(self, setup: PlannerSetup) -> None:
        """Start a mission."""

    def decide(self, obs: Observation) -> Commands:
        """The commands after this observation."""

    def diagnostics(self) -> dict:
        """Planner-specific figures for the mission summary (JSON-ready)."""
