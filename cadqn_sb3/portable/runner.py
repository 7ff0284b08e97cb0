"""Run an exported CA-DQN policy with numpy only (no torch, no SB3, no Gymnasium).

The files and their checks are :mod:`cadqn_sb3.portable.format`; this module builds the
network from a checked header and weights and evaluates it.

Usage::

    policy = load("policy.safetensors")     # or portable.load_pretrained("conflict_extended")
    action = policy.act(state, mask)        # one robot: an int, never a masked action
    actions = policy.act(states, masks)     # k robots: (k,) ints
"""

from pathlib import Path

import numpy as np

from cadqn_sb3.core.actions import N_ACTIONS
from cadqn_sb3.core.observation import network_input
from cadqn_sb3.portable.format import (
    INPUT_NODE,
    SUFFIX,
    PolicyFileError,
    check_arrays,
    check_header,
    check_output_bound,
    read_policy_file,
)
from cadqn_sb3.portable.legacy import SUFFIXES as LEGACY_SUFFIXES
from cadqn_sb3.portable.legacy import read_legacy

#: A float32 scalar, so that masking keeps float32 outputs float32.
_MINUS_INF = np.float32(-np.inf)
_NO_ACTION = "every action mask must allow at least one action (STAY is always available)"


class Policy:
    """A CA-DQN Q-network evaluated with numpy, built from a checked header and weights.

    :param header: the parsed header (the policy file's metadata).
    :param arrays: the weights, ``<layer>.weight`` and ``<layer>.bias`` per dense layer.
    :raises PolicyFileError: if the header or the arrays are not a valid policy.
    """

    def __init__(self, header: dict, arrays: dict[str, np.ndarray]) -> None:
        shapes = check_header(header)
        check_arrays(arrays, shapes)
        check_output_bound(header, arrays)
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


def load(path: str | Path) -> Policy:
    """Load an exported policy: ``path`` is its ``.safetensors`` file (or, until the next
    release, the ``.json`` header of the legacy format or the ``.npz`` beside it, with a
    :class:`~cadqn_sb3.portable.format.LegacyFormatWarning`).

    :raises PolicyFileError: if a file is missing, malformed, altered or inconsistent.
    """
    path = Path(path)
    try:
        if path.suffix == SUFFIX:
            header, arrays = read_policy_file(path)
        elif path.suffix in LEGACY_SUFFIXES:
            header, arrays = read_legacy(path)
        else:
            raise PolicyFileError(
                f"expected an exported policy's {SUFFIX} file (or a legacy .json header), got {path.suffix!r}"
            )
        return Policy(header, arrays)
    except PolicyFileError as err:
        raise PolicyFileError(f"{path}: {err}") from None
