"""``benchmarks/sign_disagreements.py`` counts the board pairs and agreeing signs the
planner itself counts (``state_agreement_signs``), and sorts every disagreeing pair into
exactly one class."""

import sys
from dataclasses import replace
from pathlib import Path

import pytest

from cadqn_sb3.planners import make_planner
from cadqn_sb3.runtime import run_mission
from cadqn_sb3.runtime.policies import load_policy_pair

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import sign_disagreements as bench


@pytest.mark.parametrize("robots, seed", [(3, 0), (6, 1)])
def test_pairs_and_agreeing_signs_match_the_planners_own_count(robots, seed):
    counts = bench.one(("cadqn", robots, seed))
    result = run_mission(replace(bench.BASE, n_robots=robots), make_planner("cadqn", load_policy_pair()), seed)
    assert counts["pairs"] == result.diagnostics["board_pairs"] > 0
    assert counts["agree"] / counts["pairs"] == pytest.approx(result.diagnostics["state_agreement_signs"], abs=1e-6)
    assert counts["agree"] < counts["pairs"]  # these missions have disagreements to sort
    assert sum(counts[c] for c in bench.CLASSES) == counts["pairs"] - counts["agree"]


def test_given_reads_the_target_an_allocation_gives_a_robot():
    waiting = {(4, 0): 1.0, (7, 2): 3.5}
    assert bench.given(waiting, 2) == 7
    assert bench.given(waiting, 1) == -1
