"""The CA-DQN Q-networks and the action-masked SB3 policies."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DQN

import cadqn_sb3  # noqa: F401  (registers the envs)
from cadqn_sb3.policies import (
    MASKED_Q,
    ConflictFreeNet,
    ConflictFreePolicy,
    ConflictNet,
    ConflictPolicy,
    apply_mask,
    build_network,
)
from cadqn_sb3.policies.networks import fit_widths
from cadqn_sb3.training import MaskedDictReplayBuffer


def test_conflict_net_layer_shapes_and_skip_concatenation():
    net = ConflictNet(12, [8, 7, 6, 5])
    assert net.layer1.weight.shape == (8, 12)
    assert net.layer2.weight.shape == (7, 8)
    assert net.layer3.weight.shape == (6, 7)
    assert net.layer5.weight.shape == (5, 6 + 8)  # layer 4 = [h3, h1] has no weights
    assert net.output.weight.shape == (5, 5)


def test_conflict_net_computes_the_papers_equations():
    th.manual_seed(0)
    net = ConflictNet(12, [8, 7, 6, 5])
    x = th.randn(3, 12)
    h1 = th.tanh(net.layer1(x))
    h3 = th.tanh(net.layer3(th.tanh(net.layer2(h1))))
    h5 = th.tanh(net.layer5(th.cat([h3, h1], dim=1)))
    th.testing.assert_close(net(x), net.output(h5))


def test_conflict_free_net_is_two_tanh_layers():
    th.manual_seed(0)
    net = ConflictFreeNet(2, [4, 3])
    x = th.randn(5, 2)
    expected = net.output(th.tanh(net.layer2(th.tanh(net.layer1(x)))))
    th.testing.assert_close(net(x), expected)


def test_softmax_head_outputs_a_distribution():
    net = build_network("conflict", 12, [8, 8, 8, 8], head="softmax")
    out = net(th.randn(4, 12))
    th.testing.assert_close(out.sum(dim=1), th.ones(4))
    assert (out >= 0).all()


def test_bias_flag_removes_biases():
    net = build_network("conflict", 12, [8, 8, 8, 8], bias=False)
    assert all(not name.endswith("bias") for name, _ in net.named_parameters())


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(architecture="mlp", n_inputs=12, widths=[8, 8, 8, 8]), "architecture"),
        (dict(architecture="conflict", n_inputs=12, widths=[8, 8]), "net_arch"),
        (dict(architecture="conflict_free", n_inputs=2, widths=[8, 0]), "net_arch"),
        (dict(architecture="conflict", n_inputs=12, widths=[8, 8, 8, 8], head="sigmoid"), "head"),
    ],
)
def test_build_network_rejects_bad_settings(kwargs, word):
    with pytest.raises(ValueError, match=word):
        build_network(**kwargs)


def test_apply_mask_sets_forbidden_to_large_finite_negative():
    q = th.tensor([[1.0, 2.0, 3.0, 4.0, 5.0]])
    mask = th.tensor([[1, 0, 1, 0, 1]], dtype=th.int8)
    out = apply_mask(q, mask)
    assert out.tolist() == [[1.0, MASKED_Q, 3.0, MASKED_Q, 5.0]]
    assert th.isfinite(out).all()


def _model(env_id="CADQN-Conflict-v0", policy=ConflictPolicy, **env_kwargs):
    env = gym.make(env_id, **env_kwargs)
    return DQN(policy, env, learning_starts=0, replay_buffer_class=MaskedDictReplayBuffer, seed=0, device="cpu")


def _obs_batch(state_size, masks):
    masks = np.asarray(masks, dtype=np.int8)
    rng = np.random.default_rng(0)
    states = rng.uniform(-1, 1, (len(masks), state_size)).astype(np.float32)
    return {"state": th.as_tensor(states), "action_mask": th.as_tensor(masks)}


ALL_MASKS = [[int(b) for b in f"{m:05b}"[:4]] + [1] for m in range(0, 32, 2)]  # STAY always on


def test_greedy_action_is_never_forbidden_even_when_the_forbidden_q_is_highest():
    model = _model()
    q_net = model.policy.q_net
    with th.no_grad():
        q_net.q_net.output.bias.copy_(th.tensor([100.0, 100.0, 100.0, 100.0, -100.0]))
        obs = _obs_batch(12, ALL_MASKS)
        actions = q_net._predict(obs).numpy()
    masks = np.array(ALL_MASKS, dtype=bool)
    assert masks[np.arange(len(masks)), actions].all()
    # where some move is allowed the boosted move wins, else STAY
    assert (actions[masks[:, :4].any(axis=1)] != 4).all()


def test_td_target_maximises_over_available_actions_only():
    model = _model()
    with th.no_grad():
        model.policy.q_net_target.q_net.output.bias.copy_(th.tensor([50.0, 0.0, 0.0, 0.0, 0.0]))
        model.policy.q_net_target.q_net.output.weight.zero_()
        obs = _obs_batch(12, [[0, 1, 1, 0, 1], [1, 1, 1, 0, 1]])
        next_q = model.q_net_target(obs).max(dim=1).values
    assert next_q.tolist() == pytest.approx([0.0, 50.0])


def test_online_forward_is_unmasked_so_stored_forbidden_actions_stay_finite():
    model = _model()
    with th.no_grad():
        q = model.q_net(_obs_batch(12, [[0, 0, 0, 0, 1]]))
    assert (q > MASKED_Q / 2).all()


@pytest.mark.parametrize(
    "env_id, policy, kwargs, size",
    [
        ("CADQN-Conflict-v0", ConflictPolicy, {}, 12),
        ("CADQN-Conflict-v0", ConflictPolicy, {"obs_mode": "extended"}, 17),
        ("CADQN-ConflictFree-v0", ConflictFreePolicy, {}, 2),
    ],
)
def test_network_reads_the_state_key_only(env_id, policy, kwargs, size):
    model = _model(env_id, policy, **kwargs)
    first = model.policy.q_net.q_net.layer1
    assert first.in_features == size


def test_widths_are_settings():
    env = gym.make("CADQN-Conflict-v0")
    model = DQN(ConflictPolicy, env, policy_kwargs=dict(net_arch=[16, 8, 4, 2], head="softmax", bias=False))
    net = model.policy.q_net.q_net
    assert (net.layer1.out_features, net.layer2.out_features, net.layer3.out_features, net.layer5.out_features) == (
        16,
        8,
        4,
        2,
    )
    assert net.head == "softmax" and net.layer1.bias is None


@pytest.mark.parametrize(
    "architecture, net_arch, widths",
    [
        ("conflict", [64, 64], [64, 64, 64, 64]),  # rl-zoo's DQN sampler: "small"
        ("conflict", [400, 300], [400, 300, 300, 300]),  # "big"
        ("conflict", [8, 7, 6, 5], [8, 7, 6, 5]),
        ("conflict", [32], [32, 32, 32, 32]),
        ("conflict_free", [256, 256], [256, 256]),
        ("conflict_free", [16], [16, 16]),
    ],
)
def test_a_shorter_net_arch_is_filled_up_with_its_last_width(architecture, net_arch, widths):
    assert fit_widths(architecture, net_arch) == widths


@pytest.mark.parametrize(
    "architecture, net_arch",
    [
        ("conflict", [8, 8, 8, 8, 8]),
        ("conflict_free", [256, 256, 256]),
        ("conflict", []),
        ("conflict", [8, 0]),
        ("conflict", [8.5]),
        ("conflict", [True]),
    ],
)
def test_an_unusable_net_arch_is_refused_naming_what_is_valid(architecture, net_arch):
    with pytest.raises(ValueError, match="positive integer widths"):
        fit_widths(architecture, net_arch)


def test_the_samplers_two_widths_build_and_reload_as_the_full_conflict_network(tmp_path):
    model = DQN(ConflictPolicy, gym.make("CADQN-Conflict-v0"), policy_kwargs=dict(net_arch=[64, 64]), buffer_size=100)
    net = model.policy.q_net.q_net
    assert (net.layer1.out_features, net.layer3.out_features, net.layer5.out_features) == (64, 64, 64)
    model.save(tmp_path / "model.zip")
    assert DQN.load(tmp_path / "model.zip").policy.net_arch == [64, 64, 64, 64]


LOAD_SCRIPT = """
import sys
import numpy as np
from stable_baselines3 import DQN
m = DQN.load(sys.argv[1])
p = m.policy
obs = {"state": np.zeros((1, 12), np.float32), "action_mask": np.array([[0, 1, 1, 0, 1]], np.int8)}
action, _ = m.predict(obs, deterministic=True)
print(type(p).__name__, p.architecture, p.head, p.bias, p.net_args["net_arch"],
      p.q_net.mask_forward, p.q_net_target.mask_forward, int(action[0]) in (1, 2, 4))
"""


def test_dqn_load_restores_the_policy_in_a_fresh_process(tmp_path):
    env = gym.make("CADQN-Conflict-v0")
    model = DQN(ConflictPolicy, env, policy_kwargs=dict(net_arch=[16, 8, 4, 2], head="softmax"), learning_starts=0)
    model.learn(64)
    path = tmp_path / "model.zip"
    model.save(path)
    out = subprocess.run([sys.executable, "-c", LOAD_SCRIPT, str(path)], capture_output=True, text=True, check=True)
    assert out.stdout.split() == [
        "ConflictPolicy",
        "conflict",
        "softmax",
        "True",
        "[16,",
        "8,",
        "4,",
        "2]",
        "False",
        "True",
        "True",
    ]
