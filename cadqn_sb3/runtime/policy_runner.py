"""Run an exported CA-DQN policy with numpy only (no torch, no SB3, no Gymnasium).

An exported policy is two files written by ``cadqn export``:

* ``POLICY.json``, the header: format and version, the game and observation mode, the
  state/input/action sizes and action names, the network as a list of layers (dense
  layers with their activation, and ``concat`` nodes for skip connections), the output
  head, the SHA-256 of the weights file and the training provenance;
* ``POLICY.npz``, the weights as plain float arrays named ``<layer>.weight``
  (``(out, in)``) and ``<layer>.bias`` (``(out,)``).

Loading is safe for untrusted files: nothing is unpickled (``allow_pickle=False``) and
every field, array name, dtype, shape and value is checked against the header, which is
checked against itself; any defect raises :class:`PolicyFileError` saying what is wrong.

Usage::

    policy = load("policy.json")            # or load_pretrained("conflict_extended")
    action = policy.act(state, mask)        # one robot: an int, never a masked action
    actions = policy.act(states, masks)     # k robots: (k,) ints
"""

import hashlib
import io
import json
import re
from pathlib import Path

import numpy as np

from cadqn_sb3.core.actions import ACTION_NAMES, N_ACTIONS
from cadqn_sb3.core.encoding import CONFLICT_STATE_SIZE, FREE_STATE_SIZE
from cadqn_sb3.core.observation import OBS_MODES, network_input, network_input_size

FORMAT_NAME = "cadqn-policy"
FORMAT_VERSION = 1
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
#: Room for a .npy header in a zip member, beyond the array data.
NPY_HEADER_ALLOWANCE = 4096
PRETRAINED_DIR = Path(__file__).resolve().parent.parent / "pretrained"
#: Shipped policies: name -> (game, obs_mode).
PRETRAINED = {
    "conflict_paper": ("conflict", "paper"),
    "conflict_extended": ("conflict", "extended"),
    "conflict_free": ("conflict_free", "paper"),
}

#: A float32 scalar, so that masking keeps float32 outputs float32.
_MINUS_INF = np.float32(-np.inf)
_NO_ACTION = "every action mask must allow at least one action (STAY is always available)"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: A file name beside the header: no folder part, not hidden, not "..".
_FILE = re.compile(r"\w[\w.\- ]{0,254}")
_SHA256 = re.compile(r"[0-9a-f]{64}")
_KIND_NAMES = {int: "an integer", str: "a string", bool: "true or false", list: "a list", dict: "an object"}
_DENSE_KEYS = {"name", "op", "input", "in_features", "out_features", "activation"}
_CONCAT_KEYS = {"name", "op", "inputs", "size"}


class PolicyFileError(ValueError):
    """An exported policy file is missing, malformed or inconsistent; the message says how."""


def sha256_of(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


class Policy:
    """A CA-DQN Q-network evaluated with numpy, built from a checked header and weights.

    :param header: the parsed ``POLICY.json``.
    :param arrays: the weights, ``<layer>.weight`` and ``<layer>.bias`` per dense layer.
    :raises PolicyFileError: if the header or the arrays are not a valid policy.
    """

    def __init__(self, header: dict, arrays: dict[str, np.ndarray]) -> None:
        shapes = check_header(header)
        check_arrays(arrays, shapes)
        self.header = header
        self.game: str = header["game"]
        self.obs_mode: str = header["obs_mode"]
        self.state_size: int = header["state_size"]
        self.input_size: int = header["input_size"]
        self.n_actions: int = header["n_actions"]
        self.action_names: tuple[str, ...] = tuple(header["actions"])
        self.head: str = header["head"]
        self._program = _compile(header["layers"], arrays)

    def __repr__(self) -> str:
        return f"Policy(game={self.game!r}, obs_mode={self.obs_mode!r}, input_size={self.input_size})"

    def q_values(self, network_inputs: np.ndarray) -> np.ndarray:
        """Raw network output for ``(k, input_size)`` network inputs (or one ``(input_size,)``):
        ``(k, 5)`` Q-values (with the softmax head: the network's probabilities)."""
        x = np.asarray(network_inputs, dtype=np.float32)
        if x.shape[-1:] != (self.input_size,) or x.ndim > 2:
            raise ValueError(f"network inputs must have shape (k, {self.input_size}), got {x.shape}")
        return self._forward(x)

    def act(self, states: np.ndarray, masks: np.ndarray) -> np.ndarray | int:
        """Masked greedy actions for raw ``states`` ``(k, state_size)`` and bool ``masks``
        ``(k, 5)``: ``(k,)`` ints; a single ``(state_size,)`` state with a ``(5,)`` mask gives
        an ``int``. A masked action is never chosen; every mask must allow one action."""
        output, masks = self._evaluate(states, masks)
        actions = np.where(masks, output, _MINUS_INF).argmax(axis=-1)
        if actions.ndim == 0:
            action = int(actions)
            if not masks[action]:  # only when the mask allows nothing
                raise ValueError(_NO_ACTION)
            return action
        if not masks[np.arange(len(actions)), actions].all():
            raise ValueError(_NO_ACTION)
        return actions

    def action_probabilities(self, states: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """The paper's probabilistic output: ``(k, 5)`` softmax over the available actions'
        Q-values, 0 for masked actions (with the softmax head: the network's probabilities
        renormalised over the available actions). One state gives ``(5,)``."""
        output, masks = self._evaluate(states, masks)
        if not masks.any(axis=-1).all():
            raise ValueError(_NO_ACTION)
        if self.head == "softmax":
            p = np.where(masks, output, 0.0)
        else:
            q = np.where(masks, output, _MINUS_INF)
            p = np.exp(q - q.max(axis=-1, keepdims=True))
        return p / p.sum(axis=-1, keepdims=True)

    def _evaluate(self, states: np.ndarray, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Network output and bool masks for raw states, after cheap shape checks."""
        states = np.asarray(states, dtype=np.float32)
        masks = np.asarray(masks, dtype=bool)
        if states.shape[-1:] != (self.state_size,) or states.ndim > 2 or masks.shape != states.shape[:-1] + (N_ACTIONS,):
            raise ValueError(
                f"states must have shape (k, {self.state_size}) and masks (k, {N_ACTIONS}), "
                f"got {states.shape} and {masks.shape}"
            )
        return self._forward(network_input(states, masks, self.obs_mode)), masks

    def _forward(self, x: np.ndarray) -> np.ndarray:
        # Hot path: ndarray.dot, in-place ops and positional arguments cost least per call.
        values = [x]
        for sources, weight, bias, tanh in self._program:
            if weight is None:
                values.append(np.concatenate([values[s] for s in sources], -1))
                continue
            h = values[sources].dot(weight)
            if bias is not None:
                h += bias
            if tanh:
                np.tanh(h, h)
            values.append(h)
        out = values[-1]
        if self.head == "softmax":
            out = np.exp(out - out.max(axis=-1, keepdims=True))
            out /= out.sum(axis=-1, keepdims=True)
        return out


def _compile(layers: list[dict], arrays: dict[str, np.ndarray]) -> list[tuple]:
    """The layer list as steps ``(sources, weight (in, out) or None, bias or None, tanh)``
    over node indices (0 is the input); weights are transposed once, here."""
    index = {INPUT_NODE: 0}
    program = []
    for k, layer in enumerate(layers, start=1):
        index[layer["name"]] = k
        if layer["op"] == "concat":
            program.append((tuple(index[s] for s in layer["inputs"]), None, None, False))
            continue
        name = layer["name"]
        weight = _native(arrays[f"{name}.weight"].T)
        bias = _native(arrays[f"{name}.bias"]) if f"{name}.bias" in arrays else None
        program.append((index[layer["input"]], weight, bias, layer["activation"] == "tanh"))
    return program


def _native(array: np.ndarray) -> np.ndarray:
    """A C-contiguous copy in native byte order (a file may store either)."""
    return np.ascontiguousarray(array, dtype=array.dtype.newbyteorder("="))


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
    if _field(header, "format_version", int) != FORMAT_VERSION:
        raise PolicyFileError(
            f"header format_version {header['format_version']} is not supported (this runner reads {FORMAT_VERSION})"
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
    weights = _field(header, "weights", dict)
    _check_file_ref(weights, "header field 'weights'")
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
    _check_names(arrays, shapes)
    for name, shape in shapes.items():
        array = arrays[name]
        if not isinstance(array, np.ndarray) or array.dtype.kind != "f" or array.dtype.itemsize not in (4, 8):
            raise PolicyFileError(f"array {name!r} must be float32 or float64, got {getattr(array, 'dtype', type(array))}")
        if array.shape != shape:
            raise PolicyFileError(f"array {name!r} must have shape {shape} (from the header), got {array.shape}")
        if not np.isfinite(array).all():
            raise PolicyFileError(f"array {name!r} has NaN or infinite values")


def _check_names(names, shapes: dict[str, tuple[int, ...]]) -> None:
    missing, extra = sorted(set(shapes) - set(names)), sorted(set(names) - set(shapes))
    if missing or extra:
        raise PolicyFileError(f"weights must be exactly {sorted(shapes)}; missing {missing}, unexpected {extra}")


# -- files -------------------------------------------------------------------------


def _read_capped(path: Path, limit: int, what: str) -> bytes:
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as err:
        raise PolicyFileError(f"cannot read the {what} {path.name}: {err.strerror or err}") from None
    if len(data) > limit:
        raise PolicyFileError(f"the {what} {path.name} is larger than {limit} bytes")
    return data


def read_header(path: Path) -> object:
    """Parse the JSON header at ``path`` (:func:`check_header` checks what it holds)."""
    text = _read_capped(path, MAX_HEADER_BYTES, "policy header")
    try:
        header = json.loads(text.decode("utf-8"))
    except (ValueError, RecursionError) as err:
        raise PolicyFileError(f"not a JSON policy header: {err}") from None
    return header


def read_weights(data: bytes, shapes: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` archive ``data``, read with ``allow_pickle=False``; each
    member's size is bounded by the shape the header gives before it is decompressed."""
    try:
        archive = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as err:  # noqa: BLE001 - untrusted bytes: any parse failure is a bad file
        raise PolicyFileError(f"weights are not an .npz archive ({type(err).__name__}: {err})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise PolicyFileError("weights are a single .npy array, not an .npz archive")
    with archive:
        members = archive.zip.namelist()
        if len(set(members)) != len(members) or not all(m.endswith(".npy") for m in members):
            raise PolicyFileError(f"weights archive members must be distinct .npy arrays, got {members}")
        _check_names(archive.files, shapes)
        arrays = {}
        for name, shape in shapes.items():
            limit = 8 * int(np.prod(shape)) + NPY_HEADER_ALLOWANCE
            if archive.zip.getinfo(f"{name}.npy").file_size > limit:
                raise PolicyFileError(f"array {name!r} is larger than its header shape {shape} allows")
            try:
                arrays[name] = archive[name]
            except Exception as err:  # noqa: BLE001 - as above
                raise PolicyFileError(f"array {name!r} cannot be read ({type(err).__name__}: {err})") from None
            if not isinstance(arrays[name], np.ndarray):  # NpzFile returns a non-.npy member's bytes
                raise PolicyFileError(f"array {name!r} cannot be read: {name}.npy is not in .npy format")
    return arrays


def load(path: str | Path) -> Policy:
    """Load an exported policy: ``path`` is its ``.json`` header or the ``.npz`` beside it.

    :raises PolicyFileError: if a file is missing, malformed, altered or inconsistent.
    """
    path = Path(path)
    if path.suffix not in (".json", ".npz"):
        raise PolicyFileError(f"{path}: expected an exported policy's .json header (or its .npz), got {path.suffix!r}")
    header_path = path.with_suffix(".json")
    try:
        header = read_header(header_path)
        shapes = check_header(header)
        weights_path = header_path.parent / header["weights"]["file"]
        if path.suffix == ".npz" and weights_path.name != path.name:
            raise PolicyFileError(f"header names the weights {weights_path.name!r}, not {path.name!r}")
        data = _read_capped(weights_path, MAX_WEIGHTS_BYTES, "weights file")
        if sha256_of(data) != header["weights"]["sha256"]:
            raise PolicyFileError(f"{weights_path.name} does not match the SHA-256 in the header (altered or swapped)")
        return Policy(header, read_weights(data, shapes))
    except PolicyFileError as err:
        raise PolicyFileError(f"{header_path}: {err}") from None


def load_pretrained(name: str) -> Policy:
    """A policy shipped in ``cadqn_sb3/pretrained/<name>/policy.json``.

    :param name: ``"conflict_paper"``, ``"conflict_extended"`` or ``"conflict_free"``.
    """
    if name not in PRETRAINED:
        raise ValueError(f"unknown pretrained policy {name!r}; valid names: {sorted(PRETRAINED)}")
    path = PRETRAINED_DIR / name / "policy.json"
    if not path.exists():
        raise PolicyFileError(
            f"pretrained policy {name!r} is not installed ({path} is missing); "
            f"make it with: cadqn export {path.parent / 'model.zip'} -o {path.with_suffix('')}"
        )
    policy = load(path)
    if (policy.game, policy.obs_mode) != PRETRAINED[name]:
        raise PolicyFileError(f"{path} is a {policy.game}/{policy.obs_mode} policy, expected {PRETRAINED[name]}")
    return policy
