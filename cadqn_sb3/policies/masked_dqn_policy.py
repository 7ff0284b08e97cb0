"""SB3 DQN policies for CA-DQN: the paper's networks, reading ``obs["state"]`` only, with
action masking from ``obs["action_mask"]`` wherever a max over actions is taken.

* Greedy action (``_predict``): argmax over available actions.
* TD target: the target network's forward masks, so ``max_a' Q(s', a'|θ')`` in SB3's
  ``DQN.train`` ranges over the next state's available actions only.
* The online network's forward is left unmasked: a forbidden action stored by uniform
  exploration (the env plays it as STAY) then still gets a finite TD error.
  :class:`~cadqn_sb3.training.MaskedDictReplayBuffer` relabels such actions as STAY.

Use by dotted path from a zoo YAML (``policy: cadqn_sb3.policies.ConflictPolicy``);
``DQN.load`` restores them with no extra arguments.
"""

from typing import Any, ClassVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork
from torch import nn

from cadqn_sb3.policies.networks import build_network, fit_widths

#: Q-value given to forbidden actions: far below any return, finite so no NaN arises.
MASKED_Q = -1e8


class StateExtractor(BaseFeaturesExtractor):
    """Passes ``obs["state"]`` through unchanged; the network never reads the mask key."""

    def __init__(self, observation_space: spaces.Dict):
        if not isinstance(observation_space, spaces.Dict) or "state" not in observation_space.spaces:
            raise ValueError(
                f"CA-DQN policies need a Dict observation with 'state' and 'action_mask', got {observation_space}"
            )
        super().__init__(observation_space, features_dim=int(observation_space["state"].shape[0]))

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        return observations["state"].float()


def apply_mask(q_values: th.Tensor, action_mask: th.Tensor) -> th.Tensor:
    """``q_values`` with every forbidden action (mask 0) set to :data:`MASKED_Q`."""
    return th.where(action_mask.bool(), q_values, th.full_like(q_values, MASKED_Q))


class MaskedQNetwork(QNetwork):
    """A :class:`QNetwork` whose body is a CA-DQN network and whose greedy choice is masked.

    :param architecture: ``"conflict"`` or ``"conflict_free"``.
    :param head: ``"linear"`` (default) or ``"softmax"`` (the paper's, for comparison).
    :param bias: whether the layers have biases (the paper's equation shows none).
    :param mask_forward: mask ``forward`` too (the target network does, so the TD target
        maximises over available actions only).
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        normalize_images: bool = True,
        architecture: str = "conflict",
        head: str = "linear",
        bias: bool = True,
        mask_forward: bool = False,
    ) -> None:
        super().__init__(
            observation_space, action_space, features_extractor, features_dim, net_arch, activation_fn, normalize_images
        )
        self.architecture = architecture
        self.head = head
        self.bias = bias
        self.mask_forward = mask_forward
        self.q_net = build_network(architecture, features_dim, self.net_arch, int(action_space.n), head, bias)

    def forward(self, obs: PyTorchObs) -> th.Tensor:
        q_values = self.q_net(self.extract_features(obs, self.features_extractor))
        return apply_mask(q_values, obs["action_mask"]) if self.mask_forward else q_values

    def _predict(self, observation: PyTorchObs, deterministic: bool = True) -> th.Tensor:
        q_values = apply_mask(
            self.q_net(self.extract_features(observation, self.features_extractor)), observation["action_mask"]
        )
        return q_values.argmax(dim=1).reshape(-1)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(architecture=self.architecture, head=self.head, bias=self.bias, mask_forward=self.mask_forward)
        return data


class CADQNPolicy(DQNPolicy):
    """DQN policy with a CA-DQN network and action masking (see the module docstring).

    :param net_arch: hidden widths — 4 for the conflict network (layers 1, 2, 3, 5),
        2 for the conflict-free network; a shorter list is filled up with its last width
        (:func:`~cadqn_sb3.policies.networks.fit_widths`), so rl-zoo's ``-optimize``
        proposals such as ``[64, 64]`` fit either network.
    :param architecture: ``"conflict"`` or ``"conflict_free"``.
    :param head: ``"linear"`` or ``"softmax"``.
    :param bias: whether the layers have biases.

    Other parameters as :class:`~stable_baselines3.dqn.policies.DQNPolicy`.
    """

    q_net: MaskedQNetwork
    q_net_target: MaskedQNetwork
    default_architecture = "conflict"
    default_net_arch: ClassVar[list[int]] = [64, 64, 64, 64]

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        features_extractor_class: type[BaseFeaturesExtractor] = StateExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        architecture: str | None = None,
        head: str = "linear",
        bias: bool = True,
    ) -> None:
        self.architecture = architecture or self.default_architecture
        self.head = head
        self.bias = bias
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            fit_widths(self.architecture, net_arch if net_arch is not None else self.default_net_arch),
            activation_fn,
            features_extractor_class,
            features_extractor_kwargs,
            normalize_images,
            optimizer_class,
            optimizer_kwargs,
        )

    def make_q_net(self, mask_forward: bool = False) -> MaskedQNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        net_args.update(architecture=self.architecture, head=self.head, bias=self.bias, mask_forward=mask_forward)
        return MaskedQNetwork(**net_args).to(self.device)

    def _build(self, lr_schedule: Schedule) -> None:
        self.q_net = self.make_q_net(mask_forward=False)
        self.q_net_target = self.make_q_net(mask_forward=True)
        self.q_net_target.load_state_dict(self.q_net.state_dict())
        self.q_net_target.set_training_mode(False)
        self.optimizer = self.optimizer_class(self.q_net.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(architecture=self.architecture, head=self.head, bias=self.bias)
        return data


class ConflictPolicy(CADQNPolicy):
    """The conflict-scenario policy: skip-connected tanh network, 4 hidden widths."""

    default_architecture = "conflict"
    default_net_arch: ClassVar[list[int]] = [64, 64, 64, 64]


class ConflictFreePolicy(CADQNPolicy):
    """The conflict-free policy: two tanh hidden layers."""

    default_architecture = "conflict_free"
    default_net_arch: ClassVar[list[int]] = [32, 32]
