"""Every rl-zoo script a user reaches for, run for real with the plugin on tiny budgets:
``-optimize`` on both envs (also distributed over one Optuna RDB study), ``record_video``,
``plots.plot_train`` (reward and success), ``--vec-env subproc``."""

import csv
import subprocess
import sys
from pathlib import Path

import optuna
import pytest

ROOT = Path(__file__).resolve().parents[1]
CONF = str(ROOT / "zoo_configs" / "dqn.yml")
CONFLICT, FREE = "CADQN-Conflict-v0", "CADQN-ConflictFree-v0"
TRAIN = [
    sys.executable,
    "-m",
    "rl_zoo3.train",
    "--algo",
    "dqn",
    "--gym-packages",
    "cadqn_sb3",
    "-conf",
    CONF,
    "--num-threads",
    "1",
]
OPTIMIZE = [
    *TRAIN,
    "-optimize",
    "--sampler",
    "random",
    "--pruner",
    "none",
    "-n",
    "300",
    "--n-evaluations",
    "1",
    "--eval-episodes",
    "5",
    "--no-optim-plots",
]
#: rl-zoo's record_video has no --gym-packages: import the plugin, then run the script unchanged
RECORD_VIDEO = [sys.executable, "-c", "import cadqn_sb3, runpy; runpy.run_module('rl_zoo3.record_video', run_name='__main__')"]
#: rl-zoo's record_video through the plugin's wrapper, on the conflict-free env
RECORD_VIDEO_WRAPPER = [sys.executable, "-m", "cadqn_sb3.training.zoo", "record_video", "--algo", "dqn", "--env", FREE]
#: A short rl-zoo training on two subprocess envs (more ``--hyperparams`` may follow).
SUBPROC_TRAIN = [*TRAIN, "-n", "300", "--vec-env", "subproc", "--hyperparams", "n_envs:2"]


def run(cmd, cwd, timeout=120):
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def ok(cmd, cwd, timeout=120):
    out = run(cmd, cwd, timeout)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def free_run(tmp_path_factory):
    """A 1,500-step conflict-free run in logs/dqn/CADQN-ConflictFree-v0_1 (Monitor CSVs)."""
    work = tmp_path_factory.mktemp("zoo_scripts")
    ok(
        [*TRAIN, "--env", FREE, "-n", "1500", "--hyperparams", "learning_starts:100", "-f", "logs", "--log-interval", "-2"],
        work,
    )
    return work


@pytest.mark.parametrize("env_id", [pytest.param(CONFLICT, marks=pytest.mark.slow), FREE])  # one in the default run
def test_optimize_runs_rl_zoos_dqn_search_space_and_writes_the_report(env_id, tmp_path):
    out = ok([*OPTIMIZE, "--env", env_id, "--n-trials", "2", "-f", "opt"], tmp_path)
    assert out.stderr.count("finished with value") == 2, out.stderr[-2000:]  # Optuna's log of each trial
    (report,) = (tmp_path / "opt" / "dqn").glob(f"report_{env_id}_2-trials-*.csv")  # needs pandas ([zoo])
    rows = list(csv.DictReader(report.open()))
    assert [r["state"] for r in rows] == ["COMPLETE", "COMPLETE"]
    assert {r["params_net_arch"] for r in rows} <= {"small", "medium", "big"}


@pytest.mark.slow
def test_several_workers_tune_one_study_in_optunas_rdb_storage(tmp_path):
    storage = f"sqlite:///{tmp_path / 'tune.db'}"
    # create the study first: workers that both find no database race to create its tables
    ok(
        [
            str(Path(sys.executable).parent / "optuna"),
            "create-study",
            "--storage",
            storage,
            "--study-name",
            "free",
            "--direction",
            "maximize",
        ],
        tmp_path,
    )
    cmd = [*OPTIMIZE, "--env", FREE, "--n-trials", "2", "--storage", storage, "--study-name", "free", "-f", "opt"]
    workers = [
        subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    outs = [w.communicate(timeout=120) for w in workers]
    assert [w.returncode for w in workers] == [0, 0], [o[1][-2000:] for o in outs]
    trials = optuna.load_study(study_name="free", storage=storage).trials
    assert sorted(t.number for t in trials) == [0, 1, 2, 3]  # one study, numbered across the workers
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in trials)
    assert all(err.count("finished with value") == 2 for _, err in outs)


@pytest.mark.slow
def test_record_video_without_the_plugin_imported_fails_as_rl_zoo_has_no_gym_packages(free_run):
    out = run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.record_video",
            "--algo",
            "dqn",
            "--env",
            FREE,
            "-f",
            "logs",
            "--exp-id",
            "1",
            "-n",
            "20",
        ],
        free_run,
    )
    assert out.returncode != 0 and f"KeyError: '{FREE}'" in out.stderr


@pytest.mark.slow
def test_record_video_through_the_documented_import_route_writes_a_video(free_run):
    assert f'python -c "{RECORD_VIDEO[2]}"' in (ROOT / "docs" / "training.md").read_text()  # the route the docs give
    ok([*RECORD_VIDEO, "--algo", "dqn", "--env", FREE, "-f", "logs", "--exp-id", "1", "-n", "40", "-o", "videos"], free_run)
    (video,) = (free_run / "videos").glob("*.mp4")
    assert video.stat().st_size > 1000


@pytest.mark.slow
def test_the_monitor_csv_records_is_success(free_run):
    monitor = sorted((free_run / "logs" / "dqn" / f"{FREE}_1").glob("*.monitor.csv"))[0]  # one per env
    lines = monitor.read_text().splitlines()
    assert lines[1] == "r,l,t,is_success" and len(lines) > 12
    assert {line.split(",")[3] for line in lines[2:]} <= {"True", "False"}


PLOT = """
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from rl_zoo3.plots.plot_train import plot_train
sys.argv = ["plot_train", *sys.argv[1:]]
plot_train()
lines = plt.gcf().axes[0].get_lines()
print(len(lines), min(lines[0].get_ydata()), max(lines[0].get_ydata()))
"""


@pytest.mark.slow
@pytest.mark.parametrize("y_axis", ["reward", "success"])
def test_plot_train_draws_reward_and_success_curves(free_run, y_axis):
    args = ["-a", "dqn", "-e", FREE, "-f", "logs", "-w", "5", "-y", y_axis]
    ok([sys.executable, "-m", "rl_zoo3.plots.plot_train", *args], free_run)  # the real command (Agg: no window)
    out = ok([sys.executable, "-c", PLOT, *args], free_run)
    assert "No data available" not in out.stdout
    n_lines, low, high = out.stdout.split()[-3:]
    assert n_lines == "1"
    if y_axis == "success":
        assert 0.0 <= float(low) <= float(high) <= 1.0


def test_plot_train_through_the_plugins_wrapper_writes_the_figure(free_run):
    out = ok(
        [
            sys.executable,
            "-m",
            "cadqn_sb3.training.zoo",
            "plot_train",
            "-o",
            "curves/success.png",
            "-a",
            "dqn",
            "-e",
            FREE,
            "-f",
            "logs",
            "-w",
            "5",
            "-y",
            "success",
        ],
        free_run,
    )
    figure = free_run / "curves" / "success.png"
    assert out.stdout.strip().endswith("wrote curves/success.png") and figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_record_video_through_the_plugins_wrapper_films_the_shipped_policy(tmp_path):
    import cadqn_sb3

    ok([*RECORD_VIDEO_WRAPPER, "-f", str(cadqn_sb3.pretrained_zoo_folder()), "--exp-id", "1", "-n", "40", "-o", "videos",
        "--trust-checkpoint"], tmp_path, timeout=300)  # fmt: skip
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 1000


def test_record_video_through_the_plugins_wrapper_needs_trust(tmp_path):
    out = run([*RECORD_VIDEO_WRAPPER, "-f", "logs", "--exp-id", "1"], tmp_path)
    assert out.returncode == 2 and "--trust-checkpoint" in out.stderr and "Traceback" not in out.stderr


def test_subproc_envs_with_self_play_are_refused_before_any_worker_starts(tmp_path):
    out = run([*SUBPROC_TRAIN, "--env", CONFLICT, "--eval-freq", "-1", "-f", "logs"], tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert lines == [lines[0]] and "SelfPlayCallback" in lines[0] and "--vec-env dummy" in lines[0], out.stderr
    assert "Traceback" not in out.stderr
    # refused while rl-zoo reads the YAML's callbacks: before its log folder and its envs
    assert not (tmp_path / "logs").exists()


@pytest.mark.slow
def test_subproc_envs_train_the_conflict_free_policy(tmp_path):
    ok(
        [*SUBPROC_TRAIN, "learning_starts:50", "--env", FREE, "--eval-freq", "-1", "-f", "logs"],
        tmp_path,
    )
    assert (tmp_path / "logs" / "dqn" / f"{FREE}_1" / f"{FREE}.zip").exists()
