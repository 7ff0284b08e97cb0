"""The swarm mission runtime: numpy and scipy only (no torch, SB3 or Gymnasium).

World, robots, sensors, the HALE, the context-aware grid, task allocation, the
Scenario-Identifier, search, the safety layer and the per-robot decision stack, put
together by :func:`run_mission`. The exported policies plug in through
:class:`PolicyPair` (loaded by :mod:`cadqn_sb3.portable`).
"""

from cadqn_sb3.runtime.mission import MissionConfig, MissionResult, run_mission
from cadqn_sb3.runtime.policies import DecisionPolicy, PolicyPair

__all__ = ["DecisionPolicy", "MissionConfig", "MissionResult", "PolicyPair", "run_mission"]
