"""Study tables that cannot be corrupted: one writer per folder, rows checked on resume
(intact rows kept, damaged or repeated ones dropped by row number and run again, the
rest refused in one line), and workers that end quietly with their parent."""

import csv
import io
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from cadqn_sb3.studies.runner import lock_folder
from doubles import study_command
from factories import RUNS, run_tiny, tiny_study_argv


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    return run_tiny(tmp_path_factory.mktemp("ref")).table.read_bytes()


def resume_from(tmp_path: Path, text: str) -> tuple[object, list[str], bytes]:
    """Resume a study whose table holds ``text``: its output, its notices, the table."""
    (tmp_path / "time_vs_robots.csv").write_text(text)
    notices: list[str] = []
    out = run_tiny(tmp_path, notice=notices.append)
    return out, notices, out.table.read_bytes()


def csv_line(fields: list[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(fields)
    return buf.getvalue()


def lines_of(reference: bytes) -> list[str]:
    return reference.decode().splitlines(keepends=True)


def test_a_second_study_into_the_same_folder_is_refused_at_once(tmp_path):
    lock = lock_folder(tmp_path)
    try:
        start = time.monotonic()
        with pytest.raises(ValueError, match=r"^--out: another cadqn study is writing into"):
            run_tiny(tmp_path)
        assert time.monotonic() - start < 5
        assert list(tmp_path.iterdir()) == []
    finally:
        os.close(lock)
    assert run_tiny(tmp_path).ran == 2 * RUNS  # the lock is released with its holder


def test_the_real_command_refuses_a_concurrent_study_in_one_line(tmp_path):
    lock = lock_folder(tmp_path)
    try:
        out = subprocess.run(
            study_command("time_vs_robots", "--runs", "1", "--out", str(tmp_path), "--no-progress"),
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        os.close(lock)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "another cadqn study is writing into" in out.stderr


def test_duplicated_rows_are_counted_once(tmp_path, reference):
    lines = lines_of(reference)
    out, notices, table = resume_from(tmp_path, "".join(lines[:3] + lines[1:3] + lines[3:4]))
    assert table == reference and (out.resumed, out.ran) == (3, 2 * RUNS - 3)
    assert len(notices) == 1 and "dropped 2 damaged or repeated row(s)" in notices[0]
    assert "row 4: repeats n_robots=3 run 0 of row 2" in notices[0] and "time_vs_robots.csv" in notices[0]


def test_a_row_cut_mid_file_is_dropped_and_run_again(tmp_path, reference):
    lines = lines_of(reference)
    out, notices, table = resume_from(tmp_path, "".join(lines[:2] + [lines[2][:30] + "\n"] + lines[3:5]))
    assert table == reference and (out.resumed, out.ran) == (3, 2 * RUNS - 3)
    assert len(notices) == 1 and "row 3: has " in notices[0] and "cut short or run together" in notices[0]


def test_two_rows_run_together_are_both_dropped(tmp_path, reference):
    lines = lines_of(reference)
    glued = lines[1].rstrip("\n") + lines[2]  # a writer that lost its newline, then another row
    out, notices, table = resume_from(tmp_path, "".join(lines[:1] + [glued] + lines[3:4]))
    assert table == reference and out.resumed == 1
    assert "row 2: has " in notices[0]


def test_rows_that_disagree_are_both_dropped(tmp_path, reference):
    lines = lines_of(reference)
    other = lines[1].replace(",True,", ",False,", 1) if ",True," in lines[1] else lines[1].replace(",False,", ",True,", 1)
    assert other != lines[1]
    out, notices, table = resume_from(tmp_path, "".join(lines[:3] + [other]))
    assert table == reference and out.resumed == 1
    assert "row 2: n_robots=3 run 0 differs from row 4" in notices[0]


def test_a_key_value_that_does_not_parse_drops_its_row(tmp_path, reference):
    lines = lines_of(reference)
    fields = next(csv.reader([lines[2]]))
    fields[2] = "one"
    bad = csv_line(fields)
    out, notices, table = resume_from(tmp_path, "".join(lines[:2] + [bad]))
    assert table == reference and out.resumed == 1
    assert "row 3: run 'one' is not an integer" in notices[0]


@pytest.mark.parametrize("header", ["garbage\n", "setting,study,run,seed,config_hash\n", "\xff\xfe\n"])
def test_a_corrupt_header_is_refused_in_one_line_naming_file_and_row(tmp_path, reference, header):
    table = tmp_path / "time_vs_robots.csv"
    table.write_bytes(header.encode("latin-1") + b"".join(line.encode() for line in lines_of(reference)[1:]))
    with pytest.raises(ValueError, match=r"^--out: \S+time_vs_robots.csv row 1: not a study table header") as err:
        run_tiny(tmp_path)
    assert "\n" not in str(err.value)


def test_a_folder_where_the_table_goes_is_refused(tmp_path):
    (tmp_path / "time_vs_robots.csv").mkdir()
    with pytest.raises(ValueError, match=r"time_vs_robots.csv is not a regular file"):
        run_tiny(tmp_path)


def test_a_result_value_that_cannot_be_read_is_refused_naming_its_row(tmp_path, reference):
    lines = lines_of(reference)
    header = next(csv.reader([lines[0]]))
    fields = next(csv.reader([lines[3]]))
    fields[header.index("simulated_time_s")] = "soon"
    bad = csv_line(fields)
    (tmp_path / "time_vs_robots.csv").write_text("".join(lines[:3] + [bad] + lines[4:]))
    with pytest.raises(ValueError, match=r"row 4 \(n_robots=3 run 2\) holds a value that cannot be read"):
        run_tiny(tmp_path)


@pytest.mark.slow
def test_workers_end_quietly_when_the_parent_is_killed(tmp_path):
    args = [*tiny_study_argv(6, (3, 4)), "--out", str(tmp_path)]
    proc = subprocess.Popen(study_command(*args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    table = tmp_path / "time_vs_robots.csv"
    deadline = time.monotonic() + 60
    while (
        time.monotonic() < deadline
        and proc.poll() is None
        and not (table.exists() and len(table.read_bytes().splitlines()) >= 2)
    ):
        time.sleep(0.02)
    assert proc.poll() is None, "the study ended before it could be killed"
    proc.send_signal(signal.SIGKILL)  # the parent only: its workers are left behind
    # stderr reaches EOF only when every worker has exited: none may linger or print a traceback
    err = proc.communicate(timeout=30)[1]
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


KILL_ARGS = tiny_study_argv(4, (3, 4, 5))


def _default_sigint() -> None:
    """In the study's process: Ctrl-C's default action, whatever the test runner's is (a
    shell that starts the suite in the background, ``make test &``, ignores SIGINT, the
    study inherits that, and Python then never installs its handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> bytes:
    out = tmp_path_factory.mktemp("whole")
    done = subprocess.run(study_command(*KILL_ARGS, "--out", str(out)), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return (out / "time_vs_robots.csv").read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("sig, group", [(signal.SIGINT, True), (signal.SIGTERM, False)], ids=["ctrl-c", "sigterm"])
def test_a_study_stopped_by_a_signal_resumes_to_the_same_csv(tmp_path, whole, sig, group):
    table = tmp_path / "time_vs_robots.csv"
    proc = subprocess.Popen(
        study_command(*KILL_ARGS, "--out", str(tmp_path)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_sigint,
    )
    deadline = time.monotonic() + 60
    while (
        time.monotonic() < deadline
        and proc.poll() is None
        and not (table.exists() and len(table.read_bytes().splitlines()) >= 4)
    ):
        time.sleep(0.02)
    assert proc.poll() is None, "the study ended before the signal"
    (os.killpg if group else os.kill)(proc.pid, sig)
    err = proc.communicate(timeout=60)[1]  # EOF: the study and all its workers are gone
    assert proc.returncode != 0 and "Traceback" not in err, err
    kept = len(table.read_bytes().splitlines()) - 1
    assert 3 <= kept < 12, "the signal came too late to interrupt the study"
    resumed = subprocess.run(study_command(*KILL_ARGS, "--out", str(tmp_path)), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0 and "found done" in resumed.stdout, resumed.stderr
    assert table.read_bytes() == whole
