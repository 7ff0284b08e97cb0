"""The documentation site's pages hold to the code: the API reference lists every name each
package exports, the runtime page every ``cadqn mission`` option, and the pages' Python
examples and the custom planner example run."""

import importlib
import re
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cadqn_sb3.cli import build_parser
from cadqn_sb3.runtime import Commands, MissionConfig, Planner, run_mission

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PACKAGES = [
    "cadqn_sb3.runtime",
    "cadqn_sb3.envs",
    "cadqn_sb3.portable",
    "cadqn_sb3.policies",
    "cadqn_sb3.training",
    "cadqn_sb3.baselines",
    "cadqn_sb3.studies",
    "cadqn_sb3.core",
    "cadqn_sb3.export",
]
#: the pages' Python examples that run whole missions or load torch (seconds each)
SLOW_EXAMPLES = {"runtime.md", "pretrained.md"}


def autosummary_lists(page: Path) -> dict[str, set[str]]:
    """``{current module: names}`` of every autosummary directive on ``page``."""
    listed: dict[str, set[str]] = {}
    for block in re.findall(r"```\{eval-rst\}\n(.*?)```", page.read_text(), re.S):
        module = re.search(r"^\.\. currentmodule:: (\S+)", block, re.M)
        names = re.findall(r"^   (?!:)(\S+)$", block.split(".. autosummary::", 1)[-1], re.M)
        listed.setdefault(module.group(1) if module else "", set()).update(names)
    return listed


@pytest.mark.parametrize("package", PACKAGES)
def test_the_api_reference_lists_every_exported_name(package):
    assert autosummary_lists(DOCS / "api.md")[package] == set(importlib.import_module(package).__all__)


def mission_options() -> set[str]:
    mission = build_parser()._subparsers._group_actions[0].choices["mission"]
    return {option for action in mission._actions for option in action.option_strings if option.startswith("--")} - {"--help"}


def test_the_runtime_page_documents_every_mission_option():
    table = "\n".join(line for line in (DOCS / "runtime.md").read_text().splitlines() if line.startswith("| `--"))
    assert mission_options() - set(re.findall(r"`(--[\w-]+)", table)) == set()


def python_examples() -> list:
    found = []
    for page in sorted(DOCS.glob("*.md")):
        for k, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), re.S)):
            marks = [pytest.mark.slow] if page.name in SLOW_EXAMPLES else []
            found.append(pytest.param(block, id=f"{page.stem}-{k}", marks=marks))
    return found


@pytest.mark.parametrize("block", python_examples())
def test_the_pages_python_examples_run(block, tmp_path):
    (tmp_path / "cadqn_sb3").symlink_to(ROOT / "cadqn_sb3")  # the pages' paths are a clone's
    out = subprocess.run(
        [sys.executable, "-c", block],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env={"MPLBACKEND": "Agg", "PATH": str(Path(sys.executable).parent)},
    )
    assert out.returncode == 0, out.stderr[-3000:]


@pytest.fixture(scope="module")
def example():
    return runpy.run_path(str(ROOT / "examples" / "nearest_target_planner.py"))


def test_the_custom_planner_example_is_a_planner_that_completes_a_mission(example):
    planner = example["NearestTargetPlanner"]()
    assert isinstance(planner, Planner)
    result = run_mission(MissionConfig(n_robots=3, n_targets=5, area=(50.0, 50.0), time_limit=120.0), planner, seed=2)
    assert result.success and planner.decisions > 0 and planner.messages == 0
    assert 0 < result.summary()["diagnostics"]["targets_visited"] <= len(result.visits)


def test_the_custom_planner_commands_every_robot_to_a_world_point(example):
    from cadqn_sb3.runtime import Mission

    planner = example["NearestTargetPlanner"]()
    mission = Mission(MissionConfig(n_robots=4), planner)
    mission.reset(seed=0)
    commands = planner.decide(mission.observe())
    assert isinstance(commands, Commands) and commands.goal.shape == (4, 2)
    assert not commands.relative.any() and np.all(commands.arrive > mission.time)


@pytest.mark.slow
def test_the_custom_planner_example_runs_as_its_page_shows():
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "nearest_target_planner.py"), "--robots", "6", "--seed", "1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    shown = (DOCS / "runtime.md").read_text().split("$ python examples/nearest_target_planner.py --robots 6 --seed 1\n")[1]
    assert out.stdout == shown.split("```")[0]
