"""The greedy double the runtime tests use in place of the exported policies."""

import numpy as np

from cadqn_sb3.core import Action
from cadqn_sb3.runtime import DecisionPolicy
from doubles import GreedyPolicy


def test_double_follows_the_protocol_and_the_masks():
    policy = GreedyPolicy("conflict_free")
    assert isinstance(policy, DecisionPolicy)
    states = np.array([[1, 0], [1, -1], [0, 0], [-1, 1]], dtype=np.float32)
    masks = np.array([[1, 1, 0, 1, 1], [1, 1, 0, 1, 1], [1, 1, 1, 1, 1], [0, 1, 1, 1, 1]], dtype=bool)
    assert policy.act(states, masks).tolist() == [
        Action.UP,
        Action.UP,
        Action.STAY,
        Action.DOWN,
    ]  # sidestep, progress, stay, progress
