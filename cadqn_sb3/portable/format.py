"""The exported-policy file format and its checks (numpy only).

An exported policy is one ``POLICY.safetensors`` file written by ``cadqn export``
(`safetensors <https://huggingface.co/docs/safetensors>`_, read here with its numpy
loader, no torch):

* its tensors are the weights, plain float arrays named ``<layer>.weight`` (``(out, in)``)
  and ``<layer>.bias`` (``(out,)``);
* its metadata entry :data:`METADATA_KEY` is the header, a JSON object: format and version,
  the game and observation mode, the state/input/action sizes and action names, the
  network as a list of layers (dense layers with their activation, and ``concat`` nodes
  for skip connections), the output head, the training provenance and, when an ONNX model
  was exported beside it, that file's name and SHA-256.

The format before it (version 1: a ``POLICY.json`` header naming a ``POLICY.npz`` by
SHA-256) is still read, with a :class:`LegacyFormatWarning`
(:mod:`~cadqn_sb3.portable.legacy`).

Reading is safe for untrusted files: safetensors holds no code, only a regular file of
bounded size is read, and every field, array name, dtype, shape and value is checked
against the header, which is checked against itself; any defect raises
:class:`PolicyFileError` saying what is wrong, in one line.
"""

import hashlib
import json
import os
import re
import stat
from pathlib import Path

import numpy as np
import safetensors.numpy

from cadqn_sb3.core.actions import ACTION_NAMES, N_ACTIONS
from cadqn_sb3.core.encoding import CONFLICT_STATE_SIZE, FREE_STATE_SIZE
from cadqn_sb3.core.observation import OBS_MODES, network_input_size

FORMAT_NAME = "cadqn-policy"
FORMAT_VERSION = 2
#: The ``.json`` + ``.npz`` format, still read (with a warning) for one more release.
LEGACY_VERSION = 1
#: The policy file's suffix and the metadata entry that holds its header.
SUFFIX = ".safetensors"
METADATA_KEY = "cadqn_policy"
#: Raw state size of each game.
STATE_SIZES = {"conflict": CONFLICT_STATE_SIZE, "conflict_free": FREE_STATE_SIZE}
ACTIVATIONS = ("tanh", "linear")
HEADS = ("linear", "softmax")
#: The node name that stands for the network input in the layer list.
INPUT_NODE = "input"
#: Limits on what an untrusted header may ask for.
MAX_LAYERS = 64
MAX_WIDTH = 4096
MAX_HEADER_BYTES = 1 << 20
MAX_WEIGHTS_BYTES = 256 << 20
#: Largest value any layer may reach on inputs in [-1, 1] (bounded through the weights,
#: see :func:`check_output_bound`): far below float32's 3.4e38, so that no Q-value, no
#: difference of two and no softmax can overflow. Trained networks stay below 1e3.
MAX_OUTPUT = 1e30

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: A file name beside the header: no folder part, not hidden, not "..".
_FILE = re.compile(r"\w[\w.\- ]{0,254}")
_SHA256 = re.compile(r"[0-9a-f]{64}")
_KIND_NAMES = {int: "an integer", str: "a string", bool: "true or false", list: "a list", dict: "an object"}
_DENSE_KEYS = {"name", "op", "input", "in_features", "out_features", "activation"}
_CONCAT_KEYS = {"name", "op", "inputs", "size"}


class PolicyFileError(ValueError):
    """An exported policy file is missing, malformed or inconsistent; the message says how."""


class LegacyFormatWarning(FutureWarning):
    """A policy in the ``.json`` + ``.npz`` format (read until the next release)."""


def sha256_of(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


# -- checks ------------------------------------------------------------------------


def _field(obj: dict, key: str, kind: type, where: str = "header"):
    """``obj[key]``, which must exist and be a ``kind`` (``int`` excludes ``bool``)."""
    if key not in obj:
        raise PolicyFileError(f"{where} has no {key!r} field")
    value = obj[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise PolicyFileError(f"{where} field {key!r} must be {_KIND_NAMES[kind]}, got {value!r}")
    return value


def _choice(obj: dict, key: str, valid: tuple, where: str = "header"):
    value = _field(obj, key, str, where)
    if value not in valid:
        raise PolicyFileError(f"{where} field {key!r} must be one of {list(valid)}, got {value!r}")
    return value


def _size(obj: dict, key: str, where: str, valid: range = range(1, MAX_WIDTH + 1)) -> int:
    value = _field(obj, key, int, where)
    if value not in valid:
        raise PolicyFileError(f"{where} field {key!r} must be in {valid.start}..{valid.stop - 1}, got {value}")
    return value


def check_header(header: object) -> dict[str, tuple[int, ...]]:
    """Check every field of a parsed header; return the array shapes it promises.

    :raises PolicyFileError: naming the first bad field and what is valid.
    """
    if not isinstance(header, dict):
        raise PolicyFileError(f"header must be a JSON object, got {type(header).__name__}")
    if _field(header, "format", str) != FORMAT_NAME:
        raise PolicyFileError(f"header format must be {FORMAT_NAME!r}, got {header['format']!r}")
    version = _field(header, "format_version", int)
    if version not in (LEGACY_VERSION, FORMAT_VERSION):
        raise PolicyFileError(
            f"header format_version {version} is not supported (this runner reads {FORMAT_VERSION}, and {LEGACY_VERSION} "
            "until the next release)"
        )
    game = _choice(header, "game", tuple(STATE_SIZES))
    obs_mode = _choice(header, "obs_mode", OBS_MODES)
    for key, want in (
        ("state_size", STATE_SIZES[game]),
        ("input_size", network_input_size(STATE_SIZES[game], obs_mode)),
        ("n_actions", N_ACTIONS),
    ):
        if _field(header, key, int) != want:
            raise PolicyFileError(f"header {key} must be {want} for a {game} policy in {obs_mode} mode, got {header[key]}")
    if _field(header, "actions", list) != list(ACTION_NAMES):
        raise PolicyFileError(f"header actions must be {list(ACTION_NAMES)}, got {header['actions']!r}")
    _choice(header, "head", HEADS)
    bias = _field(header, "bias", bool)
    _field(header, "provenance", dict)
    if version == LEGACY_VERSION:
        _check_file_ref(_field(header, "weights", dict), "header field 'weights'")
    elif "weights" in header:
        raise PolicyFileError(
            f"header field 'weights' belongs to format_version {LEGACY_VERSION} (.json + .npz); a format_version "
            f"{FORMAT_VERSION} policy holds its weights in its {SUFFIX} file"
        )
    if "onnx" in header:
        _check_file_ref(_field(header, "onnx", dict), "header field 'onnx'")
    return _check_layers(_field(header, "layers", list), header["input_size"], bias)


def _check_file_ref(ref: dict, where: str) -> None:
    name = _field(ref, "file", str, where)
    if not _FILE.fullmatch(name):
        raise PolicyFileError(f"{where} file must be a plain file name beside the header, got {name!r}")
    if not _SHA256.fullmatch(_field(ref, "sha256", str, where)):
        raise PolicyFileError(f"{where} sha256 must be 64 lowercase hex digits, got {ref['sha256']!r}")


def _check_layers(layers: list, input_size: int, bias: bool) -> dict[str, tuple[int, ...]]:
    """Check the layer graph; return ``{array name: shape}`` of its weights."""
    if not 1 <= len(layers) <= MAX_LAYERS:
        raise PolicyFileError(f"header layers must list 1..{MAX_LAYERS} layers, got {len(layers)}")
    sizes = {INPUT_NODE: input_size}
    shapes: dict[str, tuple[int, ...]] = {}
    for k, layer in enumerate(layers):
        where = f"layer {k}"
        if not isinstance(layer, dict):
            raise PolicyFileError(f"{where} must be a JSON object, got {layer!r}")
        name = _field(layer, "name", str, where)
        if not _NAME.fullmatch(name) or name in sizes:
            raise PolicyFileError(f"{where} name must be a new identifier (not {sorted(sizes)}), got {name!r}")
        op = _choice(layer, "op", ("dense", "concat"), where)
        keys = _DENSE_KEYS if op == "dense" else _CONCAT_KEYS
        if set(layer) != keys:
            raise PolicyFileError(f"{where} ({op}) must have exactly the fields {sorted(keys)}, got {sorted(layer)}")
        if op == "concat":
            sources = _field(layer, "inputs", list, where)
            if len(sources) < 2 or any(not isinstance(s, str) or s not in sizes for s in sources):
                raise PolicyFileError(f"{where} inputs must be 2 or more earlier nodes of {sorted(sizes)}, got {sources!r}")
            size = sum(sizes[s] for s in sources)
            if _size(layer, "size", where, range(1, 2 * MAX_WIDTH + 1)) != size:
                raise PolicyFileError(f"{where} size must be {size} (the sum of its inputs'), got {layer['size']}")
        else:
            source = _field(layer, "input", str, where)
            if source not in sizes:
                raise PolicyFileError(f"{where} input must be an earlier node of {sorted(sizes)}, got {source!r}")
            n_in = _size(layer, "in_features", where, range(1, 2 * MAX_WIDTH + 1))
            if n_in != sizes[source]:
                raise PolicyFileError(f"{where} in_features must be {sizes[source]} (the size of {source!r}), got {n_in}")
            size = _size(layer, "out_features", where)
            _choice(layer, "activation", ACTIVATIONS, where)
            shapes[f"{name}.weight"] = (size, n_in)
            if bias:
                shapes[f"{name}.bias"] = (size,)
        sizes[name] = size
    last = layers[-1]
    if last["op"] != "dense" or last["out_features"] != N_ACTIONS:
        raise PolicyFileError(f"the last layer must be dense with {N_ACTIONS} outputs (one per action), got {last}")
    return shapes


def check_arrays(arrays: dict[str, np.ndarray], shapes: dict[str, tuple[int, ...]]) -> None:
    """Check names, dtypes (float32/float64), shapes and finiteness of the weights."""
    check_names(arrays, shapes)
    for name, shape in shapes.items():
        array = arrays[name]
        if not isinstance(array, np.ndarray) or array.dtype.kind != "f" or array.dtype.itemsize not in (4, 8):
            raise PolicyFileError(f"array {name!r} must be float32 or float64, got {getattr(array, 'dtype', type(array))}")
        if array.shape != shape:
            raise PolicyFileError(f"array {name!r} must have shape {shape} (from the header), got {array.shape}")
        if not np.isfinite(array).all():
            raise PolicyFileError(f"array {name!r} has NaN or infinite values")


def check_output_bound(header: dict, arrays: dict[str, np.ndarray]) -> None:
    """Refuse weights with which a layer could exceed :data:`MAX_OUTPUT` on network inputs
    in ``[-1, 1]`` (finite weights such as 3e38 would give inf or NaN Q-values).

    The bound is interval arithmetic in float64: ``|W| @ bound + |b|`` per dense layer,
    at most 1 after a tanh, the sum of its parts for a concat.
    """
    bounds = {INPUT_NODE: np.ones(header["input_size"])}
    for layer in header["layers"]:
        name = layer["name"]
        if layer["op"] == "concat":
            bounds[name] = np.concatenate([bounds[s] for s in layer["inputs"]])
            continue
        weight = np.abs(arrays[f"{name}.weight"].astype(np.float64))
        with np.errstate(over="ignore", invalid="ignore"):
            bound = weight @ bounds[layer["input"]]
            if f"{name}.bias" in arrays:
                bound = bound + np.abs(arrays[f"{name}.bias"].astype(np.float64))
        peak = float(bound.max())
        if not peak <= MAX_OUTPUT:
            raise PolicyFileError(
                f"layer {name!r} can reach {peak:.3g} on inputs in [-1, 1] (more than {MAX_OUTPUT:g}): "
                "its Q-values would overflow"
            )
        bounds[name] = np.minimum(bound, 1.0) if layer["activation"] == "tanh" else bound


def check_names(names, shapes: dict[str, tuple[int, ...]]) -> None:
    """Refuse ``names`` unless they are exactly the arrays of ``shapes``."""
    missing, extra = sorted(set(shapes) - set(names)), sorted(set(names) - set(shapes))
    if missing or extra:
        raise PolicyFileError(f"weights must be exactly {sorted(shapes)}; missing {missing}, unexpected {extra}")


# -- files -------------------------------------------------------------------------


def read_capped(path: Path, limit: int, what: str) -> bytes:
    """At most ``limit`` bytes of the regular file ``path``. The file is opened without
    blocking and checked to be a regular file before it is read, so a FIFO, a device or a
    folder in its place is refused at once instead of blocking or reading forever."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with open(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise PolicyFileError(f"the {what} {path.name} is not a regular file")
            data = f.read(limit + 1)
    except OSError as err:
        raise PolicyFileError(f"cannot read the {what} {path.name}: {err.strerror or err}") from None
    if len(data) > limit:
        raise PolicyFileError(f"the {what} {path.name} is larger than {limit} bytes")
    return data


def parse_header(data: bytes | str, what: str = "policy header") -> object:
    """The JSON object in ``data`` (:func:`check_header` checks what it holds)."""
    try:
        return json.loads(data.decode("utf-8") if isinstance(data, bytes) else data)
    except (ValueError, RecursionError) as err:
        raise PolicyFileError(f"not a JSON {what}: {err}") from None


def read_policy_file(path: Path) -> tuple[object, dict[str, np.ndarray]]:
    """The header (parsed, not yet checked) and the arrays of the ``.safetensors`` policy
    file ``path``."""
    data = read_capped(path, MAX_WEIGHTS_BYTES, "policy file")
    try:
        arrays = safetensors.numpy.load(data)
    except Exception as err:  # untrusted bytes: any parse failure is a bad file
        raise PolicyFileError(f"not a safetensors file ({type(err).__name__}: {err})") from None
    # safetensors has validated the layout: 8 bytes of header length, then the JSON header
    size = int.from_bytes(data[:8], "little")
    metadata = json.loads(data[8 : 8 + size]).get("__metadata__") or {}
    if METADATA_KEY not in metadata:
        raise PolicyFileError(f"the safetensors metadata has no {METADATA_KEY!r} entry: not a cadqn-sb3 policy")
    header = parse_header(metadata[METADATA_KEY])
    if isinstance(header, dict) and header.get("format_version") == LEGACY_VERSION:
        raise PolicyFileError(f"a {SUFFIX} policy must have format_version {FORMAT_VERSION}, got {LEGACY_VERSION}")
    return header, arrays


def policy_bytes(header: dict, arrays: dict[str, np.ndarray]) -> bytes:
    """The ``.safetensors`` file of a policy: ``arrays`` as its tensors, ``header`` as the
    metadata entry :data:`METADATA_KEY`."""
    return safetensors.numpy.save(arrays, metadata={METADATA_KEY: json.dumps(header, default=str)})
