"""Read an SB3 DQN checkpoint of a CA-DQN policy without running code from it.

``DQN.load`` unpickles the ``:serialized:`` entries of a checkpoint's ``data`` (spaces,
schedules, the policy class, buffers...), so a crafted ``.zip`` runs whatever it likes.
:func:`read_checkpoint` never unpickles: it reads the ``data`` JSON's plain values, takes
the policy class from the package's own classes (the class entry must be a bare
reference to one of them, checked by parsing the pickle's opcodes, not by running
them), rebuilds the spaces from the network's own input size, and loads the weights
with ``torch.load(weights_only=True)``. Everything it reads is bounded, from a regular
file only (:func:`~cadqn_sb3.safe_files.open_regular`: a FIFO or a device is refused at
once). What cannot be read that way is refused in one line; ``trust=True``
(``--trust-checkpoint``) uses SB3's full loader instead, for checkpoints one made
oneself. Either way, weights that are not all finite are refused.
"""

import base64
import binascii
import io
import json
import pickletools
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadqn_sb3.safe_files import UnsafeFileError, open_regular

#: Limits on what an untrusted checkpoint may make us read.
MAX_DATA_BYTES = 16 << 20
MAX_POLICY_BYTES = 256 << 20
MAX_WIDTH = 4096
#: Policy constructor arguments read from ``policy_kwargs`` (plain JSON values only).
POLICY_KWARGS = ("net_arch", "architecture", "head", "bias")
#: Network input sizes each architecture is trained with (paper / extended observation).
INPUT_SIZES = {"conflict": (12, 17), "conflict_free": (2,)}
_POLICY_MODULES = ("cadqn_sb3.policies.masked_dqn_policy", "cadqn_sb3.policies")
_TRUST = "pass --trust-checkpoint to load it with SB3's full loader (runs code from the file: only for files you trust)"


class CheckpointError(ValueError):
    """A checkpoint that is not a readable CA-DQN policy."""


class NeedsTrust(CheckpointError):
    """A checkpoint holding Python objects that only unpickling could rebuild."""


@dataclass
class Checkpoint:
    """What evaluation and export need of a checkpoint: the policy (weights loaded), its
    spaces and the training counters. Duck-types the parts of ``DQN`` they use."""

    policy: Any
    observation_space: Any
    action_space: Any
    num_timesteps: int
    seed: int | None


def _policy_classes() -> dict[str, type]:
    from cadqn_sb3.policies import CADQNPolicy, ConflictFreePolicy, ConflictPolicy

    return {c.__name__: c for c in (CADQNPolicy, ConflictPolicy, ConflictFreePolicy)}


def global_reference(data: bytes) -> tuple[str, str]:
    """``(module, name)`` if the pickle ``data`` is nothing but a reference to a global
    (as cloudpickle writes an importable class); ``CheckpointError`` otherwise. The
    opcodes are parsed, never executed."""
    try:
        ops = [(op.name, arg) for op, arg, _ in pickletools.genops(data)]
    except Exception as err:  # untrusted bytes: any parse failure is a bad entry
        raise CheckpointError(f"not a pickle ({err})") from None
    ops = [o for o in ops if o[0] not in ("PROTO", "FRAME", "MEMOIZE", "PUT", "BINPUT", "LONG_BINPUT")]
    names = [o[0] for o in ops]
    if names == ["GLOBAL", "STOP"]:
        module, _, name = str(ops[0][1]).partition(" ")
        return module, name
    if (
        len(ops) == 4
        and names[2:] == ["STACK_GLOBAL", "STOP"]
        and all(n in ("SHORT_BINUNICODE", "BINUNICODE", "UNICODE") for n in names[:2])
    ):
        return str(ops[0][1]), str(ops[1][1])
    raise CheckpointError("the entry is not a plain class reference")


def _policy_class(entry: object) -> type:
    if not isinstance(entry, dict) or ":serialized:" not in entry:
        raise CheckpointError("data has no serialized policy_class")
    try:
        module, name = global_reference(base64.b64decode(str(entry[":serialized:"]), validate=True))
    except (binascii.Error, ValueError) as err:
        raise NeedsTrust(f"policy_class: {err}") from None
    classes = _policy_classes()
    if module not in _POLICY_MODULES or name not in classes:
        # A plain reference to another class: not ours, trusted or not.
        raise CheckpointError(f"checkpoint policy is {name}, not a CA-DQN policy")
    return classes[name]


def _read_member(archive: zipfile.ZipFile, name: str, limit: int) -> bytes:
    try:
        info = archive.getinfo(name)
    except KeyError:
        raise CheckpointError(f"the archive has no {name!r} member") from None
    if info.file_size > limit:
        raise CheckpointError(f"member {name!r} is {info.file_size} bytes, more than the {limit} allowed")
    return archive.read(info)


def _policy_kwargs(data: dict, cls: type) -> dict:
    kwargs = data.get("policy_kwargs", {})
    if not isinstance(kwargs, dict) or ":serialized:" in kwargs:
        raise NeedsTrust("policy_kwargs hold Python objects, not plain values")
    unknown = sorted(set(kwargs) - set(POLICY_KWARGS))
    if unknown:
        raise NeedsTrust(f"policy_kwargs {unknown} cannot be rebuilt without unpickling (readable: {list(POLICY_KWARGS)})")
    kwargs = dict(kwargs)
    architecture = kwargs.setdefault("architecture", cls.default_architecture)
    if architecture not in INPUT_SIZES:
        raise CheckpointError(f"architecture must be one of {list(INPUT_SIZES)}, got {architecture!r}")
    net_arch = kwargs.setdefault("net_arch", list(cls.default_net_arch))
    if not isinstance(net_arch, list) or not all(type(w) is int and 1 <= w <= MAX_WIDTH for w in net_arch):
        raise CheckpointError(f"net_arch must be a list of widths 1..{MAX_WIDTH}, got {net_arch!r}")
    if kwargs.get("head", "linear") not in ("linear", "softmax") or type(kwargs.get("bias", True)) is not bool:
        raise CheckpointError(f"head must be linear or softmax and bias true or false, got {kwargs}")
    return kwargs


def read_checkpoint(path: str | Path) -> Checkpoint:
    """The CA-DQN policy in the SB3 checkpoint ``path``, read without unpickling.

    :raises CheckpointError: one line, if the file is not such a checkpoint or holds
        something that cannot be rebuilt from plain data.
    """
    import torch as th
    from gymnasium import spaces

    path = Path(path)
    try:
        with open_regular(path) as f, zipfile.ZipFile(f) as archive:
            data = json.loads(_read_member(archive, "data", MAX_DATA_BYTES).decode("utf-8"))
            weights = _read_member(archive, "policy.pth", MAX_POLICY_BYTES)
    except (zipfile.BadZipFile, OSError, UnicodeDecodeError, ValueError, RecursionError) as err:
        if isinstance(err, (CheckpointError, UnsafeFileError)):
            raise CheckpointError(str(err)) from None
        raise CheckpointError(f"{path} is not a loadable SB3 DQN checkpoint ({type(err).__name__}: {err})") from None
    if not isinstance(data, dict):
        raise CheckpointError("data is not a JSON object")
    cls = _policy_class(data.get("policy_class"))
    kwargs = _policy_kwargs(data, cls)
    try:
        state_dict = th.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
    except Exception as err:  # untrusted bytes: torch raises many kinds
        raise CheckpointError(
            f"policy.pth is not a plain tensor file ({type(err).__name__}: {str(err).splitlines()[0][:200]})"
        ) from None
    check_finite(state_dict)
    first = state_dict.get("q_net.q_net.layer1.weight")
    if not isinstance(first, th.Tensor) or first.ndim != 2:
        raise CheckpointError("policy.pth has no q_net.q_net.layer1.weight matrix")
    input_size = int(first.shape[1])
    if input_size not in INPUT_SIZES[kwargs["architecture"]]:
        raise CheckpointError(
            f"a {kwargs['architecture']} network reads {INPUT_SIZES[kwargs['architecture']]} inputs, this one {input_size}"
        )
    observation_space = spaces.Dict(
        {"action_mask": spaces.MultiBinary(5), "state": spaces.Box(-1.0, 1.0, (input_size,), dtype="float32")}
    )
    try:
        policy = cls(observation_space, spaces.Discrete(5), lambda _: 0.0, **kwargs)
        policy.load_state_dict(state_dict)
    except (RuntimeError, ValueError, TypeError) as err:
        raise CheckpointError(f"the weights do not fit the policy ({str(err).splitlines()[0][:200]})") from None
    policy.set_training_mode(False)
    counters = {k: data.get(k) for k in ("num_timesteps", "seed")}
    if type(counters["num_timesteps"]) is not int or not (counters["seed"] is None or type(counters["seed"]) is int):
        raise CheckpointError(f"num_timesteps must be an integer and seed an integer or null, got {counters}")
    return Checkpoint(policy, observation_space, spaces.Discrete(5), counters["num_timesteps"], counters["seed"])


def check_finite(state_dict: object) -> None:
    """Raise :class:`CheckpointError` unless ``state_dict`` maps names to tensors that
    are all finite (a network with a NaN or infinite weight answers garbage)."""
    import torch as th

    if not isinstance(state_dict, dict) or not all(isinstance(v, th.Tensor) for v in state_dict.values()):
        raise CheckpointError("policy.pth is not a mapping of names to tensors")
    bad = [name for name, tensor in state_dict.items() if tensor.is_floating_point() and not bool(th.isfinite(tensor).all())]
    if bad:
        raise CheckpointError(f"the weights {bad[:4]} hold NaN or infinite values")


def with_weights(path: str | Path, state_dict: dict) -> bytes:
    """The bytes of the SB3 checkpoint ``path`` with its ``policy.pth`` replaced by
    ``state_dict``: every other member copied as it is (each bounded, never unpickled),
    so SB3 loads the result as it loads the original."""
    import torch as th

    weights = io.BytesIO()
    th.save(state_dict, weights)
    out = io.BytesIO()
    with open_regular(path) as f, zipfile.ZipFile(f) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            blob = weights.getvalue() if info.filename == "policy.pth" else _read_member(src, info.filename, MAX_POLICY_BYTES)
            dst.writestr(info.filename, blob)
    return out.getvalue()


def load_model(path: Path, trust: bool = False):
    """The checkpoint at ``path``: a :class:`Checkpoint` read without unpickling, or with
    ``trust=True`` SB3's ``DQN`` as ``DQN.load`` gives it. ``ValueError`` in one line."""
    if not path.exists():
        raise ValueError(f"checkpoint not found: {path}")
    if not path.is_file():
        raise ValueError(f"checkpoint {path} is not a regular file")
    if not trust:
        try:
            return read_checkpoint(path)
        except NeedsTrust as err:
            raise NeedsTrust(f"{path}: {err}; {_TRUST}") from None
        except CheckpointError as err:
            raise CheckpointError(str(err) if str(err).startswith(str(path)) else f"{path}: {err}") from None
    from stable_baselines3 import DQN

    try:
        model = DQN.load(path, device="cpu")
    except Exception as err:  # SB3 raises many kinds on a file it cannot read
        raise ValueError(f"{path} is not a loadable SB3 DQN checkpoint ({type(err).__name__}: {err})") from None
    try:
        check_finite(model.policy.state_dict())
    except CheckpointError as err:
        raise CheckpointError(f"{path}: {err}") from None
    return model
