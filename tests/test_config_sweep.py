"""The configuration study: its seeded generator over what ``cadqn mission`` accepts, its
refusal rows and its summary; a small run of the real command (slow)."""

import csv
import subprocess
import sys

import pytest

from cadqn_sb3.runtime.config import MissionConfig
from cadqn_sb3.studies.config_sweep import VARIANTS, ConfigSweep, random_config

STUDY = ConfigSweep()


def test_a_configuration_is_the_same_every_time_and_differs_from_the_next():
    assert random_config(7) == random_config(7)
    assert random_config(7) != random_config(8)


@pytest.mark.parametrize("index", range(40))
def test_every_draw_lies_in_the_ranges_the_study_states(index):
    c = random_config(index)
    assert all(60 <= side <= 325 for side in c["area"])
    assert 2 <= c["n_robots"] <= 20 and 1 <= c["n_targets"] <= 30 and c["mrt_need"] in (2, 3)
    assert 10 <= c["swarm_radius"] <= 25 and 5 <= c["grid_size"] <= 9
    assert c["search"] in ("coverage", "spread") and c["decision_period"] in (0.5, 1.0)
    assert 120 < c["time_limit"]


def test_a_draw_the_runtime_refuses_is_a_row_that_says_why():
    refused = next(i for i in range(100) if random_config(i)["mrt_need"] > random_config(i)["n_robots"])
    row = STUDY.run({"config": refused, "variant": "cadqn-on"}, 0, None)
    assert row["success"] is None and "mrt_need must be <= n_robots" in row["refused"]
    accepted = next(i for i in range(100) if random_config(i)["mrt_need"] <= random_config(i)["n_robots"])
    ran = STUDY.run({"config": accepted, "variant": "coalition-on"}, 0, None)
    assert list(row) == list(ran)  # the study's table has one set of columns
    with pytest.raises(ValueError):
        MissionConfig(**random_config(refused))


def rows_of(entries: list[tuple[int, str, str, float | None]]) -> list[dict[str, str]]:
    """Table rows as the runner stores them (text), from (config, variant, success, time)."""
    return [
        {
            "config": str(i),
            "variant": v,
            "refused": "no" if ok == "refused" else "",
            "success": ok,
            "completion_time_s": str(t),
            "close_pairs": "1",
            "search": "spread" if i == 1 else "coverage",
        }
        for i, v, ok, t in entries
    ]


def test_the_summary_counts_refusals_completion_and_ratios_to_the_coalition():
    entries = [(0, v, "True", t) for v, t in zip(VARIANTS, (30.0, 40.0, 10.0, 10.0), strict=True)]
    entries += [(1, v, "False" if v.startswith("cadqn") else "True", 20.0) for v in VARIANTS]
    entries += [(2, v, "refused", None) for v in VARIANTS]
    summary = {r["variant"]: r for r in STUDY.summarise(STUDY.settings(), rows_of(entries))}
    assert summary["cadqn-on"]["configs"] == 3 and summary["cadqn-on"]["refused"] == 1
    assert summary["cadqn-on"]["completed_pct"] == 50.0 and summary["coalition-on"]["completed_pct"] == 100.0
    assert summary["cadqn-on"]["completed_pct_coverage"] == 100.0 and summary["cadqn-on"]["completed_pct_spread"] == 0.0
    assert summary["cadqn-on"]["time_ratio_median"] == 3.0 and summary["cadqn-off"]["ratio_above_3x"] == 1


@pytest.mark.slow
def test_the_command_runs_a_few_configurations_and_writes_its_table(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "cadqn_sb3", "study", "config_sweep", "--configs", "2", "--workers", "1", "--no-progress",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    with open(tmp_path / "config_sweep_summary.csv") as f:
        summary = list(csv.DictReader(f))
    assert [r["variant"] for r in summary] == list(VARIANTS)
    assert all(r["configs"] == "2" for r in summary) and (tmp_path / "config_sweep.png").is_file()


@pytest.mark.slow
def test_the_largest_swarm_the_default_grid_accepts_completes():
    """25 CA-DQN robots, a node each of the default 5 x 5 grid (26 are refused), complete
    the default mission."""
    from cadqn_sb3.planners import make_planner
    from cadqn_sb3.runtime.mission import run_mission
    from cadqn_sb3.runtime.policies import load_policy_pair

    with pytest.raises(ValueError, match="need a node each"):
        MissionConfig(n_robots=26)
    result = run_mission(MissionConfig(n_robots=25), make_planner("cadqn", load_policy_pair()), seed=0)
    assert result.success and result.collisions == 0
