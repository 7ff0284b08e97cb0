"""cadqn_sb3.portable: an exported policy run with numpy only.

The policies here are written by hand (header literal, random weights), so these tests
need neither torch nor SB3; the helpers that write them are in ``tests/factories.py``.
"""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cadqn_sb3.core import ACTION_NAMES, Action
from cadqn_sb3.core.observation import network_input
from cadqn_sb3.portable import LegacyFormatWarning, Policy, PolicyFileError, load, load_pretrained, shipped
from factories import legacy_header, load_legacy_quietly, make_policy, write_legacy_policy, write_policy


def reference_q(game: str, arrays: dict, x: np.ndarray, bias: bool = True) -> np.ndarray:
    """The paper's networks written out by hand, float64: the runner's oracle."""
    a = {k: v.astype(np.float64) for k, v in arrays.items()}

    def layer(name, h):
        return h @ a[f"{name}.weight"].T + (a[f"{name}.bias"] if bias else 0.0)

    h1 = np.tanh(layer("layer1", x))
    if game == "conflict_free":
        return layer("output", np.tanh(layer("layer2", h1)))
    h3 = np.tanh(layer("layer3", np.tanh(layer("layer2", h1))))
    return layer("output", np.tanh(layer("layer5", np.concatenate([h3, h1], axis=-1))))


def random_inputs(rng: np.random.Generator, k: int, state_size: int) -> tuple[np.ndarray, np.ndarray]:
    """``k`` states with entries in {-1, 0, 1} and random masks that always allow STAY."""
    states = rng.integers(-1, 2, size=(k, state_size)).astype(np.float32)
    masks = rng.random((k, 5)) < 0.5
    masks[:, Action.STAY] = True
    return states, masks


GAMES = [("conflict", "paper"), ("conflict", "extended"), ("conflict_free", "paper")]


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("policies")


@pytest.mark.parametrize("game, obs_mode", GAMES)
@pytest.mark.parametrize("bias", [True, False])
def test_q_values_match_the_paper_network_written_by_hand(policy_dir, game, obs_mode, bias):
    header, arrays = make_policy(game, obs_mode, bias=bias)
    policy = load(write_policy(policy_dir / f"{game}-{obs_mode}-{bias}", header, arrays))
    states, masks = random_inputs(np.random.default_rng(1), 50, policy.state_size)
    x = network_input(states, masks, obs_mode)
    q = policy.q_values(x)
    assert q.shape == (50, 5) and q.dtype == np.float32
    np.testing.assert_allclose(q, reference_q(game, arrays, x, bias), atol=1e-5)


def test_loaded_policy_reports_its_header(policy_dir):
    header, arrays = make_policy("conflict", "extended")
    policy = load(write_policy(policy_dir / "attrs", header, arrays))
    assert (policy.game, policy.obs_mode, policy.state_size, policy.input_size) == ("conflict", "extended", 12, 17)
    assert policy.action_names == ACTION_NAMES
    assert policy.header["provenance"] == {"made_by": "tests"}


def test_a_legacy_policy_loads_the_same_network_with_a_deprecation_warning(policy_dir):
    header, arrays = make_policy("conflict_free", "paper")
    path = write_legacy_policy(policy_dir / "legacy", legacy_header(header), arrays)
    x = np.array([[1.0, -1.0], [0.0, 1.0]], dtype=np.float32)
    with pytest.warns(LegacyFormatWarning, match=r"policy.json: the .json \+ .npz policy format is deprecated .*cadqn export"):
        old = load(path)
    np.testing.assert_array_equal(old.q_values(x), load(write_policy(policy_dir / "new", header, arrays)).q_values(x))
    np.testing.assert_array_equal(load_legacy_quietly(path.with_suffix(".npz")).q_values(x), old.q_values(x))


@pytest.mark.parametrize("game, obs_mode", GAMES)
def test_act_is_the_masked_argmax_of_q(game, obs_mode):
    header, arrays = make_policy(game, obs_mode, seed=3)
    policy = Policy(header, arrays)
    states, masks = random_inputs(np.random.default_rng(2), 200, policy.state_size)
    q = reference_q(game, arrays, network_input(states, masks, obs_mode))
    expected = np.where(masks, q, -np.inf).argmax(axis=1)
    actions = policy.act(states, masks)
    assert actions.shape == (200,)
    np.testing.assert_array_equal(actions, expected)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**16), mask_bits=st.lists(st.integers(1, 31), min_size=1, max_size=8))
def test_act_never_picks_a_masked_action(seed, mask_bits):
    header, arrays = make_policy("conflict", "extended", seed=seed)
    policy = Policy(header, arrays)
    masks = np.array([[(bits >> a) & 1 for a in range(5)] for bits in mask_bits], dtype=bool)
    states = np.random.default_rng(seed).integers(-1, 2, size=(len(masks), 12)).astype(np.float32)
    actions = policy.act(states, masks)
    assert masks[np.arange(len(masks)), actions].all()


def test_one_state_gives_an_int_equal_to_its_batch_row():
    header, arrays = make_policy("conflict", "paper", seed=4)
    policy = Policy(header, arrays)
    states, masks = random_inputs(np.random.default_rng(5), 20, 12)
    batch = policy.act(states, masks)
    singles = [policy.act(s, m) for s, m in zip(states, masks, strict=True)]
    assert all(type(a) is int for a in singles)
    assert singles == batch.tolist()


def test_masks_may_be_int8_as_the_envs_give_them():
    header, arrays = make_policy("conflict_free", "paper", seed=6)
    policy = Policy(header, arrays)
    states, masks = random_inputs(np.random.default_rng(6), 30, 2)
    np.testing.assert_array_equal(policy.act(states, masks.astype(np.int8)), policy.act(states, masks))


@pytest.mark.parametrize("head", ["linear", "softmax"])
def test_action_probabilities_are_a_distribution_over_available_actions(head):
    header, arrays = make_policy("conflict", "extended", head=head, seed=7)
    policy = Policy(header, arrays)
    states, masks = random_inputs(np.random.default_rng(8), 100, 12)
    p = policy.action_probabilities(states, masks)
    assert p.shape == (100, 5)
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-6)
    assert (p[~masks] == 0).all() and (p[masks] > 0).all()
    np.testing.assert_array_equal(p.argmax(axis=1), policy.act(states, masks))


def test_action_probabilities_are_the_softmax_of_the_available_q_values():
    header, arrays = make_policy("conflict_free", "paper", seed=9)
    policy = Policy(header, arrays)
    state, mask = np.array([1.0, -1.0], dtype=np.float32), np.array([False, True, True, False, True])
    q = policy.q_values(state)[mask]
    expected = np.zeros(5)
    expected[mask] = np.exp(q) / np.exp(q).sum()
    np.testing.assert_allclose(policy.action_probabilities(state, mask), expected, rtol=1e-6)


def test_softmax_head_outputs_probabilities_as_the_torch_body_does():
    header, arrays = make_policy("conflict", "paper", head="softmax", seed=10)
    x = np.random.default_rng(10).integers(-1, 2, size=(40, 12)).astype(np.float32)
    logits = reference_q("conflict", arrays, x)
    expected = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(Policy(header, arrays).q_values(x), expected, atol=1e-6)


@pytest.mark.parametrize(
    "states, masks, match",
    [
        (np.zeros((3, 17)), np.ones((3, 5), bool), r"states must have shape \(k, 12\)"),
        (np.zeros((3, 12)), np.ones((3, 4), bool), r"masks \(k, 5\)"),
        (np.zeros((3, 12)), np.ones((2, 5), bool), r"masks \(k, 5\)"),
        (np.zeros((1, 1, 12)), np.ones((1, 1, 5), bool), r"states must have shape"),
    ],
)
def test_act_rejects_wrong_shapes_naming_the_expected_ones(states, masks, match):
    policy = Policy(*make_policy("conflict", "extended"))
    with pytest.raises(ValueError, match=match):
        policy.act(states, masks)


@pytest.mark.parametrize("single", [True, False])
@pytest.mark.parametrize("method", ["act", "action_probabilities"])
def test_a_mask_that_allows_nothing_is_an_error_not_a_forbidden_action(single, method):
    policy = Policy(*make_policy("conflict_free", "paper"))
    states, masks = np.zeros((2, 2), np.float32), np.array([[0, 0, 0, 0, 1], [0, 0, 0, 0, 0]], dtype=bool)
    args = (states[1], masks[1]) if single else (states, masks)
    with pytest.raises(ValueError, match="allow at least one action"):
        getattr(policy, method)(*args)


def test_q_values_rejects_raw_states_in_extended_mode():
    policy = Policy(*make_policy("conflict", "extended"))
    with pytest.raises(ValueError, match=r"network inputs must have shape \(k, 17\)"):
        policy.q_values(np.zeros((2, 12)))


def test_float64_weights_are_accepted():
    header, arrays = make_policy("conflict_free", "paper", seed=11)
    x = np.array([[1.0, 0.0]], dtype=np.float32)
    wide = Policy(header, {k: v.astype(np.float64) for k, v in arrays.items()})
    np.testing.assert_allclose(wide.q_values(x), Policy(header, arrays).q_values(x), atol=1e-6)


# -- shipped policies ----------------------------------------------------------------


def test_load_pretrained_names_the_valid_names_for_an_unknown_one():
    with pytest.raises(
        ValueError, match=r"unknown pretrained policy 'conflict'.*conflict_extended.*conflict_free.*conflict_paper"
    ):
        load_pretrained("conflict")


@pytest.mark.parametrize("obs_mode, error", [("paper", None), ("extended", "is a conflict/extended policy, expected")])
def test_load_pretrained_reads_cadqn_sb3_pretrained_and_checks_its_game(monkeypatch, tmp_path, obs_mode, error):
    header, arrays = make_policy("conflict", obs_mode)
    write_policy(tmp_path / "conflict_paper", header, arrays)
    monkeypatch.setattr(shipped, "PRETRAINED_DIR", tmp_path)
    if error:
        with pytest.raises(PolicyFileError, match=error):
            load_pretrained("conflict_paper")
    else:
        policy = load_pretrained("conflict_paper")
        assert (policy.game, policy.obs_mode) == ("conflict", "paper")


def test_load_pretrained_says_how_to_make_a_missing_policy(monkeypatch, tmp_path):
    monkeypatch.setattr(shipped, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(PolicyFileError, match=r"'conflict_free' is not installed.*cadqn export .*model\.zip"):
        load_pretrained("conflict_free")
