"""SB3 checkpoints are read without running code from them (``cadqn evaluate``/``export``).

Each hostile checkpoint carries a pickle that would create a canary file when
unpickled. By default the canary must never appear; with ``--trust-checkpoint`` (SB3's
own loader) it does, which shows the payload is live and the tests can fail.
"""

import base64
import io
import json
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import torch

from cadqn_sb3.cli import main
from cadqn_sb3.training.checkpoint import CheckpointError, global_reference, read_checkpoint
from factories import make_checkpoint


class Canary:
    """Unpickling this creates the file ``path`` (``open(path, "w")``)."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> Path:
    return make_checkpoint(tmp_path_factory.mktemp("clean") / "model.zip", net_arch=[8, 7, 6, 5])


def hostile(clean: Path, folder: Path, where: str) -> tuple[Path, Path]:
    """A copy of ``clean`` with the canary pickle in ``where`` (a ``data`` key or
    ``policy.pth``); returns the checkpoint and the canary path."""
    canary = folder / f"canary_{where}"
    payload = pickle.dumps(Canary(canary))
    out = folder / f"hostile_{where}.zip"
    with zipfile.ZipFile(clean) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            blob = src.read(name)
            if name == "data" and where != "policy.pth":
                data = json.loads(blob)
                data[where] = {":type:": "<class 'object'>", ":serialized:": base64.b64encode(payload).decode()}
                blob = json.dumps(data).encode()
            if name == "policy.pth" and where == "policy.pth":
                buf = io.BytesIO()
                torch.save({"q_net.q_net.layer1.weight": Canary(canary)}, buf)
                blob = buf.getvalue()
            dst.writestr(name, blob)
    return out, canary


COMMANDS = {
    "evaluate": lambda ckpt, out: ["evaluate", str(ckpt), "--episodes", "5", "--robots", "2"],
    "export": lambda ckpt, out: ["export", str(ckpt), "-o", str(out / "policy")],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("where", ["learning_rate", "observation_space", "exploration_schedule", "_last_obs"])
def test_a_payload_in_an_unused_entry_never_runs_and_the_checkpoint_still_loads(clean, tmp_path, capsys, command, where):
    ckpt, canary = hostile(clean, tmp_path, where)
    assert main(COMMANDS[command](ckpt, tmp_path)) == 0, capsys.readouterr().err
    assert not canary.exists()


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize(
    "where, message",
    [
        ("policy_class", "policy_class: the entry is not a plain class reference; pass --trust-checkpoint"),
        ("policy_kwargs", "policy_kwargs hold Python objects"),
        ("policy.pth", "policy.pth is not a plain tensor file"),
    ],
)
def test_a_payload_where_the_loader_looks_is_refused_in_one_line(clean, tmp_path, capsys, command, where, message):
    ckpt, canary = hostile(clean, tmp_path, where)
    assert main(COMMANDS[command](ckpt, tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"cadqn {command}: error: ") and message in err and err.count("\n") == 1, err
    assert not canary.exists()
    assert not (tmp_path / "policy.safetensors").exists()


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_trust_checkpoint_uses_sb3s_loader_which_does_run_the_payload(clean, tmp_path, capsys, command):
    ckpt, canary = hostile(clean, tmp_path, "learning_rate")
    main([*COMMANDS[command](ckpt, tmp_path), "--trust-checkpoint"])
    assert canary.exists()


def test_the_real_command_never_runs_the_payload(clean, tmp_path):
    ckpt, canary = hostile(clean, tmp_path, "policy_class")
    out = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3", "evaluate", str(ckpt), "--episodes", "5"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "--trust-checkpoint" in out.stderr and not canary.exists()


def test_the_safe_reader_gives_the_same_network_as_sb3(clean):
    from stable_baselines3 import DQN

    safe, full = read_checkpoint(clean).policy.state_dict(), DQN.load(clean, device="cpu").policy.state_dict()
    assert safe.keys() == full.keys() and all(torch.equal(safe[k], full[k]) for k in safe)


@pytest.mark.parametrize(
    "data",
    [
        pickle.dumps(Canary("x")),
        pickle.dumps(open, protocol=2)[:-1] + b"N.",  # a reference plus more
        b"\x80\x05junk",
    ],
)
def test_global_reference_accepts_only_a_bare_class_reference(data):
    with pytest.raises(CheckpointError):
        global_reference(data)


def test_global_reference_reads_what_cloudpickle_writes():
    from cadqn_sb3.policies import ConflictPolicy

    for protocol in (2, 5):
        assert global_reference(pickle.dumps(ConflictPolicy, protocol=protocol)) == (
            ConflictPolicy.__module__,
            "ConflictPolicy",
        )


def test_oversized_members_are_refused_before_they_are_read(clean, tmp_path, monkeypatch):
    import cadqn_sb3.training.checkpoint as checkpoint

    monkeypatch.setattr(checkpoint, "MAX_POLICY_BYTES", 100)
    with pytest.raises(CheckpointError, match=r"member 'policy\.pth' is .* bytes, more than the 100 allowed"):
        read_checkpoint(clean)


# -- the fine-tune command, non-finite weights, files that are not files ------------


def fine_tune_main(ckpt: Path, folder: Path, *extra: str) -> int:
    from cadqn_sb3.training import fine_tune

    return fine_tune.main(
        [
            str(ckpt),
            "-f",
            str(folder),
            "--rounds",
            "1",
            "--restarts",
            "1",
            "--max-sweeps",
            "1",
            "--fit-steps",
            "5",
            "--no-progress",
            *extra,
        ]
    )


def test_fine_tune_refuses_a_payload_where_the_reader_looks_and_never_runs_it(clean, tmp_path, capsys):
    ckpt, canary = hostile(clean, tmp_path, "policy_class")
    assert fine_tune_main(ckpt, tmp_path / "tuned") == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and "policy_class: the entry is not a plain class reference" in err
        and "--trust-checkpoint" in err
    ), err
    assert not canary.exists() and not (tmp_path / "tuned" / "best_model.zip").exists()


@pytest.mark.slow
def test_fine_tune_never_runs_a_payload_in_an_unused_entry_and_keeps_it_inert(clean, tmp_path, capsys):
    from stable_baselines3 import DQN

    ckpt, canary = hostile(clean, tmp_path, "learning_rate")
    assert fine_tune_main(ckpt, tmp_path / "tuned") == 0, capsys.readouterr().err
    assert not canary.exists()
    tuned = tmp_path / "tuned" / "best_model.zip"
    before, after = read_checkpoint(ckpt).policy.state_dict(), read_checkpoint(tuned).policy.state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before)  # the weights were replaced...
    with zipfile.ZipFile(ckpt) as a, zipfile.ZipFile(tuned) as b:  # ...and nothing else
        assert a.namelist() == b.namelist() and a.read("data") == b.read("data")
    DQN.load(tuned, device="cpu", custom_objects={"learning_rate": 0.0})  # SB3 loads it (payload entry overridden)
    assert not canary.exists()


def non_finite(clean: Path, folder: Path, value: float) -> Path:
    """A copy of ``clean`` with one weight set to ``value``."""
    state = read_checkpoint(clean).policy.state_dict()
    state["q_net.q_net.layer1.weight"][0, 0] = value
    buf = io.BytesIO()
    torch.save(state, buf)
    out = folder / f"weights_{value}.zip"
    with zipfile.ZipFile(clean) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, buf.getvalue() if name == "policy.pth" else src.read(name))
    return out


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
@pytest.mark.parametrize("trust", [False, True])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_checkpoint_with_non_finite_weights_is_refused_not_scored(clean, tmp_path, capsys, command, trust, value):
    ckpt = non_finite(clean, tmp_path, value)
    assert main([*COMMANDS[command](ckpt, tmp_path), *(["--trust-checkpoint"] if trust else [])]) == 2
    out, err = capsys.readouterr()
    assert "q_net.q_net.layer1.weight" in err and "hold NaN or infinite values" in err and err.count("\n") == 1, err
    assert "collision-free" not in out and not (tmp_path / "policy.json").exists()


def test_fine_tune_refuses_non_finite_weights(clean, tmp_path, capsys):
    assert fine_tune_main(non_finite(clean, tmp_path, float("nan")), tmp_path / "tuned") == 2
    assert "hold NaN or infinite values" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "folder"])
def test_read_checkpoint_refuses_what_is_not_a_regular_file_at_once(tmp_path, deadline, kind):
    path = tmp_path / "model.zip"
    {"fifo": lambda: os.mkfifo(path), "dev-zero": lambda: path.symlink_to("/dev/zero"), "folder": path.mkdir}[kind]()
    with deadline(5), pytest.raises(CheckpointError, match="is not a regular file"):
        read_checkpoint(path)


def test_fine_tune_refuses_an_output_over_its_input_before_the_work(clean, tmp_path, capsys):
    start = tmp_path / "best_model.zip"
    start.write_bytes(clean.read_bytes())
    with pytest.raises(SystemExit) as stop:
        fine_tune_main(start, tmp_path)
    err = capsys.readouterr().err
    assert (
        stop.value.code == 2 and err.count("\n") == 1 and "is the model input; an output must not overwrite an input" in err
    ), err
    assert start.read_bytes() == clean.read_bytes()
