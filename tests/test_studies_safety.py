"""Study tables that cannot be corrupted: one writer per folder (a ``filelock``), rows in
a transactional store whose edited rows are found by their checksum, reported by setting
and run and run again, files in the store's place refused in one line, and workers that
end quietly with their parent."""

import json
import os
import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import pytest

from cadqn_sb3.studies.runner import LOCK_NAME, lock_folder
from doubles import stored_rows, study_command
from factories import RUNS, run_tiny, tiny_study_argv


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    return run_tiny(tmp_path_factory.mktemp("ref")).table.read_bytes()


def edit_stored(folder: Path, change) -> None:
    """Apply ``change(row) -> row`` to the stored text of n_robots=3 run 1, keeping its
    stored checksum (an edit by hand, e.g. with the sqlite3 shell)."""
    with sqlite3.connect(folder / "time_vs_robots.db") as db:
        (text,) = db.execute("SELECT row FROM runs WHERE setting = 'n_robots=3' AND run = 1").fetchone()
        db.execute("UPDATE runs SET row = ? WHERE setting = 'n_robots=3' AND run = 1", (change(text),))


def test_a_second_study_into_the_same_folder_is_refused_at_once(tmp_path):
    lock = lock_folder(tmp_path)
    try:
        start = time.monotonic()
        with pytest.raises(ValueError, match=r"^--out: another cadqn study is writing into"):
            run_tiny(tmp_path)
        assert time.monotonic() - start < 5
        assert [p.name for p in tmp_path.iterdir()] == [LOCK_NAME]  # nothing else was written
    finally:
        lock.release()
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
        lock.release()
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "another cadqn study is writing into" in out.stderr


@pytest.mark.parametrize(
    "change",
    [
        lambda t: t.replace('"success":true', '"success":"yes"').replace('"success":false', '"success":"yes"'),
        lambda t: json.dumps({**json.loads(t), "simulated_time_s": 1.0}, separators=(",", ":")),
        lambda t: json.dumps({**json.loads(t), "collisions": "none"}, separators=(",", ":")),
        lambda t: t[:-10],
    ],
    ids=["success-to-yes", "time-edited", "text-in-a-number-column", "cut-short"],
)
def test_an_edited_stored_row_is_reported_by_name_and_run_again(tmp_path, reference, change):
    run_tiny(tmp_path)
    edit_stored(tmp_path, change)
    notices: list[str] = []
    again = run_tiny(tmp_path, notice=notices.append)
    assert (again.resumed, again.ran) == (2 * RUNS - 1, 1)
    assert again.table.read_bytes() == reference  # the edit is gone, the run's true row is back
    assert len(notices) == 1 and "time_vs_robots.db: 1 row(s) changed after they were stored" in notices[0]
    assert notices[0].endswith("to be run again: n_robots=3 run 1")


def test_a_row_moved_to_another_key_is_found(tmp_path, reference):
    run_tiny(tmp_path)
    with sqlite3.connect(tmp_path / "time_vs_robots.db") as db:  # run 2's row, text and checksum, under run 1
        db.execute("DELETE FROM runs WHERE setting = 'n_robots=3' AND run = 1")
        db.execute("INSERT INTO runs SELECT setting, 1, row, sha256 FROM runs WHERE setting = 'n_robots=3' AND run = 2")
    notices: list[str] = []
    assert run_tiny(tmp_path, notice=notices.append).table.read_bytes() == reference
    assert notices[0].endswith("n_robots=3 run 1")


def test_the_csv_is_an_export_an_edit_to_it_is_not_kept(tmp_path, reference):
    out = run_tiny(tmp_path)
    out.table.write_text(out.table.read_text().replace("n_robots=3", "n_robots=9"))
    assert run_tiny(tmp_path).table.read_bytes() == reference


def test_a_table_without_its_store_is_refused_in_one_line(tmp_path, reference):
    (tmp_path / "time_vs_robots.csv").write_bytes(reference)
    with pytest.raises(ValueError, match=r"^--out: \S+time_vs_robots.csv exists without its study store time_vs_robots.db"):
        run_tiny(tmp_path)


@pytest.mark.parametrize("content", [b"garbage that is no database" * 10, b"\xff\xfe"], ids=["text", "binary"])
def test_a_file_that_is_not_a_store_is_refused_in_one_line_naming_it(tmp_path, content):
    (tmp_path / "time_vs_robots.db").write_bytes(content)
    with pytest.raises(ValueError, match=r"^--out: \S+time_vs_robots.db is not a usable study store") as err:
        run_tiny(tmp_path)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "edit, refusal",
    [
        ("DROP TABLE runs", r"time_vs_robots.db is not a usable study store \(no such table: runs\)"),
        ("UPDATE meta SET value = 'mrt_share' WHERE key = 'study'", r"holds study 'mrt_share', not 'time_vs_robots'"),
    ],
    ids=["table dropped", "another study"],
)
def test_a_store_edited_out_of_shape_is_refused_in_one_line(tmp_path, edit, refusal):
    run_tiny(tmp_path)
    with sqlite3.connect(tmp_path / "time_vs_robots.db") as db:
        db.execute(edit)
    with pytest.raises(ValueError, match=refusal):
        run_tiny(tmp_path)


def test_a_folder_where_the_store_goes_is_refused(tmp_path):
    (tmp_path / "time_vs_robots.db").mkdir()
    with pytest.raises(ValueError, match=r"time_vs_robots.db is not a regular file"):
        run_tiny(tmp_path)


@pytest.mark.slow
def test_workers_end_quietly_when_the_parent_is_killed(tmp_path):
    args = [*tiny_study_argv(6, (3, 4)), "--out", str(tmp_path)]
    proc = subprocess.Popen(study_command(*args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and stored_rows(tmp_path) < 1:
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
    while time.monotonic() < deadline and proc.poll() is None and stored_rows(tmp_path) < 3:
        time.sleep(0.02)
    assert proc.poll() is None, "the study ended before the signal"
    (os.killpg if group else os.kill)(proc.pid, sig)
    err = proc.communicate(timeout=60)[1]  # EOF: the study and all its workers are gone
    assert proc.returncode != 0 and "Traceback" not in err, err
    kept = stored_rows(tmp_path)
    assert 3 <= kept < 12, "the signal came too late to interrupt the study"
    resumed = subprocess.run(study_command(*KILL_ARGS, "--out", str(tmp_path)), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0 and "found done" in resumed.stdout, resumed.stderr
    assert table.read_bytes() == whole
