"""``make train``'s script: bad settings are refused in one line before anything runs,
and nothing is written outside the run folder (the full curriculum is measured by hand:
docs/decisions.md, "Reproducible training")."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def train_script(tmp_path: Path, **settings: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "RUN": str(tmp_path / "run"), "PY": "false", **settings}  # PY=false: no Python may start
    return subprocess.run(
        ["bash", str(ROOT / "scripts" / "train_curriculum.sh")], capture_output=True, text=True, timeout=60, env=env
    )


@pytest.mark.parametrize(
    "settings, words",
    [
        ({"ONLY": "conflict_paper bogus"}, "ONLY: unknown policy bogus"),
        ({"JOBS": "0"}, "JOBS: expected an integer >= 1, got '0'"),
        ({"JOBS": "two"}, "JOBS: expected an integer >= 1, got 'two'"),
    ],
)
def test_bad_settings_are_refused_in_one_line_before_anything_runs(tmp_path, settings, words):
    done = train_script(tmp_path, **settings)
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [done.stderr.strip()] and words in done.stderr
    assert not (tmp_path / "run").exists()


def test_a_failing_chain_names_its_log_and_writes_only_in_the_run_folder(tmp_path):
    done = train_script(tmp_path, ONLY="conflict_free")
    assert (
        done.returncode == 1 and f"the free chain failed; the end of {tmp_path / 'run' / 'logs' / 'free.log'}" in done.stderr
    )
    assert sorted(p.name for p in (tmp_path / "run" / "logs").iterdir()) == ["free.log"]


def test_make_promote_needs_a_run():
    # -o: take the venv as it is (no reinstall)
    done = subprocess.run(
        ["make", "-s", "-o", ".venv/.installed", "promote", "RUN="], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert done.returncode != 0 and "make promote RUN=runs/train-" in done.stderr
