"""The shipped policies' model cards (built by huggingface_hub's ModelCardData; that
they are current is tests/test_pretrained_zoo.py's): licensed, with today's upload
commands and each stage's true step count; and ``make promote``, which shows the
evaluation diff before copying."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from huggingface_hub import ModelCard

from cadqn_sb3.export.model_card import load_zoo_yaml, model_card
from cadqn_sb3.export.promote import POLICY_FILES, evaluation_diff, promote
from cadqn_sb3.portable.format import policy_bytes, read_policy_file
from cadqn_sb3.portable.shipped import PRETRAINED_DIR, SHIPPED
from cadqn_sb3.safe_files import UnsafeFileError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_the_card_parses_with_its_license_and_one_metric_per_score(name):
    card = ModelCard.load(PRETRAINED_DIR / name / "README.md")
    assert card.data.license == yaml.safe_load((ROOT / "CITATION.cff").read_text())["license"].lower() == "mit"
    assert card.data.library_name == "stable-baselines3"
    evaluation = json.loads((PRETRAINED_DIR / name / "evaluation.json").read_text())
    scores = [(row, key) for row in evaluation["scores"] for key in row if key not in ("n_robots", "n_masked", "episodes")]
    assert len(card.data.eval_results) == len(scores)
    first_row, first_key = scores[0]
    expected = first_row[first_key] * (100 if first_key in ("collision_free", "solved", "reached") else 1)
    assert card.data.eval_results[0].metric_value == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_the_card_gives_current_upload_commands_and_each_stages_steps(name):
    text = (PRETRAINED_DIR / name / "README.md").read_text()
    assert "hf auth login" in text and "hf upload <user>/" in text and "huggingface-cli" not in text
    stages = json.loads((PRETRAINED_DIR / name / "provenance.json").read_text())["stages"]
    for stage in stages:
        assert f"| `{stage['stage']}` | {stage['n_timesteps']:,} |" in text
    # the last stage's -n, which rl-zoo's config.yml does not show (it keeps the YAML's n_timesteps)
    last = load_zoo_yaml(PRETRAINED_DIR / name / "args.yml")["n_timesteps"]
    assert last in (-1, stages[-1]["n_timesteps"])
    assert "`n_timesteps`" not in text


def test_rl_zoos_yaml_is_read_safely(tmp_path):
    path = tmp_path / "config.yml"
    path.write_text("!!python/object/apply:collections.OrderedDict\n- - [a, 1]\n  - [b, [2, 3]]\n")
    assert load_zoo_yaml(path) == {"a": 1, "b": [2, 3]}
    path.write_text("!!python/object/apply:os.system ['touch ran']\n")
    with pytest.raises(UnsafeFileError, match="expected a mapping"):
        load_zoo_yaml(path)
    assert not (tmp_path / "ran").exists()


def test_the_old_packaging_command_still_refreshes_the_cards_with_a_warning(tmp_path):
    out = tmp_path / "pretrained"
    shutil.copytree(PRETRAINED_DIR, out, symlinks=True)
    (out / "conflict_free" / "README.md").write_text("stale\n")
    done = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3.training.pretrained", "--refresh", "--out", str(out), "--only", "conflict_free"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "deprecated: use python -m cadqn_sb3.export.pretrained" in done.stderr
    assert (out / "conflict_free" / "README.md").read_text() == model_card("conflict_free", out)


def test_packaging_needs_a_run_folder_unless_it_only_refreshes(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cadqn_sb3.export.pretrained"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "--logs and --out are required" in done.stderr


@pytest.fixture
def run_and_shipped(tmp_path):
    """A run folder whose conflict_free differs from the shipped one in one score and in
    its weights, and a copy of the shipped policies to promote it into."""
    shipped = tmp_path / "shipped"
    shutil.copytree(PRETRAINED_DIR, shipped, symlinks=True)
    new = tmp_path / "run" / "pretrained" / "conflict_free"
    shutil.copytree(PRETRAINED_DIR / "conflict_free", new)
    report = json.loads((new / "evaluation.json").read_text())
    report["scores"][1]["reached"] = 0.5
    (new / "evaluation.json").write_text(json.dumps(report))
    header, arrays = read_policy_file(new / "policy.safetensors")
    first = sorted(arrays)[0]
    arrays[first] = arrays[first] + np.float32(0.25)
    (new / "policy.safetensors").write_bytes(policy_bytes(header, arrays))
    (tmp_path / "run" / "figures").mkdir()
    (tmp_path / "run" / "figures" / "training_curve_conflict_free.png").write_bytes(b"png")
    return tmp_path / "run", shipped


def test_the_evaluation_diff_marks_each_changed_score_and_the_weights(run_and_shipped):
    run, shipped = run_and_shipped
    lines = evaluation_diff(shipped / "conflict_free", run / "pretrained" / "conflict_free")
    changed = [line for line in lines if line.startswith("* ")]
    assert len(changed) == 1 and "2 masked reached" in changed[0] and changed[0].endswith("->   0.50000")
    assert lines[-1] == "  weights (policy.safetensors): differ (largest difference 0.25)"
    same = evaluation_diff(shipped / "conflict_free", shipped / "conflict_free")
    assert not [line for line in same if line.startswith("* ")] and same[-1].endswith("identical")


def test_promote_prints_the_diff_then_copies_and_dry_run_copies_nothing(run_and_shipped, tmp_path, capsys):
    run, shipped = run_and_shipped
    figures = tmp_path / "figures"
    promote(run, shipped, figures, dry_run=True)
    assert "* 2 masked reached" in capsys.readouterr().out
    shipped_file = PRETRAINED_DIR / "conflict_free" / "policy.safetensors"
    assert (shipped / "conflict_free" / "policy.safetensors").read_bytes() == shipped_file.read_bytes()
    assert promote(run, shipped, figures) == ["conflict_free"]
    for f in POLICY_FILES:
        assert (shipped / "conflict_free" / f).read_bytes() == (run / "pretrained" / "conflict_free" / f).read_bytes()
    assert (figures / "training_curve_conflict_free.png").read_bytes() == b"png"
    zoo_model = shipped / "rl_zoo" / "dqn" / "CADQN-ConflictFree-v0_1" / "CADQN-ConflictFree-v0.zip"
    assert zoo_model.resolve() == (shipped / "conflict_free" / "model.zip").resolve()


def test_promote_refuses_a_folder_without_packaged_policies(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3.export.promote", str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "no packaged policy" in done.stderr
