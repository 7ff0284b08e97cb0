"""The two decision policies a mission plugs in, and how the CLI finds them.

A policy is anything with the :class:`DecisionPolicy` shape -- in practice an exported
network loaded by :mod:`cadqn_sb3.portable` (numpy only). The runtime
hands it the raw states from :mod:`cadqn_sb3.core` and the action masks; the policy
builds its network input itself (``core.observation.network_input``), so a robot sees in
a mission exactly what it saw in training.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from cadqn_sb3 import portable
from cadqn_sb3.core import CONFLICT_STATE_SIZE, FREE_STATE_SIZE
from cadqn_sb3.portable.format import STATE_SIZES


@runtime_checkable
class DecisionPolicy(Protocol):
    """A CA-DQN policy: ``act(states (k, state_size) float32, masks (k, 5) bool)`` returns
    ``(k,)`` action ids, never a masked one."""

    game: str
    obs_mode: str
    state_size: int

    def act(self, states: np.ndarray, masks: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class PolicyPair:
    """The conflict policy (12-number state) and the conflict-free policy (2 numbers)."""

    conflict: DecisionPolicy
    conflict_free: DecisionPolicy

    def __post_init__(self) -> None:
        check_policy(self.conflict, "conflict", CONFLICT_STATE_SIZE, "conflict policy")
        check_policy(self.conflict_free, "conflict_free", FREE_STATE_SIZE, "conflict-free policy")


def check_policy(policy: object, game: str, state_size: int, what: str) -> None:
    """Raise ``ValueError`` unless ``policy`` is a :class:`DecisionPolicy` for ``game``."""
    if not isinstance(policy, DecisionPolicy):
        raise ValueError(f"{what} must provide game, obs_mode, state_size and act(states, masks)")
    if policy.game != game or policy.state_size != state_size:
        raise ValueError(
            f"{what} must be a {game!r} policy with {state_size} state numbers, "
            f"got a {policy.game!r} policy with {policy.state_size}"
        )


def load_policy(spec: str, game: str, option: str) -> DecisionPolicy:
    """A ``game`` policy from a shipped name (:func:`cadqn_sb3.portable.aliases`) or a
    path to an exported policy; ``option`` names the CLI option in errors."""
    shipped = portable.aliases(game)
    if spec in shipped:
        policy = portable.load_pretrained(shipped[spec])
    elif not Path(spec).exists():
        raise ValueError(f"{option}: expected one of {sorted(shipped)} or an existing policy path, got {spec!r}")
    else:
        try:
            policy = portable.load(spec)
        except (OSError, ValueError) as err:
            raise ValueError(f"{option}: cannot load policy {spec!r}: {err}") from None
    check_policy(policy, game, STATE_SIZES[game], option)
    return policy


def load_policy_pair(conflict: str = "extended", conflict_free: str = "default") -> PolicyPair:
    """The policies for ``cadqn mission``: shipped ones by name, or exported files."""
    return PolicyPair(
        load_policy(conflict, "conflict", "--conflict-policy"),
        load_policy(conflict_free, "conflict_free", "--free-policy"),
    )
