"""What a CA-DQN network reads: ``paper`` (the state alone) or ``extended`` (state + mask).

In ``paper`` mode a conflict policy reads the 12 numbers; in ``extended`` mode the 5
action-mask bits (0/1) follow them, which tells the robot which corner of the 2x2
region it is on (the 12 numbers read clockwise from the robot's own node and so do not).
"""

import numpy as np

from cadqn_sb3.core.actions import N_ACTIONS

OBS_MODES = ("paper", "extended")


def check_obs_mode(obs_mode: str) -> str:
    """Return ``obs_mode`` or raise ``ValueError`` naming the valid modes."""
    if obs_mode not in OBS_MODES:
        raise ValueError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
    return obs_mode


def network_input_size(state_size: int, obs_mode: str) -> int:
    """Length of the network input for a state of ``state_size`` numbers."""
    return state_size + (N_ACTIONS if check_obs_mode(obs_mode) == "extended" else 0)


def network_input(states: np.ndarray, masks: np.ndarray, obs_mode: str) -> np.ndarray:
    """The network input for states ``(..., d)`` and masks ``(..., 5)``, as float32."""
    states = np.asarray(states, dtype=np.float32)
    if check_obs_mode(obs_mode) == "paper":
        return states
    return np.concatenate([states, np.asarray(masks, dtype=np.float32)], axis=-1)
