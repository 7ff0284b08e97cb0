"""Loading an untrusted policy of the legacy ``.json`` + ``.npz`` format (still read, with a
deprecation warning, which these tests silence): never unpickles, and every defect —
truncation, random bytes, wrong shapes or dtypes, NaN/inf, object arrays, a header that
lies, a zip that is not an npz, extra or missing arrays — is one PolicyFileError saying
what is wrong.

Most cases re-hash the damaged weights into the header, so that the checks behind the
SHA-256 check are reached as an attacker who controls both files would reach them.
"""

import copy
import io
import json
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cadqn_sb3.portable import PolicyFileError, load
from factories import header_paths, json_values, legacy_header, load_error_with_a_fifo_at, make_policy, npz_bytes, with_value
from factories import write_legacy_policy as write_policy

pytestmark = pytest.mark.filterwarnings("ignore::cadqn_sb3.portable.LegacyFormatWarning")
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
HEADER, ARRAYS = make_policy("conflict", "extended", seed=0)
HEADER = legacy_header(HEADER)
NPZ = npz_bytes(ARRAYS)


def load_written(header: dict, weights: bytes | dict, fix_hash: bool = True):
    with tempfile.TemporaryDirectory() as tmp:
        return load(write_policy(Path(tmp), header, weights, fix_hash=fix_hash))


def expect_error(header: dict, weights: bytes | dict, match: str | None = None, fix_hash: bool = True) -> str:
    """Load and return the PolicyFileError message (any other outcome fails the test)."""
    with pytest.raises(PolicyFileError, match=match) as err:
        load_written(header, weights, fix_hash)
    message = str(err.value)
    assert "\n" not in message
    return message


def test_an_untampered_policy_loads():
    assert load_written(HEADER, NPZ).input_size == 17


# -- the weights file ----------------------------------------------------------------


@FUZZ
@given(cut=st.integers(0, len(NPZ) - 1))
def test_truncated_weights_are_refused(cut):
    expect_error(HEADER, NPZ[:cut])


@FUZZ
@given(data=st.binary(max_size=2000))
def test_random_bytes_as_weights_are_refused(data):
    expect_error(HEADER, data)


@FUZZ
@given(position=st.integers(0, len(NPZ) - 1), value=st.integers(0, 255))
def test_a_corrupted_byte_is_refused_or_harmless(position, value):
    damaged = NPZ[:position] + bytes([value]) + NPZ[position + 1 :]
    assume(damaged != NPZ)
    try:
        policy = load_written(HEADER, damaged)
    except PolicyFileError:
        return
    # A byte of zip metadata that nothing reads (a timestamp, ...) may change harmlessly.
    x = np.ones((1, 17), np.float32)
    np.testing.assert_array_equal(policy.q_values(x), load_written(HEADER, NPZ).q_values(x))


def test_weights_altered_after_export_fail_the_hash_check():
    other = npz_bytes({**ARRAYS, "output.bias": ARRAYS["output.bias"] + 1})
    expect_error(HEADER | {"weights": {"file": "policy.npz", "sha256": "0" * 64}}, other, "SHA-256", fix_hash=False)


def test_weights_swapped_for_another_policys_fail_the_hash_check(tmp_path):
    real = write_policy(tmp_path / "a", HEADER, NPZ)
    _, other = make_policy("conflict", "extended", seed=1)
    (tmp_path / "a" / "policy.npz").write_bytes(npz_bytes(other))
    with pytest.raises(PolicyFileError, match="does not match the SHA-256"):
        load(real)


@FUZZ
@given(name=st.sampled_from(sorted(ARRAYS)), data=st.data())
def test_an_array_of_the_wrong_shape_is_refused(name, data):
    shape = data.draw(st.lists(st.integers(0, 9), min_size=0, max_size=3).map(tuple))
    assume(shape != ARRAYS[name].shape)
    message = expect_error(HEADER, {**ARRAYS, name: np.zeros(shape, np.float32)}, name)
    assert str(ARRAYS[name].shape) in message


@FUZZ
@given(name=st.sampled_from(sorted(ARRAYS)), index=st.integers(0, 10**6), bad=st.sampled_from([np.nan, np.inf, -np.inf]))
def test_nan_or_infinite_weights_are_refused(name, index, bad):
    array = ARRAYS[name].copy()
    array.flat[index % array.size] = bad
    expect_error(HEADER, {**ARRAYS, name: array}, f"array '{name}' has NaN or infinite values")


@pytest.mark.parametrize("dtype", [np.int32, np.float16, np.complex64, np.bool_, np.dtype([("a", "<f4")])])
def test_arrays_of_other_dtypes_are_refused(dtype):
    bad = np.zeros(ARRAYS["layer1.bias"].shape, dtype=dtype)
    expect_error(HEADER, {**ARRAYS, "layer1.bias": bad}, "must be float32 or float64")


class _Exploit:
    """Unpickling this would create ``path``."""

    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return (Path.touch, (self.path,))


def test_an_object_array_is_refused_and_never_unpickled(tmp_path):
    marker = tmp_path / "pwned"
    evil = np.empty(ARRAYS["output.bias"].shape, dtype=object)
    evil[:] = [_Exploit(marker)] * evil.size
    expect_error(HEADER, {**ARRAYS, "output.bias": evil}, "output.bias")
    assert not marker.exists()


def test_a_bare_pickle_as_weights_is_refused_and_never_unpickled(tmp_path):
    import pickle

    marker = tmp_path / "pwned"
    expect_error(HEADER, pickle.dumps(_Exploit(marker)), "not an .npz")
    assert not marker.exists()


@pytest.mark.parametrize(
    "arrays, match",
    [
        ({k: v for k, v in ARRAYS.items() if k != "layer3.weight"}, r"missing \['layer3.weight'\]"),
        ({**ARRAYS, "layer6.weight": np.zeros((2, 2), np.float32)}, r"unexpected \['layer6.weight'\]"),
    ],
    ids=["missing", "extra"],
)
def test_missing_or_extra_arrays_are_named(arrays, match):
    expect_error(HEADER, arrays, match)


def test_a_single_npy_array_is_not_an_npz():
    buffer = io.BytesIO()
    np.save(buffer, ARRAYS["layer1.weight"])
    expect_error(HEADER, buffer.getvalue(), "single .npy array")


def zip_of(members: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return buffer.getvalue()


def test_a_zip_that_is_not_an_npz_is_refused():
    expect_error(HEADER, zip_of({"readme.txt": b"hello"}), "distinct .npy arrays")


def test_a_zip_member_that_is_not_an_npy_array_is_refused():
    members = {f"{name}.npy": b"not an array" for name in ARRAYS}
    expect_error(HEADER, zip_of(members), "cannot be read")


def test_a_member_larger_than_its_header_shape_is_refused_before_decompression():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in ARRAYS.items():
            big = np.zeros((300, 300), np.float32) if name == "layer1.weight" else array
            with archive.open(f"{name}.npy", "w") as f:
                np.lib.format.write_array(f, big)
    expect_error(HEADER, buffer.getvalue(), "larger than its header shape")


# -- the header ----------------------------------------------------------------------


@FUZZ
@given(cut=st.integers(0, 2000))
def test_a_truncated_header_is_refused(tmp_path_factory, cut):
    folder = Path(tempfile.mkdtemp(dir=tmp_path_factory.getbasetemp()))
    path = write_policy(folder, HEADER, NPZ)
    text = path.read_text()
    assume(cut < len(text))
    path.write_text(text[:cut])
    with pytest.raises(PolicyFileError, match=r"not a JSON policy header|must be a JSON object"):
        load(path)


@FUZZ
@given(data=st.binary(max_size=500))
def test_random_bytes_as_a_header_are_refused(tmp_path_factory, data):
    folder = Path(tempfile.mkdtemp(dir=tmp_path_factory.getbasetemp()))
    path = write_policy(folder, HEADER, NPZ)
    path.write_bytes(data)
    with pytest.raises(PolicyFileError):
        load(path)


PATHS = [p for p in header_paths(HEADER) if p[0] not in ("provenance", "weights")]


@FUZZ
@given(path=st.sampled_from(PATHS), value=json_values)
def test_a_header_field_replaced_by_any_json_value_is_refused_or_equivalent(path, value):
    lied = with_value(HEADER, path, value)
    try:
        policy = load_written(lied, NPZ)
    except PolicyFileError:
        return
    assert json.dumps(lied, sort_keys=True) == json.dumps(HEADER, sort_keys=True)  # only the true value loads
    assert policy.input_size == 17


@pytest.mark.parametrize("path", [p for p in header_paths(HEADER) if len(p) <= 3 and p[0] != "provenance"], ids=str)
def test_a_missing_header_field_is_refused(path):
    lied = copy.deepcopy(HEADER)
    node = lied
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]
    expect_error(lied, NPZ, fix_hash=path[0] != "weights")


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("format", "onnx", "format must be 'cadqn-policy'"),
        ("format_version", 3, "format_version 3 is not supported"),
        ("format_version", 2, "header field 'weights' belongs to format_version 1"),
        ("format_version", True, "'format_version' must be an integer"),
        ("game", "chess", r"'game' must be one of \['conflict', 'conflict_free'\]"),
        ("game", "conflict_free", "state_size must be 2 for a conflict_free policy"),
        ("obs_mode", "paper", "input_size must be 12"),
        ("obs_mode", "full", r"'obs_mode' must be one of \['paper', 'extended'\]"),
        ("state_size", 2, "state_size must be 12"),
        ("input_size", 12, "input_size must be 17"),
        ("n_actions", 4, "n_actions must be 5"),
        ("actions", ["LEFT", "RIGHT", "UP", "DOWN", "STAY"], "actions must be"),
        ("head", "argmax", r"'head' must be one of \['linear', 'softmax'\]"),
        ("bias", False, r"unexpected \['layer1.bias'"),
        ("bias", "yes", "'bias' must be true or false"),
        ("provenance", [], "'provenance' must be an object"),
        ("layers", [], "1..64 layers"),
        ("weights", {"file": "../secret.npz", "sha256": "0" * 64}, "plain file name beside the header"),
        ("weights", {"file": "..", "sha256": "0" * 64}, "plain file name beside the header"),
        ("weights", {"file": "/etc/passwd", "sha256": "0" * 64}, "plain file name beside the header"),
        ("weights", {"file": "policy.npz", "sha256": "xyz"}, "64 lowercase hex"),
        ("onnx", {"file": "policy.onnx"}, "has no 'sha256' field"),
    ],
)
def test_a_header_that_lies_is_refused_with_what_is_valid(field, value, match):
    expect_error(HEADER | {field: value}, NPZ, match, fix_hash=field != "weights")


@pytest.mark.parametrize(
    "index, key, value, match",
    [
        (0, "in_features", 12, "in_features must be 17"),
        (0, "out_features", 7, r"in_features must be 7|shape \(6, 17\)"),
        (0, "input", "layer2", "input must be an earlier node"),
        (0, "activation", "relu", r"'activation' must be one of \['tanh', 'linear'\]"),
        (0, "out_features", 10**6, "out_features' must be in 1..4096"),
        (1, "name", "layer1", "name must be a new identifier"),
        (1, "name", "../../x", "name must be a new identifier"),
        (3, "inputs", ["layer3"], "2 or more earlier nodes"),
        (3, "size", 99, "size must be 10"),
        (3, "op", "add", r"'op' must be one of \['dense', 'concat'\]"),
        (5, "out_features", 4, r"in_features|dense with 5 outputs"),
        (2, "extra", 1, "must have exactly the fields"),
    ],
)
def test_a_layer_list_that_lies_is_refused(index, key, value, match):
    layers = copy.deepcopy(HEADER["layers"])
    layers[index][key] = value
    expect_error(HEADER | {"layers": layers}, NPZ, match)


def test_a_header_that_is_not_an_object_is_refused(tmp_path):
    path = write_policy(tmp_path, HEADER, NPZ)
    path.write_text("[1, 2, 3]")
    with pytest.raises(PolicyFileError, match="header must be a JSON object, got list"):
        load(path)


@pytest.mark.parametrize("name", ["policy.txt", "policy"])
def test_a_path_that_is_neither_json_nor_npz_is_refused(tmp_path, name):
    with pytest.raises(PolicyFileError, match=r"expected an exported policy's \.safetensors file"):
        load(tmp_path / name)


def test_a_missing_file_is_a_policy_file_error(tmp_path):
    with pytest.raises(PolicyFileError, match="cannot read the policy header"):
        load(tmp_path / "absent.json")


def test_a_header_naming_other_weights_than_the_npz_given_is_refused(tmp_path):
    path = write_policy(tmp_path, HEADER, NPZ)
    (tmp_path / "policy.npz").rename(tmp_path / "other.npz")
    (tmp_path / "policy.json").rename(tmp_path / "other.json")
    with pytest.raises(PolicyFileError, match=r"names the weights 'policy\.npz', not 'other\.npz'"):
        load(path.with_name("other.npz"))


def test_policy_file_error_is_a_value_error():
    assert issubclass(PolicyFileError, ValueError)


@pytest.mark.parametrize("which", ["json", "npz"])
def test_a_fifo_in_place_of_a_policy_file_is_refused_at_once(tmp_path, which):
    path = write_policy(tmp_path, HEADER, NPZ)
    assert "is not a regular file" in load_error_with_a_fifo_at(path, path.with_suffix(f".{which}"))


@pytest.mark.parametrize("value", [3e38, 1e31, -2e30])
def test_finite_weights_that_would_overflow_the_q_values_are_refused(value):
    arrays = {k: v.copy() for k, v in ARRAYS.items()}
    arrays["output.weight"][2, 0] = value
    arrays["output.weight"][3, 1] = value
    expect_error(HEADER, arrays, r"layer 'output' can reach .* on inputs in \[-1, 1\].*would overflow")


def test_large_but_safe_weights_still_load():
    arrays = {k: v.copy() for k, v in ARRAYS.items()}
    arrays["output.weight"][2, 0] = 1e25
    assert load_written(HEADER, arrays).q_values(np.zeros(17, np.float32)).shape == (5,)
