"""Studies on Ray (``--executor ray``): a local Ray instance (``num_cpus=2``, as on a
cluster of one machine) gives the local pool's CSV byte for byte, resumes the same way,
and the real command runs."""

import os
import subprocess

import pytest
import ray

from cadqn_sb3.studies.runner import run_study
from doubles import TESTS, study_command
from factories import LOADER, RUNS, TINY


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
