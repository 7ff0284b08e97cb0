"""The one definition of the CA-DQN decision vocabulary, shared by the training games
and the swarm runtime: actions, the 12- and 2-number states, masks and collision rules.

numpy only; a robot must see in deployment exactly what it saw in training.
"""

from cadqn_sb3.core.actions import ACTION_NAMES, MOVES, N_ACTIONS, Action
from cadqn_sb3.core.collisions import collide, collision_pairs, has_collision
from cadqn_sb3.core.encoding import (
    CLOCKWISE,
    CONFLICT_STATE_SIZE,
    FREE_STATE_SIZE,
    conflict_free_state,
    conflict_state,
    conflict_state_of,
    conflict_states,
    sign,
)
from cadqn_sb3.core.goals import distinct_goals, distinct_targets
from cadqn_sb3.core.masks import move_mask

__all__ = [
    "ACTION_NAMES",
    "CLOCKWISE",
    "CONFLICT_STATE_SIZE",
    "FREE_STATE_SIZE",
    "MOVES",
    "N_ACTIONS",
    "Action",
    "collide",
    "collision_pairs",
    "conflict_free_state",
    "conflict_state",
    "conflict_state_of",
    "conflict_states",
    "distinct_goals",
    "distinct_targets",
    "has_collision",
    "move_mask",
    "sign",
]
