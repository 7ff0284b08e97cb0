"""Studies on Ray (``--executor ray``, Ray's drop-in pool): a local Ray instance
(``num_cpus=2``, as on a cluster of one machine) gives the local pool's CSV byte for byte,
resumes the same way, and the real command runs; a bad address fails fast in one line, and
the workers end with a killed driver."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import ray

from cadqn_sb3.studies.runner import run_study
from doubles import TESTS, study_command
from factories import LOADER, RUNS, TINY

#: One xdist worker runs every test of this file (``--dist loadgroup``, as ``make test``
#: and ``make test-slow`` run): ``ray.init`` without an address joins a local Ray that
#: another test started, and one test here SIGKILLs its study's driver and Ray.
pytestmark = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module", autouse=True)
def tests_importable_by_ray_workers():
    """Ray's workers import the tests' doubles by name: put the tests folder on the path
    they inherit (a real study's loader lives in cadqn_sb3, which they import anyway)."""
    before = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(TESTS), before) if p)
    yield
    if before is None:
        del os.environ["PYTHONPATH"]
    else:
        os.environ["PYTHONPATH"] = before


def run(out, **kw):
    kw.setdefault("workers", 2)
    return run_study(TINY, RUNS, 7, out, loader=LOADER, progress=False, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    return run(tmp_path_factory.mktemp("pool")).table.read_bytes()


@pytest.mark.slow
def test_ray_gives_the_local_pools_csv(tmp_path, reference):
    out = run(tmp_path, executor="ray")
    assert out.ran == 2 * RUNS and out.table.read_bytes() == reference
    assert not ray.is_initialized()  # shut down after the study


@pytest.mark.slow
def test_an_interrupted_ray_study_resumes_to_the_same_csv(tmp_path, reference):
    def stop_after_two(written: int) -> None:
        if written == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, executor="ray", on_row=stop_after_two)
    assert not ray.is_initialized()
    again = run(tmp_path, executor="ray")
    assert (again.resumed, again.ran) == (2, 2 * RUNS - 2)
    assert again.table.read_bytes() == reference


def test_the_real_command_runs_on_ray_and_refuses_a_bad_address(tmp_path):
    ok = subprocess.run(
        study_command(
            "mrt_share",
            "--runs",
            "1",
            "--executor",
            "ray",
            "--workers",
            "2",
            "--no-progress",
            "--time-limit",
            "20",
            "--out",
            str(tmp_path / "s"),
        ),
        capture_output=True,
        text=True,
        timeout=300,
        env=os.environ.copy(),
    )
    assert ok.returncode == 0, ok.stderr[-2000:]
    assert (tmp_path / "s" / "mrt_share.csv").read_text().count("\n") == 1 + 6
    bad = subprocess.run(
        study_command("mrt_share", "--runs", "1", "--address", "auto", "--out", str(tmp_path / "t")),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stderr.strip() == "cadqn study: error: --address: only with --executor ray"


def test_a_cluster_address_where_nothing_listens_fails_fast_in_one_line(tmp_path):
    start = time.monotonic()
    bad = subprocess.run(
        study_command(
            "mrt_share", "--runs", "1", "--executor", "ray", "--address", "127.0.0.1:1", "--out", str(tmp_path / "t")
        ),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert time.monotonic() - start < 30
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert "--address: no Ray cluster answers at '127.0.0.1:1'" in bad.stderr
    assert not (tmp_path / "t").exists()  # refused before any file is written


def test_an_address_where_something_else_listens_fails_within_the_timeout(tmp_path):
    import socket

    from cadqn_sb3.studies.ray_pool import check_reachable

    with socket.create_server(("127.0.0.1", 0)) as server:  # accepts, says nothing
        start = time.monotonic()
        with pytest.raises(ValueError, match="accepts connections but does not speak gRPC"):
            check_reachable(f"127.0.0.1:{server.getsockname()[1]}", timeout=2.0)
        assert time.monotonic() - start < 10


def session_processes(sid: int) -> list[str]:
    """Command lines of the processes in session ``sid`` (Linux ``/proc``), but its leader."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit() and int(entry) != sid:
            try:
                if os.getsid(int(entry)) == sid:
                    found.append(Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode().strip())
            except OSError:  # gone meanwhile
                pass
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_ray_workers_end_with_a_driver_killed_by_sigkill(tmp_path):
    """The pool's actors, the raylet and the GCS of a local Ray end within seconds; Ray's
    two per-node agents first try to report the raylet's death and end within 150 s."""
    args = [
        "mrt_share",
        "--runs",
        "8",
        "--time-limit",
        "200",
        "--executor",
        "ray",
        "--workers",
        "2",
        "--no-progress",
        "--out",
        str(tmp_path),
    ]
    proc = subprocess.Popen(study_command(*args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any("PoolActor" in c for c in session_processes(proc.pid)):
        time.sleep(0.5)
    assert any("PoolActor" in c for c in session_processes(proc.pid)), "the study's Ray workers never started"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(20)
    left = session_processes(proc.pid)
    assert all(c.startswith(("ray::DashboardAgent", "ray::RuntimeEnvAgent")) for c in left), left
    deadline = time.monotonic() + 150
    while time.monotonic() < deadline and session_processes(proc.pid):
        time.sleep(2)
    assert session_processes(proc.pid) == []
