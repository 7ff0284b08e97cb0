"""The CA-DQN Q-network bodies (plain torch modules).

* Conflict network (paper Fig. "Architecture for DQN in a conflicting scenario"):
  hidden layers 1, 2, 3 and 5 are ``tanh(W h)``; layer 4 has no weights and is the
  concatenation ``[h3, h1]``; then the 5-unit output layer.
* Conflict-free network: two tanh hidden layers, then the output layer.

The output is linear (Q-values); ``head="softmax"`` puts the paper's softmax on it, for
comparison only: a softmax cannot represent negative Q-values (see docs/decisions.md).
"""

import torch as th
from torch import nn

HEADS = ("linear", "softmax")
ARCHITECTURES = ("conflict", "conflict_free")
#: Number of hidden widths each architecture takes (``net_arch``).
N_WIDTHS = {"conflict": 4, "conflict_free": 2}


class ConflictNet(nn.Module):
    """12 (or 17) inputs → tanh h1 → tanh h2 → tanh h3 → [h3, h1] → tanh h5 → 5 outputs."""

    def __init__(self, n_inputs: int, widths: list[int], n_actions: int = 5, head: str = "linear", bias: bool = True):
        super().__init__()
        w1, w2, w3, w5 = widths
        self.layer1 = nn.Linear(n_inputs, w1, bias=bias)
        self.layer2 = nn.Linear(w1, w2, bias=bias)
        self.layer3 = nn.Linear(w2, w3, bias=bias)
        self.layer5 = nn.Linear(w3 + w1, w5, bias=bias)
        self.output = nn.Linear(w5, n_actions, bias=bias)
        self.head = head

    def forward(self, x: th.Tensor) -> th.Tensor:
        h1 = th.tanh(self.layer1(x))
        h2 = th.tanh(self.layer2(h1))
        h3 = th.tanh(self.layer3(h2))
        h4 = th.cat([h3, h1], dim=-1)
        h5 = th.tanh(self.layer5(h4))
        return _head(self.output(h5), self.head)


class ConflictFreeNet(nn.Module):
    """2 inputs → tanh h1 → tanh h2 → 5 outputs."""

    def __init__(self, n_inputs: int, widths: list[int], n_actions: int = 5, head: str = "linear", bias: bool = True):
        super().__init__()
        w1, w2 = widths
        self.layer1 = nn.Linear(n_inputs, w1, bias=bias)
        self.layer2 = nn.Linear(w1, w2, bias=bias)
        self.output = nn.Linear(w2, n_actions, bias=bias)
        self.head = head

    def forward(self, x: th.Tensor) -> th.Tensor:
        h2 = th.tanh(self.layer2(th.tanh(self.layer1(x))))
        return _head(self.output(h2), self.head)


def _head(logits: th.Tensor, head: str) -> th.Tensor:
    return th.softmax(logits, dim=-1) if head == "softmax" else logits


def fit_widths(architecture: str, net_arch: list[int]) -> list[int]:
    """``net_arch`` as the hidden widths of ``architecture``: a shorter list is filled up
    with its last width (``[64, 64]`` -> ``[64, 64, 64, 64]`` for the conflict network,
    ``[400, 300]`` -> ``[400, 300, 300, 300]``), so that the generic two-layer sizes that
    rl-zoo's DQN search space proposes (``-optimize``) build a network; a list with more
    widths than the network has hidden layers, an empty one or a width < 1 is a
    ``ValueError`` naming what is valid."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f"architecture must be one of {ARCHITECTURES}, got {architecture!r}")
    widths, n = list(net_arch), N_WIDTHS[architecture]
    if not 1 <= len(widths) <= n or any(isinstance(w, bool) or int(w) != w or w < 1 for w in widths):
        raise ValueError(
            f"net_arch for the {architecture} network must be 1 to {n} positive integer widths "
            f"(a shorter list is filled up with its last width), got {net_arch}"
        )
    return [int(w) for w in widths] + [int(widths[-1])] * (n - len(widths))


def build_network(
    architecture: str, n_inputs: int, widths: list[int], n_actions: int = 5, head: str = "linear", bias: bool = True
) -> nn.Module:
    """The body for ``architecture`` (``"conflict"`` or ``"conflict_free"``); ``ValueError``
    on an unknown architecture or head or the wrong number of widths."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f"architecture must be one of {ARCHITECTURES}, got {architecture!r}")
    if head not in HEADS:
        raise ValueError(f"head must be one of {HEADS}, got {head!r}")
    widths = list(widths)
    if len(widths) != N_WIDTHS[architecture] or any(int(w) < 1 for w in widths):
        raise ValueError(
            f"net_arch for the {architecture} network must be {N_WIDTHS[architecture]} positive widths, got {widths}"
        )
    cls = ConflictNet if architecture == "conflict" else ConflictFreeNet
    return cls(n_inputs, [int(w) for w in widths], n_actions, head, bias)
