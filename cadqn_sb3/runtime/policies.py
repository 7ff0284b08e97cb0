"""The two decision policies a mission plugs in, and how the CLI finds them.

A policy is anything with the :class:`DecisionPolicy` shape -- in practice an exported
network loaded by :mod:`cadqn_sb3.runtime.policy_runner` (numpy only). The runtime
hands it the raw states from :mod:`cadqn_sb3.core` and the action masks; the policy
builds its network input itself (``core.observation.network_input``), so a robot sees in
a mission exactly what it saw in training.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from cadqn_sb3.core import CONFLICT_STATE_SIZE, FREE_STATE_SIZE

#: ``--conflict-policy`` names of the shipped conflict policies.
CONFLICT_PRETRAINED = {"paper": "conflict_paper", "extended": "conflict_extended"}
FREE_PRETRAINED = "conflict_free"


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


def _runner():
    try:
        from cadqn_sb3.runtime import policy_runner
    except ImportError as err:
        raise ValueError(f"policies cannot be loaded: cadqn_sb3.runtime.policy_runner is not available ({err})") from None
    return policy_runner


def load_policy(spec: str, pretrained: dict[str, str], option: str) -> DecisionPolicy:
    """A policy from a shipped name (a key of ``pretrained``) or a path to an exported
    policy; ``option`` names the CLI option in errors."""
    runner = _runner()
    if spec in pretrained:
        return runner.load_pretrained(pretrained[spec])
    if not Path(spec).exists():
        raise ValueError(f"{option}: expected one of {sorted(pretrained)} or an existing policy path, got {spec!r}")
    try:
        return runner.load(spec)
    except (OSError, ValueError) as err:
        raise ValueError(f"{option}: cannot load policy {spec!r}: {err}") from None


def load_policy_pair(conflict: str = "extended", conflict_free: str = "default") -> PolicyPair:
    """The policies for ``cadqn mission``: shipped ones by name, or exported files."""
    pair = []
    for spec, names, option, game, size in (
        (conflict, CONFLICT_PRETRAINED, "--conflict-policy", "conflict", CONFLICT_STATE_SIZE),
        (conflict_free, {"default": FREE_PRETRAINED}, "--free-policy", "conflict_free", FREE_STATE_SIZE),
    ):
        policy = load_policy(spec, names, option)
        check_policy(policy, game, size, option)
        pair.append(policy)
    return PolicyPair(*pair)
