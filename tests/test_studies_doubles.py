"""Stand-ins for the shipped policies in study runs (the tests' greedy double), as
top-level functions so that spawned study workers can unpickle them, and the command
line that runs ``cadqn study`` with them in a fresh process, and a look into a study's
store."""

import sqlite3
import subprocess
import sys
from pathlib import Path

from test_runtime_doubles import GreedyPolicy, greedy_pair

from cadqn_sb3.runtime import PolicyPair

TESTS = Path(__file__).resolve().parent
WITH_DOUBLE = """
import sys
sys.path.insert(0, {tests!r})
import test_studies_doubles as doubles
import cadqn_sb3.cli.study as study_cli
study_cli.mission_policies = doubles.double_pair
study_cli.conflict_policies = doubles.double_conflict
from cadqn_sb3 import cli
sys.exit(cli.main(sys.argv[1:]))
"""


def double_pair(conflict: str, free: str) -> PolicyPair:
    """The greedy double in place of ``load_policy_pair(conflict, free)``."""
    return greedy_pair()


def double_conflict(specs: tuple[str, ...]) -> dict[str, GreedyPolicy]:
    """The greedy conflict double under every requested name."""
    return {spec: GreedyPolicy("conflict") for spec in specs}


def study_command(*args: str, double: bool = True) -> list[str]:
    """The argv of ``cadqn study ARGS`` in a fresh interpreter (with the doubles, or real)."""
    if double:
        return [sys.executable, "-c", WITH_DOUBLE.format(tests=str(TESTS)), "study", *args]
    return [sys.executable, "-m", "cadqn_sb3.cli", "study", *args]


def cadqn_study(*args: str, double: bool = True, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``cadqn study ARGS`` to the end."""
    return subprocess.run(study_command(*args, double=double), capture_output=True, text=True, timeout=timeout)


def stored_rows(folder: Path, study: str = "time_vs_robots") -> int:
    """Rows in the store of ``study`` in ``folder``, read-only (0 while there is none)."""
    try:
        with sqlite3.connect(f"file:{folder / (study + '.db')}?mode=ro", uri=True, timeout=5) as db:
            return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet, or its tables not yet
        return 0
