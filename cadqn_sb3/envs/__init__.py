"""The two CA-DQN training games: the conflict game (PettingZoo core + Gymnasium view)
and the conflict-free game, with their exact reference solvers; and the swarm mission
as a PettingZoo env (:class:`SwarmMission`) with its Gymnasium view (:class:`MissionEnv`)."""

from cadqn_sb3.core.observation import OBS_MODES
from cadqn_sb3.envs.conflict_env import ConflictEnv
from cadqn_sb3.envs.conflict_free_env import ConflictFreeEnv, shortest_path_length
from cadqn_sb3.envs.conflict_game import ConflictGame
from cadqn_sb3.envs.conflict_instances import ConflictInstance, optimal_return, sample_instance
from cadqn_sb3.envs.mission_env import MissionEnv
from cadqn_sb3.envs.swarm_mission import CadqnMoves, SwarmMission, cadqn_actions, observation_fields

__all__ = [
    "OBS_MODES",
    "CadqnMoves",
    "MissionEnv",
    "SwarmMission",
    "cadqn_actions",
    "observation_fields",
    "ConflictEnv",
    "ConflictFreeEnv",
    "ConflictGame",
    "ConflictInstance",
    "optimal_return",
    "sample_instance",
    "shortest_path_length",
]
