"""Small artefacts the tests share, made on the spot: an untrained SB3 checkpoint, a
hand-written portable policy and its files (safetensors, and the legacy .json + .npz),
hostile policy headers, a tiny study (in process, or as ``cadqn study``
arguments) run with the greedy double, and the wheel of this source tree."""

import copy
import hashlib
import io
import json
import shutil
import subprocess
import sys
import warnings
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import safetensors.numpy
from hypothesis import strategies as st

import cadqn_sb3
from cadqn_sb3.portable import LegacyFormatWarning, Policy, PolicyFileError, load
from cadqn_sb3.studies.catalog import STUDIES
from cadqn_sb3.studies.runner import run_study
from doubles import double_pair


def make_checkpoint(path: Path, game: str = "conflict", obs_mode: str = "extended", seed: int = 0, **policy_kwargs) -> Path:
    """Save an untrained CA-DQN model (small buffer, seeded) at ``path``; return it.
    (SB3 and torch are imported here, so the numpy-only helpers below stay numpy-only.)"""
    import gymnasium as gym
    from stable_baselines3 import DQN

    from cadqn_sb3.policies import ConflictFreePolicy, ConflictPolicy
    from cadqn_sb3.training.replay_buffer import MaskedDictReplayBuffer

    if game == "conflict":
        env, policy = gym.make(cadqn_sb3.CONFLICT_ENV_ID, obs_mode=obs_mode), ConflictPolicy
    else:
        env, policy = gym.make(cadqn_sb3.CONFLICT_FREE_ENV_ID), ConflictFreePolicy
    model = DQN(
        policy, env, replay_buffer_class=MaskedDictReplayBuffer, buffer_size=100, seed=seed, policy_kwargs=policy_kwargs
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    return path


WIDTHS = {"conflict": (6, 5, 4, 3), "conflict_free": (4, 3)}


def dense(name: str, source: str, n_in: int, n_out: int, activation: str = "tanh") -> dict:
    return {"name": name, "op": "dense", "input": source, "in_features": n_in, "out_features": n_out, "activation": activation}


def layers_for(game: str, input_size: int) -> list[dict]:
    """The layer list of the paper's networks, as ``cadqn export`` writes it."""
    if game == "conflict_free":
        w1, w2 = WIDTHS[game]
        return [
            dense("layer1", "input", input_size, w1),
            dense("layer2", "layer1", w1, w2),
            dense("output", "layer2", w2, 5, "linear"),
        ]
    w1, w2, w3, w5 = WIDTHS[game]
    return [
        dense("layer1", "input", input_size, w1),
        dense("layer2", "layer1", w1, w2),
        dense("layer3", "layer2", w2, w3),
        {"name": "layer4", "op": "concat", "inputs": ["layer3", "layer1"], "size": w3 + w1},
        dense("layer5", "layer4", w3 + w1, w5),
        dense("output", "layer5", w5, 5, "linear"),
    ]


def make_policy(game: str = "conflict", obs_mode: str = "extended", head: str = "linear", bias: bool = True, seed: int = 0):
    """``(header, arrays)`` of a small random policy."""
    state_size = 12 if game == "conflict" else 2
    input_size = state_size + (5 if obs_mode == "extended" else 0)
    header = {
        "format": "cadqn-policy",
        "format_version": 2,
        "game": game,
        "obs_mode": obs_mode,
        "state_size": state_size,
        "input_size": input_size,
        "n_actions": 5,
        "actions": ["LEFT", "UP", "RIGHT", "DOWN", "STAY"],
        "layers": layers_for(game, input_size),
        "head": head,
        "bias": bias,
        "provenance": {"made_by": "tests"},
    }
    rng = np.random.default_rng(seed)
    arrays = {}
    for layer in header["layers"]:
        if layer["op"] == "dense":
            arrays[f"{layer['name']}.weight"] = rng.normal(size=(layer["out_features"], layer["in_features"])).astype(
                np.float32
            )
            if bias:
                arrays[f"{layer['name']}.bias"] = rng.normal(size=layer["out_features"]).astype(np.float32)
    return header, arrays


def safetensors_bytes(header: object, arrays: dict) -> bytes:
    """A ``.safetensors`` file of ``arrays`` with ``header`` (JSON-encoded) as its policy metadata."""
    return safetensors.numpy.save(arrays, metadata={"cadqn_policy": json.dumps(header)})


def write_policy(folder: Path, header: dict, weights: bytes | dict, name: str = "policy") -> Path:
    """Write ``folder/name.safetensors``: ``weights`` (the file's bytes, or arrays to store
    with ``header`` as the metadata). Returns its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.safetensors"
    path.write_bytes(safetensors_bytes(header, weights) if isinstance(weights, dict) else weights)
    return path


# -- the legacy .json + .npz format --------------------------------------------------


def legacy_header(header: dict) -> dict:
    """``header`` as the legacy format has it: version 1, naming its ``.npz`` (hash fixed by
    :func:`write_legacy_policy`)."""
    return {**header, "format_version": 1, "weights": {"file": "policy.npz", "sha256": "0" * 64}}


def npz_bytes(arrays: dict) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def write_legacy_policy(
    folder: Path, header: dict, weights: bytes | dict, name: str = "policy", fix_hash: bool = True
) -> Path:
    """Write ``header`` and ``weights`` (an ``.npz``'s bytes or arrays) as ``folder/name.*``;
    with ``fix_hash`` the header gets the weights' true SHA-256. Returns the header path."""
    folder.mkdir(parents=True, exist_ok=True)
    data = npz_bytes(weights) if isinstance(weights, dict) else weights
    (folder / f"{name}.npz").write_bytes(data)
    if fix_hash and isinstance(header.get("weights"), dict):
        header = {
            **header,
            "weights": {**header["weights"], "file": f"{name}.npz", "sha256": hashlib.sha256(data).hexdigest()},
        }
    path = folder / f"{name}.json"
    path.write_text(json.dumps(header))
    return path


def load_legacy_quietly(path: Path) -> Policy:
    """``load`` of a legacy policy, its deprecation warning silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LegacyFormatWarning)
        return load(path)


# -- hostile headers -----------------------------------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**40), 2**40) | st.floats(allow_nan=True) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=10,
)


def header_paths(header, prefix=()):
    """Every (path of keys/indices) to a value inside ``header``."""
    items = header.items() if isinstance(header, dict) else enumerate(header) if isinstance(header, list) else ()
    for key, value in items:
        yield prefix + (key,)
        yield from header_paths(value, prefix + (key,))


def with_value(header: dict, path: tuple, value) -> dict:
    """A copy of ``header`` with the value at ``path`` replaced by ``value``."""
    out = copy.deepcopy(header)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def load_error_with_a_fifo_at(path: Path, fifo: Path) -> str:
    """The PolicyFileError of ``load(path)`` with a FIFO made at ``fifo`` (a file it reads);
    fails the test if ``load`` blocks on it."""
    import os
    import threading

    if fifo.exists():
        fifo.unlink()
    os.mkfifo(fifo)
    result = {}

    def load_and_catch():
        with pytest.raises(PolicyFileError) as err:
            load(path)
        result["err"] = err

    worker = threading.Thread(target=load_and_catch, daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():  # unblock the reader so the test process can end
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("load blocked on a FIFO")
    return str(result["err"].value)


#: The study runner's policy loader, with the greedy double in place of the shipped policies.
LOADER = partial(double_pair, "extended", "default")
_BASE = STUDIES["time_vs_robots"]
#: ``time_vs_robots`` shrunk to two settings of 3 short missions in a small area.
TINY = replace(
    _BASE, base=replace(_BASE.base, area=(40.0, 40.0), n_targets=3, time_limit=20.0), axes_values={"n_robots": (3, 4)}
)
RUNS = 3


def run_tiny(out: Path, **kw):
    """Run :data:`TINY` (study seed 7, one worker unless ``workers`` is given) into ``out``."""
    kw.setdefault("workers", 1)
    return run_study(TINY, RUNS, 7, out, loader=LOADER, progress=False, **kw)


def tiny_study_argv(runs: int, robots: tuple[int, ...]) -> list[str]:
    """``cadqn study`` arguments for ``time_vs_robots`` with ``runs`` short missions per
    swarm size in ``robots``, 3 targets in a 40 x 40 m area, on two workers."""
    return [
        "time_vs_robots", "--runs", str(runs), "--robots", *map(str, robots), "--targets", "3", "--area", "40", "40",
        "--time-limit", "30", "--no-progress", "--workers", "2",
    ]  # fmt: skip


ROOT = Path(__file__).resolve().parents[1]
#: What a copy of the source tree for a wheel build leaves out.
NOT_SHIPPED = (
    ".git",
    ".venv",
    "logs",
    "runs",
    "out",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".hypothesis",
)


def build_wheel(work: Path) -> Path:
    """Copy this source tree to ``work/src``, build its wheel there (no dependencies, no
    build isolation) into ``work/dist`` and return the wheel's path."""
    shutil.copytree(ROOT, work / "src", symlinks=True, ignore=shutil.ignore_patterns(*NOT_SHIPPED))
    argv = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(work / "dist")]
    build = subprocess.run([*argv, str(work / "src")], capture_output=True, text=True, check=False, timeout=300)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (work / "dist").glob("cadqn_sb3-*.whl")
    return wheel
