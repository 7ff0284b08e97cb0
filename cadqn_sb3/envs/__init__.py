"""The two CA-DQN training games: the conflict game (PettingZoo core + Gymnasium view)
and the conflict-free game, with their exact reference solvers; and the swarm mission
as a PettingZoo env (:class:`SwarmMission`) with its Gymnasium view (:class:`MissionEnv`).

The mission names are imported on first use (PEP 562): they run the mission runtime,
which the training games do not need, so training imports no mission module.
"""

import importlib

from cadqn_sb3.core.observation import OBS_MODES
from cadqn_sb3.envs.conflict_env import ConflictEnv
from cadqn_sb3.envs.conflict_free_env import ConflictFreeEnv, shortest_path_length
from cadqn_sb3.envs.conflict_game import ConflictGame
from cadqn_sb3.envs.conflict_instances import ConflictInstance, optimal_return, sample_instance

#: The mission envs' names -> the module that defines each.
_MISSION_EXPORTS = {
    "CadqnMoves": "cadqn_sb3.envs.swarm_mission",
    "MissionEnv": "cadqn_sb3.envs.mission_env",
    "SwarmMission": "cadqn_sb3.envs.swarm_mission",
    "cadqn_actions": "cadqn_sb3.envs.swarm_mission",
    "observation_fields": "cadqn_sb3.envs.swarm_mission",
}

__all__ = [
    "OBS_MODES",
    "CadqnMoves",
    "ConflictEnv",
    "ConflictFreeEnv",
    "ConflictGame",
    "ConflictInstance",
    "MissionEnv",
    "SwarmMission",
    "cadqn_actions",
    "observation_fields",
    "optimal_return",
    "sample_instance",
    "shortest_path_length",
]


def __getattr__(name: str):
    if name in _MISSION_EXPORTS:
        return getattr(importlib.import_module(_MISSION_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
