"""The robot-side install (README, "Robot-side install"): numpy, scipy and safetensors, then
the cadqn-sb3 wheel with ``pip install --no-deps``, in a venv that holds nothing else. It
loads a shipped policy with the numpy runner, runs a swarm mission, and finds the
wheel's zoo_configs."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import safetensors
import scipy

ROOT = Path(__file__).resolve().parents[1]
STATE = [1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0]
MASK = [False, False, True, True, True]
HEAVY = ("torch", "stable_baselines3", "gymnasium", "pettingzoo", "rl_zoo3", "matplotlib", "tqdm")
NOT_SHIPPED = (".git", ".venv", "logs", "out", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
               ".hypothesis")

ON_THE_ROBOT = """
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
""".replace("STATE", repr(STATE)).replace("MASK", repr(MASK)).replace("HEAVY", repr(HEAVY))

MISSION = """
import json
from cadqn_sb3.runtime import CadqnPlanner, MissionConfig, run_mission
from cadqn_sb3.runtime.policies import load_policy_pair
result = run_mission(MissionConfig(n_robots=3, n_targets=3), CadqnPlanner(load_policy_pair()), seed=2)
print(json.dumps(result.summary(), sort_keys=True, default=str))
"""


@pytest.fixture(scope="module")
def robot_python(tmp_path_factory) -> Path:
    """A venv with numpy, scipy and safetensors only (the test's own copies, linked in) and
    the cadqn-sb3 wheel built from this tree, installed with ``--no-deps``."""
    work = tmp_path_factory.mktemp("robot")
    shutil.copytree(ROOT, work / "src", symlinks=True, ignore=shutil.ignore_patterns(*NOT_SHIPPED))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                            "-w", str(work / "dist"), str(work / "src")], capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (work / "dist").glob("cadqn_sb3-*.whl")
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(work / "venv")], check=True, timeout=120)
    python = work / "venv" / "bin" / "python"
    # "pip install numpy scipy safetensors" without a network: link this interpreter's copies in
    scientific = work / "numpy_scipy"
    scientific.mkdir()
    for package in (np, scipy, safetensors):
        home = Path(package.__file__).parent
        for entry in home.parent.glob(f"{package.__name__}*"):  # the package, its .libs and dist-info
            if entry.name.split("-")[0].split(".")[0] == package.__name__:
                (scientific / entry.name).symlink_to(entry)
    robot_site = Path(subprocess.check_output(
        [str(python), "-I", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True).strip())
    (robot_site / "numpy_scipy.pth").write_text(f"{scientific}\n")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
                              "--no-index", "-q", str(wheel)], capture_output=True, text=True, timeout=300)
    assert install.returncode == 0, install.stderr[-3000:]
    return python


def on_robot(python: Path, code: str) -> str:
    # -I: no PYTHONPATH, no user site: only what the venv holds
    done = subprocess.run([str(python), "-I", "-c", code], capture_output=True, text=True, timeout=300,
                          cwd=python.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.strip().splitlines()[-1]


def test_a_robot_with_numpy_scipy_and_safetensors_only_runs_a_shipped_policy(robot_python):
    from cadqn_sb3.portable import load_pretrained

    out = json.loads(on_robot(robot_python, ON_THE_ROBOT))
    assert out["installed"] == [] and out["imported"] == []  # nothing heavy is even there
    assert str(robot_python.parents[1]) in out["package"]  # the installed wheel, not this tree
    expected = load_pretrained("conflict_extended").act(np.array(STATE, np.float32), np.array(MASK))
    assert out["action"] == expected


def test_the_wheel_carries_the_zoo_configs(robot_python):
    out = json.loads(on_robot(robot_python, ON_THE_ROBOT))
    assert out["zoo_config"] == (ROOT / "zoo_configs" / "dqn.yml").read_text()


def test_a_robot_with_numpy_scipy_and_safetensors_only_runs_a_mission(robot_python):
    from cadqn_sb3.runtime import CadqnPlanner, MissionConfig, run_mission
    from cadqn_sb3.runtime.policies import load_policy_pair

    robot = json.loads(on_robot(robot_python, MISSION))
    here = json.loads(json.dumps(run_mission(MissionConfig(n_robots=3, n_targets=3), CadqnPlanner(load_policy_pair()), seed=2)
                                 .summary(), sort_keys=True, default=str))
    assert robot == here and robot["n_targets"] == 3  # the same mission, bit for bit


def test_zoo_config_finds_the_shipped_yaml_and_names_them_when_asked_for_another():
    import cadqn_sb3

    assert cadqn_sb3.zoo_config().read_text() == (ROOT / "zoo_configs" / "dqn.yml").read_text()
    with pytest.raises(FileNotFoundError, match=r"no zoo config 'ppo.yml'; shipped: \['dqn.yml', 'ppo_mask.yml'\]"):
        cadqn_sb3.zoo_config("ppo.yml")
