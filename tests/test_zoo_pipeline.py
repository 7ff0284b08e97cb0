"""End to end: the real rl-zoo commands with the project's YAML, then `cadqn evaluate`."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cadqn_sb3.training import TAGS

ROOT = Path(__file__).resolve().parents[1]
CONF = str(ROOT / "zoo_configs" / "dqn.yml")
ENV = "CADQN-Conflict-v0"


def zoo(module, *args, cwd):
    cmd = [sys.executable, "-m", f"rl_zoo3.{module}", "--algo", "dqn", "--gym-packages", "cadqn_sb3", *args]
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    return out.stdout


def cadqn(*args, cwd):
    return subprocess.run([sys.executable, "-m", "cadqn_sb3.cli", *args], cwd=cwd, capture_output=True, text=True)


@pytest.fixture(scope="module")
def curriculum(tmp_path_factory):
    """Stage 1 (2 robots) and a continued stage 2 (3 robots, -i), a few hundred steps each."""
    work = tmp_path_factory.mktemp("zoo")
    common = ["--env", ENV, "-conf", CONF, "-n", "400", "--eval-freq", "200", "--eval-episodes", "10",
              "--seed", "3", "--hyperparams", "learning_starts:50"]
    zoo("train", *common, "-f", "stage1", "--tensorboard-log", "tb", "--env-kwargs", "n_robots:2", cwd=work)
    best = work / "stage1" / "dqn" / f"{ENV}_1" / "best_model.zip"
    zoo("train", *common, "-f", "stage2", "--env-kwargs", "n_robots:3", "obs_mode:'paper'", "-i", str(best), cwd=work)
    return work


def test_zoo_train_writes_checkpoints_and_config(curriculum):
    run = curriculum / "stage1" / "dqn" / f"{ENV}_1"
    assert (run / f"{ENV}.zip").exists() and (run / "best_model.zip").exists()
    assert "SelfPlayCallback" in (run / ENV / "config.yml").read_text()


def test_zoo_train_logs_the_documented_tensorboard_tags(curriculum):
    (events,) = (curriculum / "tb" / ENV).glob("DQN_*")
    acc = EventAccumulator(str(events))
    acc.Reload()
    assert set(TAGS.values()) <= set(acc.Tags()["scalars"])


def test_zoo_continues_a_stage_with_minus_i(curriculum):
    run = curriculum / "stage2" / "dqn" / f"{ENV}_1"
    assert (run / "best_model.zip").exists()
    assert "n_robots: 3" in (run / ENV / "config.yml").read_text() or "n_robots" in (run / ENV / "args.yml").read_text()


def test_zoo_enjoy_runs_without_rendering(curriculum):
    out = zoo("enjoy", "--env", ENV, "-f", "stage2", "--exp-id", "1", "--load-best", "--no-render", "-n", "60",
              "--env-kwargs", "n_robots:3", cwd=curriculum)
    assert "Atari" not in out  # it ran the CA-DQN env to the end


def test_cadqn_evaluate_reports_a_table_and_json(curriculum):
    best = curriculum / "stage2" / "dqn" / f"{ENV}_1" / "best_model.zip"
    out = cadqn("evaluate", str(best), "--episodes", "30", "--json", "r.json", cwd=curriculum)
    assert out.returncode == 0, out.stderr
    assert "collision-free" in out.stdout
    report = json.loads((curriculum / "r.json").read_text())
    assert [s["n_robots"] for s in report["scores"]] == [2, 3, 4]
    assert report["game"] == "conflict" and report["obs_mode"] == "paper"
    for s in report["scores"]:
        assert 0 <= s["collision_free"] <= 1 and s["mean_gap"] >= -1e-9


@pytest.mark.parametrize(
    "args, words",
    [
        (["missing.zip"], "not found"),
        (["BEST", "--episodes", "0"], "--episodes"),
        (["BEST", "--robots", "5"], "--robots"),
        (["BEST", "--game", "conflict_free"], "not conflict_free"),
        (["BEST", "--obs-mode", "extended"], "not extended"),
        (["args.yml"], "args.yml"),
    ],
)
def test_cadqn_evaluate_bad_input_is_one_line(curriculum, args, words):
    best = str(curriculum / "stage2" / "dqn" / f"{ENV}_1" / "best_model.zip")
    args = [best if a == "BEST" else a for a in args]
    if args == ["args.yml"]:
        args = [str(curriculum / "stage2" / "dqn" / f"{ENV}_1" / ENV / "args.yml")]
    out = cadqn("evaluate", *args, cwd=curriculum)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], out.stderr
    assert "Traceback" not in out.stderr
