"""Training pieces for SB3 / rl-zoo: masked replay, self-play and metrics callbacks."""

from cadqn_sb3.training.metrics import TAGS, EpisodeMetricsCallback
from cadqn_sb3.training.replay_buffer import MaskedDictReplayBuffer, relabel_forbidden
from cadqn_sb3.training.self_play import LiveNetworkTeammates, SelfPlayCallback

__all__ = [
    "TAGS",
    "EpisodeMetricsCallback",
    "LiveNetworkTeammates",
    "MaskedDictReplayBuffer",
    "SelfPlayCallback",
    "relabel_forbidden",
]
