"""Every command block of the README runs as written on a fresh clone, at small sizes.

Each ``bash`` block's commands (backslash continuations joined) are matched to a row of
``SHRINK``: the options appended to make it small (argparse takes the last value), and
whether it is slow. A command the table does not know fails the test, so a new README
command comes with its smoke run. The ``python`` blocks run as written. Commands run in a
scratch folder that sees the repository's ``zoo_configs/`` and ``cadqn_sb3/`` (for the
shipped checkpoints' paths), with ``python`` and ``cadqn`` from this venv, as the README's
"activate" note puts them on PATH.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BIN = Path(sys.executable).parent
STAMP = Path(sys.prefix) / ".installed"

#: command prefix -> options that shrink it (appended: argparse keeps the last value)
SHRINK = {
    "make demo": [],
    "make test": [],
    "python -m rl_zoo3.train": ["-n", "1500", "--eval-freq", "750", "--eval-episodes", "10"],
    "python -m rl_zoo3.enjoy": ["-n", "50"],
    "cadqn evaluate": ["--episodes", "50"],
    "cadqn mission": ["--time-limit", "60"],
    "cadqn study --help": [],
    "cadqn study": ["--runs", "1", "--workers", "1", "--no-progress"],
}


def blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, re.S)


def commands() -> list[str]:
    """Every command of the README's bash blocks, comments dropped, continuations joined."""
    lines = "\n".join(blocks("bash")).replace("\\\n", " ").splitlines()
    return [shlex.join(shlex.split(line, comments=True)) for line in lines if shlex.split(line, comments=True)]


def rule(command: str) -> str:
    matches = [prefix for prefix in SHRINK if command.startswith(prefix)]
    assert matches, f"README command without a smoke run in SHRINK: {command}"
    return max(matches, key=len)


def argv(command: str) -> list[str]:
    words = shlex.split(command) + SHRINK[rule(command)]
    if words[0] == "python":
        words[0] = sys.executable
    elif words[0] == "cadqn":
        words[0] = str(BIN / "cadqn")
    return words


@pytest.fixture
def clone(tmp_path: Path) -> Path:
    """A scratch folder laid out like a clone's top level."""
    for name in ("zoo_configs", "cadqn_sb3"):
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def run(words: list[str], cwd: Path, timeout: int = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    out = subprocess.run(words, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"{shlex.join(words)}\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
    return out


def test_every_readme_command_has_a_smoke_run():
    assert {rule(c) for c in commands()} == set(SHRINK)


@pytest.mark.parametrize(
    "command",
    [
        c
        for c in commands()
        if rule(c) in ("cadqn mission", "cadqn study", "cadqn study --help") or c.startswith("cadqn evaluate cadqn_sb3/")
    ],
)
def test_the_readme_command_runs(command, clone):
    run(argv(command), clone)


def make_recipe(target: str) -> str:
    """The commands ``make TARGET`` would run, with this venv as the Makefile's (no reinstall: ``-o STAMP``)."""
    argv = ["make", "-s", "-n", "-C", str(ROOT), "-o", str(STAMP), target, f"VENV={sys.prefix}"]
    return subprocess.run(argv, capture_output=True, text=True, check=True).stdout


def test_make_demo_runs_its_recipe(clone):
    recipe = make_recipe("demo")
    assert "cadqn mission" in recipe
    run(["bash", "-ec", recipe], clone)
    assert (clone / "out" / "demo" / "mission.png").exists()


def test_make_test_runs_this_suite():
    assert "-m pytest" in make_recipe("test")


#: Runs ``python -m MODULE ARGS`` unchanged, then reports torch's thread count.
THREADS = (
    "import atexit, runpy, sys, torch; module = sys.argv.pop(1); "
    "atexit.register(lambda: print('torch threads:', torch.get_num_threads())); "
    "runpy.run_module(module, run_name='__main__', alter_sys=True)"
)


@pytest.mark.slow  # about a minute: trains 1,500 steps (tests/test_zoo_pipeline.py trains by default)
def test_train_enjoy_and_score_run_with_one_thread_and_a_quiet_log(clone):
    train, enjoy = (c for c in commands() if rule(c) in ("python -m rl_zoo3.train", "python -m rl_zoo3.enjoy"))
    score = next(c for c in commands() if c.startswith("cadqn evaluate logs/"))
    for command in (train, enjoy):  # the README's command with a smaller budget, torch's threads reported
        words = argv(command)
        out = run([words[0], "-c", THREADS, *words[2:]], clone)
        assert out.stdout.splitlines()[-1] == "torch threads: 1"
        if command == train:
            # SB3's default (every 4 episodes) prints ~1,550 lines here, --log-interval 200 fewer than 300
            assert len(out.stdout.splitlines()) < 300
            assert list((clone / "logs" / "tb").iterdir())
    out = run(argv(score), clone)
    assert "collision-free" in out.stdout


@pytest.mark.parametrize("block", blocks("python"), ids=lambda b: b.splitlines()[0][:40])
def test_the_readme_python_block_runs(block, clone):
    run([sys.executable, "-c", block], clone)


def test_cadqn_sits_beside_the_venvs_python():
    out = subprocess.run([str(BIN / "cadqn"), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "evaluate" in out.stdout
    assert "source .venv/bin/activate" in README
