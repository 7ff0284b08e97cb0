"""cadqn_sb3.export and ``cadqn export``: an SB3 checkpoint → portable policy files."""

import hashlib
import json
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
import torch as th
import yaml
from safetensors import safe_open
from stable_baselines3 import DQN

import cadqn_sb3
from cadqn_sb3.cli import main
from cadqn_sb3.export import export_checkpoint, policy_export
from cadqn_sb3.portable import load
from cadqn_sb3.portable.format import read_policy_file
from factories import make_checkpoint


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    return make_checkpoint(tmp_path_factory.mktemp("ckpt") / "model.zip", net_arch=[8, 7, 6, 5])


@pytest.fixture(scope="module")
def exported(checkpoint, tmp_path_factory) -> tuple[dict, Path]:
    written = export_checkpoint(checkpoint, tmp_path_factory.mktemp("out") / "policy")
    return read_policy_file(written.policy)[0], written.policy


def test_export_writes_a_header_describing_the_conflict_network(exported):
    header, _ = exported
    assert {k: header[k] for k in ("format", "format_version", "game", "obs_mode", "state_size", "input_size")} == {
        "format": "cadqn-policy",
        "format_version": 2,
        "game": "conflict",
        "obs_mode": "extended",
        "state_size": 12,
        "input_size": 17,
    }
    assert header["n_actions"] == 5 and header["actions"] == ["LEFT", "UP", "RIGHT", "DOWN", "STAY"]
    assert (header["head"], header["bias"]) == ("linear", True)
    assert [(layer["name"], layer["op"]) for layer in header["layers"]] == [
        ("layer1", "dense"),
        ("layer2", "dense"),
        ("layer3", "dense"),
        ("layer4", "concat"),
        ("layer5", "dense"),
        ("output", "dense"),
    ]
    assert header["layers"][3] == {"name": "layer4", "op": "concat", "inputs": ["layer3", "layer1"], "size": 14}
    assert [layer.get("activation") for layer in header["layers"]] == ["tanh", "tanh", "tanh", None, "tanh", "linear"]
    assert [layer.get("out_features") for layer in header["layers"]] == [8, 7, 6, None, 5, 5]


def test_weights_are_plain_float32_tensors_named_by_layer_with_the_header_as_metadata(exported):
    header, path = exported
    assert path.suffix == ".safetensors" and "weights" not in header
    with safe_open(path, framework="numpy") as f:  # any safetensors reader, no torch
        assert sorted(f.keys()) == sorted(
            f"{n}.{p}" for n in ("layer1", "layer2", "layer3", "layer5", "output") for p in ("weight", "bias")
        )
        assert f.get_tensor("layer5.weight").shape == (5, 14) and f.get_tensor("layer5.weight").dtype == np.float32
        assert json.loads(f.metadata()["cadqn_policy"]) == header


def test_header_records_how_the_policy_was_made(exported, checkpoint):
    import stable_baselines3

    prov = exported[0]["provenance"]
    assert prov["cadqn_sb3_version"] == cadqn_sb3.__version__
    assert prov["stable_baselines3_version"] == stable_baselines3.__version__
    assert prov["checkpoint"] == {"file": "model.zip", "sha256": hashlib.sha256(checkpoint.read_bytes()).hexdigest()}
    assert prov["policy_class"] == "cadqn_sb3.policies.masked_dqn_policy.ConflictPolicy"
    assert prov["net_arch"] == [8, 7, 6, 5]
    assert (prov["seed"], prov["num_timesteps"], prov["zoo"]) == (0, 0, {})


def test_provenance_reads_the_rl_zoo_run_beside_the_checkpoint(checkpoint, tmp_path):
    run = tmp_path / "logs" / "dqn" / "CADQN-Conflict-v0_1"
    (run / "CADQN-Conflict-v0").mkdir(parents=True)
    zip_path = run / "CADQN-Conflict-v0.zip"
    zip_path.write_bytes(checkpoint.read_bytes())
    # As rl-zoo writes them: yaml.dump of OrderedDicts, with Python tags.
    config = OrderedDict(
        [
            ("batch_size", 64),
            ("policy", "cadqn_sb3.policies.ConflictPolicy"),
            ("policy_kwargs", "dict(net_arch=[64, 64, 64, 64])"),
        ]
    )
    (run / "CADQN-Conflict-v0" / "config.yml").write_text(yaml.dump(config))
    (run / "CADQN-Conflict-v0" / "args.yml").write_text(yaml.dump(OrderedDict([("env", "CADQN-Conflict-v0"), ("seed", 123)])))
    (run / "CADQN-Conflict-v0" / "command.txt").write_text("python -m rl_zoo3.train --algo dqn --seed 123\n")
    prov = read_policy_file(export_checkpoint(zip_path, tmp_path / "policy").policy)[0]["provenance"]
    assert prov["zoo"] == {
        "env": "CADQN-Conflict-v0",
        "config": dict(config),
        "args": {"env": "CADQN-Conflict-v0", "seed": 123},
        "command": "python -m rl_zoo3.train --algo dqn --seed 123",
    }
    assert prov["seed"] == 123


def test_zoo_yaml_is_read_without_constructing_objects(checkpoint, tmp_path):
    marker = tmp_path / "pwned"
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "args.yml").write_text(
        f"!!python/object/apply:pathlib.Path.touch [!!python/object/apply:pathlib.Path ['{marker}']]\n"
    )
    zip_path = tmp_path / "model.zip"
    zip_path.write_bytes(checkpoint.read_bytes())
    export_checkpoint(zip_path, tmp_path / "policy")
    assert not marker.exists()


@pytest.mark.parametrize("suffix", [".safetensors", ".onnx", ".json", ".npz"])
def test_a_policy_suffix_on_the_output_is_dropped(checkpoint, tmp_path, suffix):
    written = export_checkpoint(checkpoint, tmp_path / f"sub/pol-1{suffix}")
    assert (written.policy, written.onnx) == (tmp_path / "sub/pol-1.safetensors", None)
    assert load(written.policy).game == "conflict"


def test_a_checkpoint_of_another_policy_is_refused_in_one_line(tmp_path):
    path = tmp_path / "cartpole.zip"
    DQN("MlpPolicy", "CartPole-v1", buffer_size=100).save(path)
    with pytest.raises(ValueError, match=r"^\S+cartpole.zip: checkpoint policy is DQNPolicy, not a CA-DQN policy$"):
        export_checkpoint(path, tmp_path / "policy")


def test_a_file_that_is_not_a_checkpoint_is_refused(tmp_path):
    path = tmp_path / "junk.zip"
    path.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"junk\.zip is not a loadable SB3 DQN checkpoint"):
        export_checkpoint(path, tmp_path / "policy")
    with pytest.raises(ValueError, match="checkpoint not found"):
        export_checkpoint(tmp_path / "absent.zip", tmp_path / "policy")


def test_an_export_that_would_disagree_with_torch_writes_nothing(checkpoint, tmp_path, monkeypatch):
    monkeypatch.setattr(policy_export, "torch_output", lambda body, x: np.zeros((len(x), 5), np.float32) + 1)
    with pytest.raises(ValueError, match="the numpy policy differs from the torch network"):
        export_checkpoint(checkpoint, tmp_path / "out" / "policy")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_correct_network_with_large_q_values_exports(tmp_path):
    # float32 rounding grows with |Q|: this network's numpy and torch outputs differ by
    # ~4e-5 (the 1e-5 absolute bound refused it), about 1e-6 of its largest |Q|.
    path = make_checkpoint(tmp_path / "model.zip", seed=1)
    model = DQN.load(path, device="cpu")
    body = model.policy.q_net.q_net
    with th.no_grad():
        for weights in body.parameters():
            weights.mul_(3.0)
        body.output.weight.mul_(30.0)
    model.save(path)
    written = export_checkpoint(path, tmp_path / "policy", onnx=True)
    probe = policy_export.probe_inputs(17)
    expected = policy_export.torch_output(body, probe)
    gap = np.abs(load(written.policy).q_values(probe) - expected).max()
    assert np.abs(expected).max() > 10 and gap > policy_export.TOLERANCE  # the case the absolute bound failed
    assert gap <= policy_export.agreement_bound(expected)


@pytest.mark.parametrize(
    "scale, gap, accepted",
    [(1.0, 0.9e-5, True), (1.0, 2e-5, False), (0.1, 2e-5, False), (50.0, 4.74e-5, True), (50.0, 6e-4, False)],
)
def test_the_agreement_bound_is_1e_5_relative_to_the_q_scale_floored_at_one(scale, gap, accepted):
    expected = np.full((4, 5), scale, np.float32)
    expected[0, 0] = -scale
    got = expected.copy()
    got[1, 2] += gap
    if accepted:
        policy_export.check_agreement(expected, got, "the numpy policy")
    else:
        with pytest.raises(ValueError, match=r"differs from the torch network by .* x max\(1, max\|Q\|\)"):
            policy_export.check_agreement(expected, got, "the numpy policy")


def test_re_export_replaces_the_files_and_leaves_no_temporary_files(checkpoint, tmp_path):
    first = export_checkpoint(checkpoint, tmp_path / "policy")
    first.policy.write_bytes(b"stale")
    export_checkpoint(checkpoint, tmp_path / "policy")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.safetensors"]
    assert load(first.policy).input_size == 17


# -- the command ---------------------------------------------------------------------


def test_cadqn_export_help_explains_every_option_with_its_default(capsys):
    with pytest.raises(SystemExit) as done:
        main(["export", "--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for option in ("checkpoint", "-o OUTPUT, --output OUTPUT", "--onnx"):
        assert option in text
    assert "(default: 'policy' beside the checkpoint" in text and "(default: off)" in text


def test_cadqn_export_writes_policy_beside_the_checkpoint_by_default(checkpoint, tmp_path, capsys):
    zip_path = tmp_path / "model.zip"
    zip_path.write_bytes(checkpoint.read_bytes())
    assert main(["export", str(zip_path)]) == 0
    assert capsys.readouterr().out.split() == ["wrote", str(tmp_path / "policy.safetensors")]
    assert load(tmp_path / "policy.safetensors").obs_mode == "extended"


def test_cadqn_export_into_an_existing_folder_writes_folder_policy(checkpoint, tmp_path):
    assert main(["export", str(checkpoint), "-o", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.safetensors"]


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("absent.zip", None, "checkpoint not found"),
        ("model.pt", b"x", "CHECKPOINT must be an SB3 .zip checkpoint (or a legacy policy .json), got"),
        ("old.json", b"{}", "old.json: header has no 'format' field"),
        ("junk.zip", b"x", "is not a loadable SB3 DQN checkpoint"),
    ],
)
def test_cadqn_export_bad_input_is_one_line_and_exit_2(tmp_path, capsys, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    assert main(["export", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cadqn export: error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "out.safetensors").exists()


def test_exported_files_are_readable_by_others_0644_not_0600(checkpoint, tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        written = export_checkpoint(checkpoint, tmp_path / "policy")
    finally:
        os.umask(old)
    assert stat.S_IMODE(written.policy.stat().st_mode) == 0o644


def test_cadqn_export_converts_a_legacy_policy_to_the_same_weights(checkpoint, tmp_path, capsys):
    from factories import legacy_header, load_legacy_quietly, write_legacy_policy

    header, arrays = read_policy_file(export_checkpoint(checkpoint, tmp_path / "new" / "policy").policy)
    old = write_legacy_policy(tmp_path / "old", legacy_header(header), arrays)
    assert main(["export", str(old), "-o", str(tmp_path / "converted")]) == 0
    assert capsys.readouterr().out.split() == ["wrote", str(tmp_path / "converted.safetensors")]
    converted_header, converted = read_policy_file(tmp_path / "converted.safetensors")
    assert converted_header == header
    assert all(converted[k].tobytes() == arrays[k].tobytes() for k in arrays) and sorted(converted) == sorted(arrays)
    x = np.random.default_rng(0).uniform(-1, 1, (64, 17)).astype(np.float32)
    assert load(tmp_path / "converted.safetensors").q_values(x).tobytes() == load_legacy_quietly(old).q_values(x).tobytes()
