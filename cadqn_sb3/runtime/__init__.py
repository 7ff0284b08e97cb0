"""The swarm mission runtime: numpy and scipy only (no torch, SB3 or Gymnasium).

World, robots, sensors, the HALE, the context-aware grid, task allocation, the
Scenario-Identifier, search, memory and the safety layer; the steppable
:class:`Mission` and the :class:`Planner` interface its decision layer plugs into; the
CA-DQN stack as a planner (:class:`CadqnPlanner`), whose exported policies plug in
through :class:`PolicyPair` (loaded by :mod:`cadqn_sb3.portable`). The runtime imports no baseline.
"""

from cadqn_sb3.runtime.cadqn_planner import CadqnPlanner
from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.runtime.mission import Mission, run_mission
from cadqn_sb3.runtime.planner import Commands, Observation, Planner, PlannerSetup
from cadqn_sb3.runtime.policies import DecisionPolicy, PolicyPair
from cadqn_sb3.runtime.result import MissionResult

__all__ = [
    "CadqnPlanner",
    "Commands",
    "DecisionPolicy",
    "Mission",
    "MissionConfig",
    "MissionResult",
    "Observation",
    "Planner",
    "PlannerSetup",
    "PolicyPair",
    "run_mission",
]
