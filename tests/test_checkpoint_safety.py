"""SB3 checkpoints are read without running code from them (``cadqn evaluate``/``export``).

Each hostile checkpoint carries a pickle that would create a canary file when
unpickled. By default the canary must never appear; with ``--trust-checkpoint`` (SB3's
own loader) it does, which shows the payload is live and the tests can fail.
"""

import base64
import io
import json
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import torch
from test_export import make_checkpoint

from cadqn_sb3.cli import main
from cadqn_sb3.training.checkpoint import CheckpointError, global_reference, read_checkpoint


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
@pytest.mark.parametrize("where, message", [
    ("policy_class", "policy_class: the entry is not a plain class reference; pass --trust-checkpoint"),
    ("policy_kwargs", "policy_kwargs hold Python objects"),
    ("policy.pth", "policy.pth is not a plain tensor file"),
])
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
    out = subprocess.run([sys.executable, "-m", "cadqn_sb3", "evaluate", str(ckpt), "--episodes", "5"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "--trust-checkpoint" in out.stderr and not canary.exists()


def test_the_safe_reader_gives_the_same_network_as_sb3(clean):
    from stable_baselines3 import DQN

    safe, full = read_checkpoint(clean).policy.state_dict(), DQN.load(clean, device="cpu").policy.state_dict()
    assert safe.keys() == full.keys() and all(torch.equal(safe[k], full[k]) for k in safe)


@pytest.mark.parametrize("data", [
    pickle.dumps(Canary("x")),
    pickle.dumps(open, protocol=2)[:-1] + b"N.",   # a reference plus more
    b"\x80\x05junk",
])
def test_global_reference_accepts_only_a_bare_class_reference(data):
    with pytest.raises(CheckpointError):
        global_reference(data)


def test_global_reference_reads_what_cloudpickle_writes():
    from cadqn_sb3.policies import ConflictPolicy

    for protocol in (2, 5):
        assert global_reference(pickle.dumps(ConflictPolicy, protocol=protocol)) == (ConflictPolicy.__module__, "ConflictPolicy")


def test_oversized_members_are_refused_before_they_are_read(clean, tmp_path, monkeypatch):
    import cadqn_sb3.training.checkpoint as checkpoint

    monkeypatch.setattr(checkpoint, "MAX_POLICY_BYTES", 100)
    with pytest.raises(CheckpointError, match="member 'policy.pth' is .* bytes, more than the 100 allowed"):
        read_checkpoint(clean)
