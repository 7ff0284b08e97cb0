"""End to end: the real rl-zoo commands with the project's YAML, then `cadqn evaluate`."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cadqn_sb3.export.promote import POLICY_FILES
from cadqn_sb3.training import SB3_TAGS, TAGS

ROOT = Path(__file__).resolve().parents[1]
CONF = str(ROOT / "zoo_configs" / "dqn.yml")
ENV = "CADQN-Conflict-v0"


# three rl-zoo training stages, then packaging; the smoke test of the rl-zoo commands is
# tests/test_readme_commands.py
pytestmark = pytest.mark.slow


def zoo(module, *args, cwd):
    cmd = [sys.executable, "-m", f"rl_zoo3.{module}", "--algo", "dqn", "--gym-packages", "cadqn_sb3", *args]
    out = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    return out.stdout


def cadqn(*args, cwd):
    return subprocess.run([sys.executable, "-m", "cadqn_sb3.cli", *args], cwd=cwd, capture_output=True, text=True)


@pytest.fixture(scope="module")
def curriculum(tmp_path_factory):
    """The paper-mode curriculum as scripts/train_curriculum.sh runs it, 400 steps a stage:
    2 robots, 3 robots (-i), 2-4 robots (-i), in logs/curriculum/paper_{2,3,mixed}."""
    work = tmp_path_factory.mktemp("zoo")
    common = [
        "--env",
        ENV,
        "-conf",
        CONF,
        "-n",
        "400",
        "--eval-freq",
        "200",
        "--eval-episodes",
        "10",
        "--n-eval-envs",
        "2",
        "--seed",
        "3",
        "--hyperparams",
        "learning_starts:50",
        "replay_buffer_kwargs:dict(n_steps=20,gamma=0.9)",
    ]
    previous = []
    for stage, robots in (("paper_2", "2"), ("paper_3", "3"), ("paper_mixed", "[2,3,4]")):
        out = zoo(
            "train",
            *common,
            "-f",
            f"logs/{stage}",
            "--tensorboard-log",
            "tb",
            "--env-kwargs",
            f"n_robots:{robots}",
            "obs_mode:'paper'",
            *previous,
            cwd=work,
        )
        (work / f"{stage}.out").write_text(out)
        previous = ["-i", str(work / "logs" / stage / "dqn" / f"{ENV}_1" / "best_model.zip")]
    return work


def run_dir(work, stage="paper_3"):
    return work / "logs" / stage / "dqn" / f"{ENV}_1"


def test_zoo_train_writes_checkpoints_and_config(curriculum):
    run = run_dir(curriculum, "paper_2")
    assert (run / f"{ENV}.zip").exists() and (run / "best_model.zip").exists()
    assert "SelfPlayCallback" in (run / ENV / "config.yml").read_text()


def test_zoo_trains_on_the_yamls_vectorised_envs_with_batched_self_play(curriculum):
    config = yaml.load((run_dir(curriculum, "paper_2") / ENV / "config.yml").read_text(), Loader=yaml.UnsafeLoader)
    n_envs = dict(config)["n_envs"]
    assert n_envs > 1 and dict(config)["vec_env_wrapper"] == "cadqn_sb3.training.SelfPlayVecEnv"
    assert f"self-play: {n_envs} training env(s)" in (curriculum / "paper_2.out").read_text()
    assert len(list(run_dir(curriculum, "paper_2").glob("*.monitor.csv"))) == n_envs


def test_zoo_train_logs_the_documented_tensorboard_tags(curriculum):
    events = sorted((curriculum / "tb" / ENV).glob("DQN_*"))[0]
    acc = EventAccumulator(str(events))
    acc.Reload()
    assert set(TAGS.values()) | set(SB3_TAGS.values()) <= set(acc.Tags()["scalars"])


def test_zoo_continues_a_stage_with_minus_i(curriculum):
    for stage, robots in (("paper_3", 3), ("paper_mixed", [2, 3, 4])):
        run = run_dir(curriculum, stage)
        assert (run / "best_model.zip").exists()
        args = yaml.load((run / ENV / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
        assert args["env_kwargs"]["n_robots"] == robots
        assert args["trained_agent"].endswith("best_model.zip")


def test_zoo_enjoy_runs_without_rendering(curriculum):
    out = zoo(
        "enjoy",
        "--env",
        ENV,
        "-f",
        "logs/paper_3",
        "--exp-id",
        "1",
        "--load-best",
        "--no-render",
        "-n",
        "60",
        "--env-kwargs",
        "n_robots:3",
        cwd=curriculum,
    )
    assert "Atari" not in out  # it ran the CA-DQN env to the end


def test_cadqn_evaluate_reports_a_table_and_json(curriculum):
    best = run_dir(curriculum) / "best_model.zip"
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
    best = str(run_dir(curriculum) / "best_model.zip")
    args = [best if a == "BEST" else a for a in args]
    if args == ["args.yml"]:
        args = [str(run_dir(curriculum) / ENV / "args.yml")]
    out = cadqn("evaluate", *args, cwd=curriculum)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_packaging_writes_every_shipped_file(curriculum):
    # the curriculum's last stage, as scripts/train_curriculum.sh runs it (tiny budget)
    tuned = subprocess.run(
        [
            sys.executable,
            "-m",
            "cadqn_sb3.training.fine_tune",
            str(run_dir(curriculum, "paper_mixed") / "best_model.zip"),
            "-f",
            "logs/paper_fine_tune",
            "--seed",
            "0",
            "--restarts",
            "1",
            "--max-sweeps",
            "1",
            "--rounds",
            "1",
            "--fit-steps",
            "50",
        ],
        cwd=curriculum,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert tuned.returncode == 0, tuned.stderr[-3000:]
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "cadqn_sb3.export.pretrained",
            "--logs",
            "logs",
            "--out",
            "pretrained",
            "--only",
            "conflict_paper",
            "--episodes",
            "20",
            "--figures",
            "figures",
        ],
        cwd=curriculum,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    folder = curriculum / "pretrained" / "conflict_paper"
    assert set(POLICY_FILES) <= {p.name for p in folder.iterdir()}
    figure = curriculum / "figures" / "training_curve_conflict_paper.png"
    assert figure.read_bytes() == (folder / "training_curve.png").read_bytes()
    assert "library_name: stable-baselines3" in (folder / "README.md").read_text()
    # the rl-zoo layout of the fresh package: enjoy loads it as it loads the shipped one
    zoo_run = curriculum / "pretrained" / "rl_zoo" / "dqn" / f"{ENV}_1"
    assert (zoo_run / f"{ENV}.zip").resolve() == (folder / "model.zip").resolve()
    enjoyed = zoo(
        "enjoy",
        "--env",
        ENV,
        "-f",
        "pretrained/rl_zoo",
        "--exp-id",
        "1",
        "--no-render",
        "-n",
        "20",
        "--num-threads",
        "1",
        cwd=curriculum,
    )
    assert f"{ENV}_1/{ENV}.zip" in enjoyed
    report = json.loads((folder / "evaluation.json").read_text())
    assert [s["episodes"] for s in report["scores"]] == [20, 20, 20]
    assert report["checkpoint"] == "model.zip"  # the same report wherever the folder lies
    # the packaging scores as `cadqn evaluate` does, without going through the command
    evaluated = cadqn("evaluate", "model.zip", "--episodes", "20", "--seed", "0", "--json", "again.json", cwd=folder)
    assert evaluated.returncode == 0, evaluated.stderr
    assert json.loads((folder / "again.json").read_text()) == report
    assert (folder / "evaluation.txt").read_text() == f"$ cadqn evaluate model.zip --episodes 20 --seed 0\n{evaluated.stdout}"
    provenance = json.loads((folder / "provenance.json").read_text())
    assert [s["stage"] for s in provenance["stages"]] == ["paper_2", "paper_3", "paper_mixed"]
    assert [s["n_timesteps"] for s in provenance["stages"]] == [400, 400, 400]  # each stage's -n
    assert "| `paper_mixed` | 400 |" in (folder / "README.md").read_text()
    # the fine-tune's network ships, and its record is in the provenance
    assert (folder / "model.zip").read_bytes() == (curriculum / "logs" / "paper_fine_tune" / "best_model.zip").read_bytes()
    assert provenance["fine_tune"]["config"]["restarts"] == 1
