"""Q-networks and action-masked SB3 DQN policies for CA-DQN."""

from cadqn_sb3.policies.masked_dqn_policy import (
    MASKED_Q,
    CADQNPolicy,
    ConflictFreePolicy,
    ConflictPolicy,
    MaskedQNetwork,
    StateExtractor,
    apply_mask,
)
from cadqn_sb3.policies.networks import ConflictFreeNet, ConflictNet, build_network

__all__ = [
    "MASKED_Q",
    "CADQNPolicy",
    "ConflictFreeNet",
    "ConflictFreePolicy",
    "ConflictNet",
    "ConflictPolicy",
    "MaskedQNetwork",
    "StateExtractor",
    "apply_mask",
    "build_network",
]
