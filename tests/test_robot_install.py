"""The robot-side install (docs/portable.md, "The robot-side install"): numpy, scipy, safetensors and filelock,
then the cadqn-sb3 wheel with ``pip install --no-deps``, in a venv that holds nothing else. It
loads a shipped policy with the numpy runner, runs a swarm mission, finds the wheel's
zoo_configs, and its ``cadqn`` command starts: ``--version``, ``--help``, ``mission`` (the
same summary as the full install) and ``study`` run, and a command that needs torch or
Gymnasium says so in one line.

The wheel build and venv take a minute on a busy machine (``slow``); the fast check runs
the same commands on this tree with numpy, scipy, safetensors and filelock alone on ``sys.path`` (``python -S``:
no site-packages)."""

import json
import subprocess
import sys
from pathlib import Path

import filelock
import numpy as np
import pytest
import safetensors
import scipy

from factories import build_wheel

ROOT = Path(__file__).resolve().parents[1]
STATE = [1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0]
MASK = [False, False, True, True, True]
HEAVY = ("torch", "stable_baselines3", "gymnasium", "pettingzoo", "rl_zoo3", "matplotlib", "tqdm")
ON_THE_ROBOT = (
    """
import importlib, importlib.util, json, sys
import numpy as np
import cadqn_sb3

from cadqn_sb3.portable import load_pretrained

policy = load_pretrained("conflict_extended")
action = policy.act(np.array(STATE, np.float32), np.array(MASK))
print(json.dumps({
    "action": int(action),
    "package": cadqn_sb3.__file__,
    "zoo_config": cadqn_sb3.zoo_config().read_text(),
    "installed": sorted(m for m in HEAVY if importlib.util.find_spec(m) is not None),
    "imported": sorted(m for m in HEAVY if m in sys.modules),
}))
""".replace("STATE", repr(STATE))
    .replace("MASK", repr(MASK))
    .replace("HEAVY", repr(HEAVY))
)

MISSION = """
import json
from cadqn_sb3.runtime import CadqnPlanner, MissionConfig, run_mission
from cadqn_sb3.runtime.policies import load_policy_pair
result = run_mission(MissionConfig(n_robots=3, n_targets=3), CadqnPlanner(load_policy_pair()), seed=2)
print(json.dumps(result.summary(), sort_keys=True, default=str))
"""


def link_robot_packages(folder: Path) -> Path:
    """``folder`` holding links to this interpreter's numpy, scipy, safetensors and filelock (the
    packages, their .libs and dist-info): "pip install numpy scipy safetensors filelock"
    without a network."""
    folder.mkdir()
    for package in (np, scipy, safetensors, filelock):
        home = Path(package.__file__).parent
        for entry in home.parent.glob(f"{package.__name__}*"):
            if entry.name.split("-")[0].split(".")[0] == package.__name__:
                (folder / entry.name).symlink_to(entry)
    return folder


@pytest.fixture(scope="module")
def bare_cadqn(tmp_path_factory) -> list[str]:
    """The ``cadqn`` command of this tree on an interpreter that sees the robot packages (numpy,
    scipy, safetensors, filelock) and the standard library only (``-I -S``: no site-packages, no PYTHONPATH)."""
    path = link_robot_packages(tmp_path_factory.mktemp("bare") / "site")
    (path / "cadqn_sb3").symlink_to(ROOT / "cadqn_sb3")
    start = (
        f"import sys, runpy; sys.path.insert(0, {str(path)!r}); sys.argv[0] = 'cadqn'; "
        "runpy.run_module('cadqn_sb3.cli', run_name='__main__')"
    )
    return [sys.executable, "-I", "-S", "-c", start]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The cadqn-sb3 wheel built from a copy of this tree, as the README builds it
    (``pip wheel --no-deps -w dist .``; here without build isolation: no network)."""
    return build_wheel(tmp_path_factory.mktemp("wheel"))


def venv_with(wheel: Path, folder: Path, packages: Path) -> Path:
    """A venv in ``folder`` that sees the packages in the folder ``packages`` (a .pth
    line) and has ``wheel`` installed with ``--no-deps``; its python."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True, timeout=120)
    python = folder / "bin" / "python"
    site = Path(
        subprocess.check_output(
            [str(python), "-I", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )
    (site / "packages.pth").write_text(f"{packages}\n")
    install = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "-q", str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    return python


@pytest.fixture(scope="module")
def robot_python(wheel, tmp_path_factory) -> Path:
    """A venv with the robot packages only (the test's own copies, linked in) and the
    wheel installed with ``--no-deps``."""
    work = tmp_path_factory.mktemp("robot")
    return venv_with(wheel, work / "venv", link_robot_packages(work / "numpy_scipy"))


def on_robot(python: Path, code: str) -> str:
    # -I: no PYTHONPATH, no user site: only what the venv holds
    done = subprocess.run([str(python), "-I", "-c", code], capture_output=True, text=True, timeout=300, cwd=python.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.strip().splitlines()[-1]


def cadqn(command: list[str], *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*command, *args], capture_output=True, text=True, timeout=300, cwd=cwd)


def check_the_robot_command(command: list[str], work: Path) -> None:
    """``--version``, ``--help``, ``mission`` (its JSON summary equal to the full install's)
    and the one-line refusal of the commands that need torch or Gymnasium."""
    from cadqn_sb3 import __version__

    assert cadqn(command, "--version", cwd=work).stdout.strip() == f"cadqn {__version__}"
    helped = cadqn(command, "--help", cwd=work)
    assert helped.returncode == 0 and all(name in helped.stdout for name in ("evaluate", "mission", "study"))
    mission = ["mission", "--robots", "3", "--seed", "0", "--json"]
    robot = cadqn(command, *mission, "robot.json", cwd=work)
    assert robot.returncode == 0, robot.stderr[-3000:]
    full = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3", *mission, str(work / "full.json")], capture_output=True, text=True, timeout=300
    )
    assert full.returncode == 0, full.stderr[-3000:]
    assert json.loads((work / "robot.json").read_text()) == json.loads((work / "full.json").read_text())
    assert robot.stdout.splitlines()[:-1] == full.stdout.splitlines()[:-1]  # the same summary (last line: the file)
    for name in ("evaluate", "export", "games"):
        refused = cadqn(command, name, "model.zip", cwd=work)
        assert refused.returncode == 2 and "Traceback" not in refused.stderr
        (line,) = refused.stderr.strip().splitlines()
        assert line.startswith(f"cadqn {name}: error: needs ") and "not installed" in line
    no_picture = cadqn(command, "mission", "--png", "m.png", cwd=work)
    assert no_picture.returncode == 2 and no_picture.stderr.strip() == (
        "cadqn mission: error: --png needs matplotlib, which is not installed (pip install matplotlib)"
    )


def test_the_cadqn_command_starts_and_runs_missions_with_the_robot_packages_only(bare_cadqn, tmp_path):
    check_the_robot_command(bare_cadqn, tmp_path)


def test_a_study_runs_with_the_robot_packages_only_and_says_it_draws_no_figure(bare_cadqn, tmp_path):
    done = cadqn(
        bare_cadqn,
        "study",
        "mrt_share",
        "--runs",
        "1",
        "--workers",
        "1",
        "--targets",
        "3",
        "--time-limit",
        "60",
        "--out",
        "s",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "s" / "mrt_share_summary.csv").is_file() and not (tmp_path / "s" / "mrt_share.png").exists()
    assert "no mrt_share.png: matplotlib is not installed" in done.stdout


@pytest.mark.slow
def test_the_wheels_cadqn_command_on_the_robot(robot_python, tmp_path):
    check_the_robot_command([str(robot_python.parent / "cadqn")], tmp_path)


@pytest.mark.slow
def test_a_robot_with_the_robot_packages_only_runs_a_shipped_policy(robot_python):
    from cadqn_sb3.portable import load_pretrained

    out = json.loads(on_robot(robot_python, ON_THE_ROBOT))
    assert out["installed"] == [] and out["imported"] == []  # nothing heavy is even there
    assert str(robot_python.parents[1]) in out["package"]  # the installed wheel, not this tree
    expected = load_pretrained("conflict_extended").act(np.array(STATE, np.float32), np.array(MASK))
    assert out["action"] == expected


@pytest.mark.slow
def test_the_wheel_carries_the_zoo_configs(robot_python):
    out = json.loads(on_robot(robot_python, ON_THE_ROBOT))
    assert out["zoo_config"] == (ROOT / "zoo_configs" / "dqn.yml").read_text()


@pytest.mark.slow
def test_a_robot_with_the_robot_packages_only_runs_a_mission(robot_python):
    from cadqn_sb3.runtime import CadqnPlanner, MissionConfig, run_mission
    from cadqn_sb3.runtime.policies import load_policy_pair

    robot = json.loads(on_robot(robot_python, MISSION))
    here = json.loads(
        json.dumps(
            run_mission(MissionConfig(n_robots=3, n_targets=3), CadqnPlanner(load_policy_pair()), seed=2).summary(),
            sort_keys=True,
            default=str,
        )
    )
    assert robot == here and robot["n_targets"] == 3  # the same mission, bit for bit


def test_zoo_config_finds_the_shipped_yaml_and_names_them_when_asked_for_another():
    import cadqn_sb3

    assert cadqn_sb3.zoo_config().read_text() == (ROOT / "zoo_configs" / "dqn.yml").read_text()
    with pytest.raises(FileNotFoundError, match=r"no zoo config 'ppo.yml'; shipped: \['dqn.yml', 'ppo_mask.yml'\]"):
        cadqn_sb3.zoo_config("ppo.yml")


@pytest.mark.slow
def test_the_wheel_with_the_full_dependencies_evaluates_a_shipped_checkpoint(wheel, tmp_path):
    """The wheel in a venv that sees this install's dependencies (not this tree): the
    torch side of the package (SB3 checkpoint, evaluator) works from the wheel alone."""
    import sysconfig

    python = venv_with(wheel, tmp_path / "venv", Path(sysconfig.get_paths()["purelib"]))
    code = (
        "import cadqn_sb3, sys; from cadqn_sb3.cli import main; print(cadqn_sb3.__file__); "
        "sys.exit(main(['evaluate', str(cadqn_sb3.pretrained_zoo_folder() / 'dqn' / 'CADQN-ConflictFree-v0_1' / "
        "'CADQN-ConflictFree-v0.zip'), '--episodes', '50']))"
    )
    done = subprocess.run([str(python), "-I", "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert str(tmp_path / "venv") in done.stdout.splitlines()[0]  # the wheel's copy, not this tree
    assert "reached" in done.stdout
