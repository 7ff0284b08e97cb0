"""Loading an untrusted ``.safetensors`` policy: the file holds no code, and every defect —
truncation, random bytes, a header length that lies, no or bad metadata, wrong shapes or
dtypes, NaN/inf, extra or missing tensors, a header that lies, a FIFO, a file too large —
is one PolicyFileError saying what is wrong."""

import json
import struct
from pathlib import Path

import numpy as np
import pytest
import safetensors.numpy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cadqn_sb3.portable import PolicyFileError, load
from cadqn_sb3.portable import format as policy_format
from factories import header_paths, json_values, load_error_with_a_fifo_at, make_policy, safetensors_bytes, with_value

FUZZ = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
HEADER, ARRAYS = make_policy("conflict", "extended", seed=0)
FILE = safetensors_bytes(HEADER, ARRAYS)


def load_bytes(tmp_path: Path, data: bytes):
    path = tmp_path / "policy.safetensors"
    path.write_bytes(data)
    return load(path)


def expect_error(tmp_path: Path, data: bytes, match: str | None = None) -> str:
    """Load ``data`` as a policy file and return the one-line PolicyFileError message."""
    with pytest.raises(PolicyFileError, match=match) as err:
        load_bytes(tmp_path, data)
    message = str(err.value)
    assert "\n" not in message and "policy.safetensors: " in message
    return message


def test_an_untampered_policy_loads(tmp_path):
    assert load_bytes(tmp_path, FILE).input_size == 17


# -- the file ------------------------------------------------------------------------


@FUZZ
@given(cut=st.integers(0, len(FILE) - 1))
def test_a_truncated_file_is_refused(tmp_path, cut):
    expect_error(tmp_path, FILE[:cut])


@FUZZ
@given(data=st.binary(max_size=2000))
def test_random_bytes_are_refused(tmp_path, data):
    expect_error(tmp_path, data)


@FUZZ
@given(position=st.integers(0, len(FILE) - 1), value=st.integers(0, 255))
def test_a_corrupted_byte_is_refused_or_changes_only_the_weights(tmp_path, position, value):
    damaged = FILE[:position] + bytes([value]) + FILE[position + 1 :]
    assume(damaged != FILE)
    try:
        policy = load_bytes(tmp_path, damaged)
    except PolicyFileError:
        return
    # a weight's byte (or the JSON's padding) changed: a finite, bounded network of the same shape
    assert policy.q_values(np.ones((1, 17), np.float32)).shape == (1, 5)


@pytest.mark.parametrize("length", [2**63, 2**40, len(FILE)], ids=["huge", "large", "past-the-end"])
def test_a_header_length_that_lies_is_refused_without_allocating_it(tmp_path, length):
    expect_error(tmp_path, struct.pack("<Q", length) + FILE[8:], "not a safetensors file")


def test_a_file_larger_than_the_cap_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    monkeypatch.setattr(policy_format, "MAX_WEIGHTS_BYTES", len(FILE) - 1)
    expect_error(tmp_path, FILE, "larger than")


def test_a_fifo_in_place_of_the_file_is_refused_at_once(tmp_path):
    path = tmp_path / "policy.safetensors"
    assert "is not a regular file" in load_error_with_a_fifo_at(path, path)


def test_a_missing_file_is_a_policy_file_error(tmp_path):
    with pytest.raises(PolicyFileError, match=r"cannot read the policy file absent\.safetensors"):
        load(tmp_path / "absent.safetensors")


# -- the metadata --------------------------------------------------------------------


@pytest.mark.parametrize(
    "metadata, match",
    [
        (None, "has no 'cadqn_policy' entry"),
        ({"format": "pt"}, "has no 'cadqn_policy' entry"),
        ({"cadqn_policy": "{not json"}, "not a JSON policy header"),
        ({"cadqn_policy": "[1, 2, 3]"}, "header must be a JSON object, got list"),
        ({"cadqn_policy": "[" * 100_000}, "not a JSON policy header"),
    ],
    ids=["none", "other", "not-json", "a-list", "deeply-nested"],
)
def test_missing_or_unreadable_metadata_is_refused(tmp_path, metadata, match):
    expect_error(tmp_path, safetensors.numpy.save(ARRAYS, metadata=metadata), match)


PATHS = [p for p in header_paths(HEADER) if p[0] != "provenance"]


@FUZZ
@given(path=st.sampled_from(PATHS), value=json_values)
def test_a_header_field_replaced_by_any_json_value_is_refused_or_equivalent(tmp_path, path, value):
    lied = with_value(HEADER, path, value)
    try:
        policy = load_bytes(tmp_path, safetensors_bytes(lied, ARRAYS))
    except PolicyFileError:
        return
    assert json.dumps(lied, sort_keys=True) == json.dumps(HEADER, sort_keys=True)  # only the true value loads
    assert policy.input_size == 17


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("format_version", 1, "must have format_version 2, got 1"),
        ("format_version", 3, "format_version 3 is not supported"),
        ("weights", {"file": "policy.npz", "sha256": "0" * 64}, "header field 'weights' belongs to format_version 1"),
        ("game", "chess", r"'game' must be one of \['conflict', 'conflict_free'\]"),
        ("input_size", 12, "input_size must be 17"),
        ("bias", False, r"unexpected \['layer1.bias'"),
        ("onnx", {"file": "../policy.onnx", "sha256": "0" * 64}, "plain file name beside the header"),
    ],
)
def test_a_header_that_lies_is_refused_with_what_is_valid(tmp_path, field, value, match):
    expect_error(tmp_path, safetensors_bytes(HEADER | {field: value}, ARRAYS), match)


# -- the tensors ---------------------------------------------------------------------


@FUZZ
@given(name=st.sampled_from(sorted(ARRAYS)), index=st.integers(0, 10**6), bad=st.sampled_from([np.nan, np.inf, -np.inf]))
def test_nan_or_infinite_weights_are_refused_in_one_line(tmp_path, name, index, bad):
    array = ARRAYS[name].copy()
    array.flat[index % array.size] = bad
    expect_error(tmp_path, safetensors_bytes(HEADER, {**ARRAYS, name: array}), f"array '{name}' has NaN or infinite values")


@FUZZ
@given(name=st.sampled_from(sorted(ARRAYS)), data=st.data())
def test_a_tensor_of_the_wrong_shape_is_refused(tmp_path, name, data):
    shape = data.draw(st.lists(st.integers(0, 9), min_size=0, max_size=3).map(tuple))
    assume(shape != ARRAYS[name].shape)
    message = expect_error(tmp_path, safetensors_bytes(HEADER, {**ARRAYS, name: np.zeros(shape, np.float32)}), name)
    assert str(ARRAYS[name].shape) in message


@pytest.mark.parametrize("dtype", [np.int32, np.float16, np.bool_, np.uint8])
def test_tensors_of_other_dtypes_are_refused(tmp_path, dtype):
    bad = np.zeros(ARRAYS["layer1.bias"].shape, dtype=dtype)
    expect_error(tmp_path, safetensors_bytes(HEADER, {**ARRAYS, "layer1.bias": bad}), "must be float32 or float64")


@pytest.mark.parametrize(
    "arrays, match",
    [
        ({k: v for k, v in ARRAYS.items() if k != "layer3.weight"}, r"missing \['layer3.weight'\]"),
        ({**ARRAYS, "layer6.weight": np.zeros((2, 2), np.float32)}, r"unexpected \['layer6.weight'\]"),
    ],
    ids=["missing", "extra"],
)
def test_missing_or_extra_tensors_are_named(tmp_path, arrays, match):
    expect_error(tmp_path, safetensors_bytes(HEADER, arrays), match)


@pytest.mark.parametrize("value", [3e38, 1e31])
def test_finite_weights_that_would_overflow_the_q_values_are_refused(tmp_path, value):
    arrays = {k: v.copy() for k, v in ARRAYS.items()}
    arrays["output.weight"][2, 0] = value
    expect_error(tmp_path, safetensors_bytes(HEADER, arrays), r"layer 'output' can reach .* would overflow")


def test_a_pickle_in_place_of_the_file_is_refused_and_never_unpickled(tmp_path):
    import pickle

    marker = tmp_path / "pwned"
    expect_error(
        tmp_path, pickle.dumps(type("X", (), {"__reduce__": lambda self: (Path.touch, (marker,))})()), "not a safetensors file"
    )
    assert not marker.exists()


@pytest.mark.parametrize("name", ["policy.txt", "policy"])
def test_a_path_that_is_no_policy_file_is_refused(tmp_path, name):
    with pytest.raises(PolicyFileError, match=r"expected an exported policy's .safetensors file \(or a legacy .json header\)"):
        load(tmp_path / name)
