"""Portable CA-DQN policies, numpy only: the file format and its checks
(:mod:`~cadqn_sb3.portable.format`), the runner (:mod:`~cadqn_sb3.portable.runner`) and
the one registry of shipped policies (:mod:`~cadqn_sb3.portable.shipped`) -- what a
robot installs. Never imports torch, SB3 or Gymnasium.
"""

from cadqn_sb3.portable.format import (
    FORMAT_NAME,
    FORMAT_VERSION,
    LegacyFormatWarning,
    PolicyFileError,
    check_arrays,
    check_header,
)
from cadqn_sb3.portable.runner import Policy, load
from cadqn_sb3.portable.shipped import PRETRAINED_DIR, SHIPPED, ShippedPolicy, aliases, load_pretrained

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "PRETRAINED_DIR",
    "SHIPPED",
    "LegacyFormatWarning",
    "Policy",
    "PolicyFileError",
    "ShippedPolicy",
    "aliases",
    "check_arrays",
    "check_header",
    "load",
    "load_pretrained",
]
