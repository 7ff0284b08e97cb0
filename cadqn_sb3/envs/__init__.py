"""The two CA-DQN training games: the conflict game (PettingZoo core + Gymnasium view)
and the conflict-free game, with their exact reference solvers."""

from cadqn_sb3.core.observation import OBS_MODES
from cadqn_sb3.envs.conflict_env import ConflictEnv
from cadqn_sb3.envs.conflict_free_env import ConflictFreeEnv, shortest_path_length
from cadqn_sb3.envs.conflict_game import ConflictGame
from cadqn_sb3.envs.conflict_instances import ConflictInstance, optimal_return, sample_instance

__all__ = [
    "OBS_MODES",
    "ConflictEnv",
    "ConflictFreeEnv",
    "ConflictGame",
    "ConflictInstance",
    "optimal_return",
    "sample_instance",
    "shortest_path_length",
]
