"""Training pieces for SB3 / rl-zoo: masked replay, self-play and metrics callbacks.

Names are imported on first use (PEP 562), so that ``cadqn_sb3.training.evaluation``
and the ``cadqn`` command start without importing torch and SB3.
"""

import importlib

_EXPORTS = {
    "TAGS": "cadqn_sb3.training.metrics",
    "SB3_TAGS": "cadqn_sb3.training.metrics",
    "EpisodeMetricsCallback": "cadqn_sb3.training.metrics",
    "MaskedDictReplayBuffer": "cadqn_sb3.training.replay_buffer",
    "relabel_forbidden": "cadqn_sb3.training.replay_buffer",
    "LiveNetworkTeammates": "cadqn_sb3.training.teammates",
    "SelfPlayCallback": "cadqn_sb3.training.self_play",
    "SelfPlayVecEnv": "cadqn_sb3.training.self_play_vec_env",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
