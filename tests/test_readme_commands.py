"""The README's training commands, as written there, run at full speed without a tuned
shell (no OMP_NUM_THREADS) and without flooding stdout; ``cadqn`` sits beside the venv's
``python``, where the README's "activate" note puts it on PATH."""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def readme_commands(marker: str) -> list[list[str]]:
    """The commands of the README's first bash block that contains ``marker``, one argv
    each (backslash continuations joined), with ``python`` as this interpreter."""
    block = next(b for b in re.findall(r"```bash\n(.*?)```", README, re.S) if marker in b)
    commands = [shlex.split(line) for line in block.replace("\\\n", " ").splitlines() if line.strip()]
    return [[sys.executable if argv[0] == "python" else argv[0], *argv[1:]] for argv in commands]


#: Runs ``python -m MODULE ARGS`` unchanged, then reports torch's thread count.
THREADS = (
    "import atexit, runpy, sys, torch; module = sys.argv.pop(1); "
    "atexit.register(lambda: print('torch threads:', torch.get_num_threads())); "
    "runpy.run_module(module, run_name='__main__', alter_sys=True)"
)


def with_thread_report(argv: list[str]) -> list[str]:
    assert argv[1] == "-m"
    return [argv[0], "-c", THREADS, argv[2], *argv[3:]]


def test_the_readme_train_and_enjoy_commands_run_with_one_thread_and_a_quiet_log(tmp_path):
    train, enjoy = readme_commands("rl_zoo3.train --algo dqn --env CADQN-Conflict-v0")
    assert "rl_zoo3.train" in train and "rl_zoo3.enjoy" in enjoy
    train, enjoy = with_thread_report(train), with_thread_report(enjoy)
    (tmp_path / "zoo_configs").symlink_to(ROOT / "zoo_configs")
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    # the README's command with a smaller budget (later options win in argparse)
    out = subprocess.run(
        [*train, "-n", "1500", "--eval-freq", "750", "--eval-episodes", "10"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.splitlines()[-1] == "torch threads: 1"
    assert len(out.stdout.splitlines()) < 300  # SB3's default (every 4 episodes) prints ~1,550 lines here, this 91
    run = tmp_path / "logs" / "dqn" / "CADQN-Conflict-v0_1"
    assert (run / "best_model.zip").exists() and list((tmp_path / "logs" / "tb").iterdir())
    out = subprocess.run([*enjoy, "-n", "50"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.splitlines()[-1] == "torch threads: 1"


def test_cadqn_sits_beside_the_venvs_python():
    cadqn = Path(sys.executable).parent / "cadqn"
    out = subprocess.run([str(cadqn), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "evaluate" in out.stdout
    assert "source .venv/bin/activate" in README
