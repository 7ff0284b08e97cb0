"""Turn an SB3 checkpoint of a CA-DQN policy into a portable policy (one ``.safetensors``
file: the weights and, as its metadata, the header; optionally ONNX beside it) that
:mod:`cadqn_sb3.portable` runs with numpy only.

The exported policy is checked before anything is written: the numpy runner (and
onnxruntime, for ONNX) must reproduce the torch network's output on probe inputs.
Files are written to temporary names and renamed into place, the policy file last, so an
interrupted export never leaves a policy that points at a half-written ONNX model.
"""

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadqn_sb3.core.actions import ACTION_NAMES, N_ACTIONS
from cadqn_sb3.export.provenance import provenance
from cadqn_sb3.files import write_files
from cadqn_sb3.portable.format import (
    FORMAT_NAME,
    FORMAT_VERSION,
    INPUT_NODE,
    MAX_WEIGHTS_BYTES,
    SUFFIX,
    LegacyFormatWarning,
    PolicyFileError,
    policy_bytes,
    read_capped,
    sha256_of,
)
from cadqn_sb3.portable.legacy import read_legacy
from cadqn_sb3.portable.runner import Policy
from cadqn_sb3.training.evaluation import load_checkpoint

#: The forward pass of each CA-DQN body (:mod:`cadqn_sb3.policies.networks`) as a layer
#: graph: ``(name, "dense", input node, activation)`` or ``(name, "concat", input nodes)``.
#: Sizes are read from the weights. ``layer4`` is the paper's weightless skip layer.
GRAPHS = {
    "conflict": (
        ("layer1", "dense", INPUT_NODE, "tanh"),
        ("layer2", "dense", "layer1", "tanh"),
        ("layer3", "dense", "layer2", "tanh"),
        ("layer4", "concat", ("layer3", "layer1")),
        ("layer5", "dense", "layer4", "tanh"),
        ("output", "dense", "layer5", "linear"),
    ),
    "conflict_free": (
        ("layer1", "dense", INPUT_NODE, "tanh"),
        ("layer2", "dense", "layer1", "tanh"),
        ("output", "dense", "layer2", "linear"),
    ),
}
#: "Q-values within 1e-5" of torch, read relative to the Q-values' scale: the export
#: accepts a difference from torch of at most ``TOLERANCE * max(1, max|Q|)`` on its probe
#: inputs (see :func:`agreement_bound` and docs/decisions.md).
TOLERANCE = 1e-5


@dataclass(frozen=True)
class ExportedPolicy:
    """The files one export wrote: the policy and, if asked for, its ONNX model."""

    policy: Path
    onnx: Path | None = None


def layer_list(game: str, state_dict: dict[str, np.ndarray], input_size: int) -> list[dict]:
    """The header's ``layers`` for a ``game`` body with weights ``state_dict``."""
    sizes = {INPUT_NODE: input_size}
    layers = []
    for name, op, source, *activation in GRAPHS[game]:
        if op == "concat":
            sizes[name] = sum(sizes[s] for s in source)
            layers.append({"name": name, "op": op, "inputs": list(source), "size": sizes[name]})
            continue
        sizes[name] = int(state_dict[f"{name}.weight"].shape[0])
        layers.append(
            {
                "name": name,
                "op": op,
                "input": source,
                "in_features": sizes[source],
                "out_features": sizes[name],
                "activation": activation[0],
            }
        )
    return layers


def build_policy(checkpoint: Path, trust: bool = False) -> tuple[dict, dict[str, np.ndarray], object]:
    """Header (without file references), weights and the torch body of ``checkpoint``
    (read without unpickling unless ``trust``)."""
    model, actor = load_checkpoint(checkpoint, trust=trust)
    policy = model.policy
    body = policy.q_net.q_net
    arrays = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in body.state_dict().items()}
    input_size = int(model.observation_space["state"].shape[0])
    header = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "game": actor.game,
        "obs_mode": actor.obs_mode,
        "state_size": actor.state_size,
        "input_size": input_size,
        "n_actions": N_ACTIONS,
        "actions": list(ACTION_NAMES),
        "layers": layer_list(actor.game, arrays, input_size),
        "head": policy.head,
        "bias": bool(policy.bias),
        "provenance": provenance(checkpoint, model),
    }
    return header, arrays, body


def probe_inputs(input_size: int, n: int = 256, seed: int = 0) -> np.ndarray:
    """Network inputs to compare implementations on: the corners and random points of
    ``[-1, 1]^input_size``, float32."""
    rng = np.random.default_rng(seed)
    corners = rng.choice([-1.0, 0.0, 1.0], size=(n // 2, input_size))
    return np.concatenate([corners, rng.uniform(-1, 1, (n - n // 2, input_size))]).astype(np.float32)


def torch_output(body, inputs: np.ndarray) -> np.ndarray:
    """The torch body's output on ``inputs``."""
    import torch as th

    with th.no_grad():
        return body(th.as_tensor(inputs)).numpy()


def agreement_bound(expected: np.ndarray) -> float:
    """The largest difference from the torch outputs ``expected`` an export may show:
    :data:`TOLERANCE` absolute for Q-values up to 1 in magnitude, the same share of the
    largest ``|Q|`` beyond. float32 rounding grows with the values summed, so a correct
    network with large Q-values (e.g. ``|Q|`` ~ 50) differs from itself, computed in another
    order, by more than 1e-5 absolute while agreeing to about 1e-6 relative."""
    return TOLERANCE * max(1.0, float(np.max(np.abs(expected))))


def check_agreement(expected: np.ndarray, got: np.ndarray, what: str) -> None:
    """``ValueError`` unless ``got`` matches ``expected`` within :func:`agreement_bound`."""
    gap, bound = float(np.max(np.abs(expected - got))), agreement_bound(expected)
    if not gap <= bound:
        raise ValueError(
            f"{what} differs from the torch network by {gap:.3g} (> {bound:.3g} = {TOLERANCE} x max(1, max|Q|));"
            " nothing was written"
        )


def export_checkpoint(zip_path: str | Path, out_path: str | Path, onnx: bool = False, trust: bool = False) -> ExportedPolicy:
    """Export the CA-DQN checkpoint ``zip_path`` as ``<out>.safetensors`` (+ ``<out>.onnx``
    with ``onnx=True``).

    :param zip_path: an SB3 ``.zip`` checkpoint of a CA-DQN policy.
    :param out_path: the output path without suffix (a ``.safetensors``/``.onnx`` suffix, or
        the legacy ``.json``/``.npz``, is dropped); missing folders are created.
    :param onnx: also write an ONNX model of the network (input ``network_input``,
        output ``q_values``), checked against onnxruntime.
    :param trust: load the checkpoint with SB3's full loader, which unpickles (runs code
        from the file); by default it is read without (:mod:`cadqn_sb3.training.checkpoint`).
    :raises ValueError: one line, if the checkpoint is not a CA-DQN policy or an exported
        file would not reproduce it.
    """
    out = output_stem(Path(out_path))
    header, arrays, body = build_policy(Path(zip_path), trust=trust)
    probe = probe_inputs(header["input_size"])
    expected = torch_output(body, probe)
    check_agreement(expected, Policy(header, arrays).q_values(probe), "the numpy policy")
    files = {}
    onnx_path = None
    if onnx:
        from cadqn_sb3.export.onnx_export import INPUT_NAME, OUTPUT_NAME, onnx_model, run_onnx

        onnx_path = out.with_name(out.name + ".onnx")
        files[onnx_path] = onnx_model(body, header["input_size"])
        check_agreement(expected, run_onnx(files[onnx_path], probe), "the ONNX model")
        header["onnx"] = {
            "file": onnx_path.name,
            "sha256": sha256_of(files[onnx_path]),
            "input": INPUT_NAME,
            "output": OUTPUT_NAME,
        }
    policy_path = out.with_name(out.name + SUFFIX)
    files[policy_path] = policy_bytes(header, arrays)
    write_files(files)
    return ExportedPolicy(policy=policy_path, onnx=onnx_path)


def convert_legacy(json_path: str | Path, out_path: str | Path) -> ExportedPolicy:
    """Rewrite the legacy ``.json`` + ``.npz`` policy ``json_path`` as ``<out>.safetensors``:
    the same header (format version 2, without the ``weights`` entry) and the same arrays,
    bit for bit. An ONNX model it names is copied beside the output if that is elsewhere.

    :raises PolicyFileError: if the legacy policy does not load.
    """
    json_path, out = Path(json_path), output_stem(Path(out_path))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LegacyFormatWarning)  # converting is what the warning asks for
            header, arrays = read_legacy(json_path)
        Policy(header, arrays)  # every check a load makes
    except PolicyFileError as err:
        raise PolicyFileError(f"{json_path}: {err}") from None
    header = {k: v for k, v in header.items() if k != "weights"} | {"format_version": FORMAT_VERSION}
    files, onnx = {}, None
    if "onnx" in header:
        onnx = out.parent / header["onnx"]["file"]
        source = json_path.parent / header["onnx"]["file"]
        if onnx.resolve() != source.resolve():
            files[onnx] = read_capped(source, MAX_WEIGHTS_BYTES, "ONNX model")
    policy_path = out.with_name(out.name + SUFFIX)
    files[policy_path] = policy_bytes(header, arrays)
    write_files(files)
    return ExportedPolicy(policy=policy_path, onnx=onnx)


def output_stem(out: Path) -> Path:
    """``out`` without a policy suffix (``.safetensors``, ``.onnx``, or the legacy ``.json``/``.npz``)."""
    return out.with_suffix("") if out.suffix in (SUFFIX, ".onnx", ".json", ".npz") else out
