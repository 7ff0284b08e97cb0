"""The policy runner is numpy only: a fresh process loads an exported policy and acts
without importing torch or SB3, and it still works where torch, SB3, Gymnasium and
PettingZoo cannot be imported at all (a robot computer with numpy only)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cadqn_sb3.export import export_checkpoint
from cadqn_sb3.portable import load
from factories import make_checkpoint

STATE = [1, -1, 1, -1, 1, 0, 0, 0, 0, 0, 0, 0]
MASK = [False, False, True, True, True]
HEAVY = ("torch", "stable_baselines3", "gymnasium", "pettingzoo")

# Make the heavy packages unimportable, as if they were not installed.
BLOCK = f"""
import importlib.abc, sys
class Absent(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {HEAVY!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}")
sys.meta_path.insert(0, Absent())
"""

ACT = f"""
import json, sys
import numpy as np
from cadqn_sb3 import portable
policy = portable.load(sys.argv[1])
action = policy.act(np.array({STATE}, np.float32), np.array({MASK}))
print(json.dumps({{"action": action, "imported": sorted(m for m in {HEAVY!r} if m in sys.modules)}}))
"""


@pytest.fixture(scope="module")
def policy_path(tmp_path_factory):
    folder = tmp_path_factory.mktemp("isolated")
    return export_checkpoint(make_checkpoint(folder / "model.zip", seed=5), folder / "policy").policy


def run_fresh(code: str, path) -> dict:
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def expected_action(path) -> int:
    return load(path).act(np.array(STATE, np.float32), np.array(MASK))


def test_a_fresh_process_acts_without_importing_torch_or_sb3(policy_path):
    out = run_fresh(ACT, policy_path)
    assert out["action"] == expected_action(policy_path)
    assert not {"torch", "stable_baselines3"} & set(out["imported"])


def test_the_runner_works_where_only_numpy_is_installed(policy_path):
    out = run_fresh(BLOCK + ACT, policy_path)
    assert out == {"action": expected_action(policy_path), "imported": []}


def test_the_blocker_really_blocks():
    code = BLOCK + "import gymnasium"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode != 0 and "No module named 'gymnasium'" in done.stderr
