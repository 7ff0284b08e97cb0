"""``cadqn mission`` end to end: real commands in fresh processes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cadqn_sb3.portable import PRETRAINED_DIR

TESTS = Path(__file__).resolve().parent
#: Runs the real CLI in a fresh process with the test double in place of the shipped
#: policies (they are trained and exported elsewhere).
WITH_DOUBLE = """
import sys
sys.path.insert(0, {tests!r})
from doubles import greedy_pair
import cadqn_sb3.cli.mission as mission_cli
mission_cli.load_policy_pair = lambda conflict, free: greedy_pair()
from cadqn_sb3 import cli
sys.exit(cli.main(sys.argv[1:]))
"""
QUICK = ["--robots", "3", "--targets", "4", "--area", "50", "50", "--time-limit", "60"]


def cadqn(*args: str, double: bool = True) -> subprocess.CompletedProcess:
    cmd = (
        [sys.executable, "-c", WITH_DOUBLE.format(tests=str(TESTS)), "mission", *args]
        if double
        else [sys.executable, "-m", "cadqn_sb3.cli", "mission", *args]
    )
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_help_explains_every_option_with_unit_and_default():
    out = cadqn("--help", double=False)
    assert out.returncode == 0
    text = " ".join(out.stdout.split())
    for phrase in (
        "robots in the swarm (default: 6)",
        "global (target) sensor radius, m (default: 20)",
        "mission time limit, s (default: 300)",
        "ROBOT@T",
        "--miss-prob",
        "paper|extended|PATH",
        "default: extended",
    ):
        assert phrase in text


def test_a_mission_prints_its_summary_and_writes_json_and_png(tmp_path):
    out = cadqn(
        *QUICK,
        "--seed",
        "2",
        "--fail",
        "1@30",
        "--noise",
        "2",
        "--miss-prob",
        "0.2",
        "--json",
        str(tmp_path / "m.json"),
        "--png",
        str(tmp_path / "m.png"),
    )
    assert out.returncode == 0, out.stderr
    assert "success: True" in out.stdout and "collisions (pairs closer than 2 m, safety layer on): 0" in out.stdout
    summary = json.loads((tmp_path / "m.json").read_text())
    assert summary["success"] and summary["messages"] == 0 and summary["config"]["n_robots"] == 3
    assert summary["config"]["fail"] == [[1, 30.0]] and summary["config"]["miss_prob"] == 0.2
    assert (tmp_path / "m.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "m.png"]  # no temporary left


def test_gif_animation(tmp_path):
    out = cadqn(*QUICK, "--time-limit", "10", "--gif", str(tmp_path / "m.gif"), "--frames", "5")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "m.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robots", "0"], "--robots must be an integer >= 1, got 0"),
        (["--targets", "-1"], "--targets must be an integer >= 1"),
        (["--mrt-need", "1"], "--mrt-need must be an integer >= 2"),
        (["--r-global", "nan"], "--r-global must be a finite number > 0, got nan"),
        (["--r-local", "0"], "--r-local must be a finite number > 0"),
        (["--area", "90", "-5"], "--area must be two finite lengths > 0 m"),
        (["--layout", "clustered", "--cluster-radius", "60"], "--cluster-radius must be below half"),
        (["--fail", "7@3"], "--fail: robot must be an index 0..5, got 7"),
        (["--fail", "two@3"], "expected ROBOT@T"),
        (["--robots", "many"], "invalid int value"),
        (["--conflict-policy", "no/such/file.json"], "--conflict-policy: expected paper, extended or an existing policy path"),
        (["--safety", "maybe"], "--safety: expected on or off, got 'maybe'"),
        (["--handover", "yes"], "--handover: expected on or off, got 'yes'"),
        (["--comm-range", "-3"], "--comm-range must be a finite number > 0"),
        (["--comm-range", "inf"], "--comm-range must be a finite number > 0"),
        (["--comm-loss", "1"], "--comm-loss must be a finite number >= 0 and < 1"),
        (["--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
    ],
)
def test_bad_values_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, args, message):
    """In process (each ``cadqn`` start imports every subcommand, torch included)."""
    assert main_exit_code(*args, "--json", str(tmp_path / "m.json"), "--png", str(tmp_path / "m.png")) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.strip().splitlines()) == 1 and message in out.err
    assert list(tmp_path.iterdir()) == []


def test_bad_values_from_a_real_command():
    out = cadqn("--robots", "0", double=False)
    assert out.returncode == 2 and out.stderr == "cadqn mission: error: --robots must be an integer >= 1, got 0\n"


def test_a_missing_output_folder_is_refused_before_the_mission(tmp_path, capsys):
    assert main_exit_code("--png", str(tmp_path / "no" / "m.png")) == 2
    err = capsys.readouterr().err
    assert "--png: folder" in err and "does not exist" in err


@pytest.mark.parametrize("bad", ["folder", "under_a_file", "missing_folder"])
def test_an_unusable_trace_path_is_refused_before_the_mission(tmp_path, capsys, bad):
    (tmp_path / "f").write_text("x")
    path = {"folder": tmp_path, "under_a_file": tmp_path / "f" / "t.npz", "missing_folder": tmp_path / "no" / "t.npz"}[bad]
    assert main_exit_code("--trace", str(path), "--json", str(tmp_path / "m.json")) == 2
    err = capsys.readouterr().err
    assert err.startswith("cadqn mission: error: --trace") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.json").exists()


def test_safety_off_with_a_trace_anyone_can_recheck(tmp_path):
    """The real command with the layer off writes a trace whose containment and close
    pairs, recomputed from the file alone, are the ones the summary reports."""
    from cadqn_sb3.runtime.trace import containment, load_trace

    out = cadqn(
        *QUICK, "--time-limit", "30", "--safety", "off", "--trace", str(tmp_path / "t.npz"), "--json", str(tmp_path / "m.json")
    )
    assert out.returncode == 0, out.stderr
    assert "safety layer off" in out.stdout
    trace, summary = load_trace(tmp_path / "t.npz"), json.loads((tmp_path / "m.json").read_text())
    n_steps = round(summary["simulated_time_s"] / 0.1)
    assert trace.robots.shape == (n_steps + 1, 3, 2) and trace.headings.shape == trace.alive.shape == (n_steps + 1, 3)
    assert trace.hale.shape == (n_steps + 1, 2) and trace.area.tolist() == [50.0, 50.0] and float(trace.swarm_radius) == 15.0
    np.testing.assert_allclose(np.diff(trace.t), 0.1, atol=1e-9)
    check = containment(trace, 2.0)
    assert check["close_pairs"] == summary["collisions"] and summary["safety_interventions"] == 0
    assert check["box_violations"] == summary["box_violations"]
    assert summary["handover"] is True and "handover holds:" in out.stdout
    assert summary["handover_holds"] == round(summary["handover_hold_share"] * n_steps * 3)


def test_handover_off_is_reported_and_counts_no_holds(tmp_path):
    out = cadqn(*QUICK, "--time-limit", "10", "--handover", "off", "--json", str(tmp_path / "m.json"))
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "m.json").read_text())
    assert summary["handover"] is False and summary["handover_holds"] == 0 and "handover holds" not in out.stdout


def main_exit_code(*args: str) -> int:
    from cadqn_sb3 import cli

    try:
        return cli.main(["mission", *args])
    except SystemExit as stop:  # argparse's own errors
        return int(stop.code)


def test_a_policy_file_for_the_wrong_game_is_refused(tmp_path):
    free = PRETRAINED_DIR / "conflict_free" / "policy.safetensors"
    out = cadqn("--conflict-policy", str(free), double=False)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "--conflict-policy must be a 'conflict' policy" in out.stderr


def test_the_shipped_policies_run_a_mission(tmp_path):
    out = cadqn(*QUICK, "--json", str(tmp_path / "m.json"), double=False)
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "m.json").read_text())["collisions"] == 0
