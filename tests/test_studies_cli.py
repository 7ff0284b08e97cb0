"""``cadqn study`` end to end: real commands in fresh processes, with the tests' greedy
double in place of the shipped policies (they are trained and exported elsewhere)."""

import csv
import os
import signal
import subprocess
import time

import pytest

from doubles import cadqn_study, stored_rows, study_command
from factories import tiny_study_argv

SMALL = ["--robots", "3", "4", "--targets", "3", "--area", "40", "40", "--time-limit", "20", "--no-progress"]


def test_help_explains_every_option_with_unit_and_default():
    out = cadqn_study("--help", double=False)
    assert out.returncode == 0
    text = " ".join(out.stdout.split())
    for phrase in (
        "runs per setting (default: the paper's count",
        "mission time limit, s",
        "search area width and height, m",
        f"worker processes (default: {os.cpu_count()}",
        "(default: 0)",
        "(default: out/studies)",
        "time_vs_robots",
        "cadqn_vs_coalition",
        "conflict_collisions",
        "99.43 %",
        "a batch of 500",
    ):
        assert phrase in text, phrase


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["time_vs_robots", "--runs", "0"], "--runs: expected an integer in 1..10000, got 0"),
        (["time_vs_robots", "--workers", "0"], "--workers: expected an integer in 1..64, got 0"),
        (["time_vs_robots", "--time-limit", "-5"], "--time-limit must be a finite number > 0, got -5.0"),
        (["mrt_share", "--robots", "3", "6"], "--robots: mrt_share runs one swarm size, got 2 values"),
        (["conflict_collisions", "--robots", "5"], "--robots: the conflict board holds 2, 3 or 4 robots, got 5"),
        (["conflict_collisions", "--targets", "3"], "--targets: conflict_collisions plays conflict cases"),
        (
            ["time_vs_robots", "--conflict-policy", "nope"],
            "--conflict-policy: expected paper, extended or an existing policy path",
        ),
        (["no_such_study"], "invalid choice: 'no_such_study'"),
    ],
)
def test_bad_values_exit_2_with_one_line_naming_the_option(args, message, tmp_path):
    out = cadqn_study(*args, "--out", str(tmp_path))
    assert out.returncode == 2
    assert message in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_study_at_two_runs_writes_table_summary_and_figure(tmp_path):
    out = cadqn_study("time_vs_robots", "--runs", "2", *SMALL, "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "time_vs_robots: 4 runs now, 0 found done" in out.stdout
    rows = (tmp_path / "time_vs_robots.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[1].startswith("time_vs_robots,n_robots=3,0,")
    assert len((tmp_path / "time_vs_robots_summary.csv").read_text().splitlines()) == 3
    assert (tmp_path / "time_vs_robots.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".cadqn-study.lock",
        "time_vs_robots.csv",
        "time_vs_robots.db",
        "time_vs_robots.png",
        "time_vs_robots_summary.csv",
    ]


def test_the_conflict_study_scores_batches_of_cases(tmp_path):
    out = cadqn_study(
        "conflict_collisions",
        "--runs",
        "1",
        "--robots",
        "2",
        "--conflict-policy",
        "paper",
        "--no-progress",
        "--out",
        str(tmp_path),
    )
    assert out.returncode == 0, out.stderr
    summary = (tmp_path / "conflict_collisions_summary.csv").read_text().splitlines()
    assert summary[0].startswith("policy,n_robots,runs,cases,collision_free_pct")
    assert summary[1].startswith("paper,2,1,500,")


@pytest.mark.slow
def test_a_killed_study_resumes_to_the_same_csv(tmp_path):
    args = tiny_study_argv(4, (3, 4, 5))
    whole = cadqn_study(*args, "--out", str(tmp_path / "whole"))
    assert whole.returncode == 0, whole.stderr
    table, cut = tmp_path / "cut" / "time_vs_robots.csv", tmp_path / "cut"
    proc = subprocess.Popen(
        study_command(*args, "--out", str(tmp_path / "cut")),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if stored_rows(cut) >= 3:
                break
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the study and its workers, mid-study
        proc.wait()
    kept = stored_rows(cut)
    assert 3 <= kept < 12, "the kill came too late to interrupt the study"
    resumed = cadqn_study(*args, "--out", str(tmp_path / "cut"))
    assert resumed.returncode == 0, resumed.stderr
    assert "found done" in resumed.stdout
    assert table.read_bytes() == (tmp_path / "whole" / "time_vs_robots.csv").read_bytes()


def test_the_comparison_study_runs_both_planners_on_the_same_worlds(tmp_path):
    out = cadqn_study("cadqn_vs_coalition", "--runs", "2", *SMALL, "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader((tmp_path / "cadqn_vs_coalition.csv").open()))
    assert [r["setting"] for r in rows] == [
        f"n_robots={n},planner={p}" for n in (3, 4) for p in ("cadqn", "coalition") for _ in range(2)
    ]
    for r in rows:
        assert (int(r["messages"]) > 0) == (r["planner"] == "coalition")
    seeds = {(r["n_robots"], r["run"]): set() for r in rows}
    for r in rows:
        seeds[(r["n_robots"], r["run"])].add(r["seed"])
    assert all(len(s) == 1 for s in seeds.values())  # both planners, same mission seed
