"""The study runner in-process: seeds, the table, resume after an interruption, the same
CSV with any number of workers, and refusing to mix other settings."""

from dataclasses import replace

import pytest

from cadqn_sb3.studies.runner import plan, run_study
from cadqn_sb3.studies.study import run_seed
from doubles import stored_rows
from factories import LOADER, RUNS, TINY, run_tiny


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    """The uninterrupted table, made with two workers."""
    return run_tiny(tmp_path_factory.mktemp("ref"), workers=2).table.read_bytes()


def test_run_seeds_depend_on_the_study_seed_and_run_only():
    assert run_seed(7, 2) == run_seed(7, 2)
    assert len({run_seed(s, k) for s in range(3) for k in range(50)}) == 150
    tasks = plan(TINY, RUNS, 7)
    assert [(t.label, t.run) for t in tasks] == [(f"n_robots={n}", k) for n in (3, 4) for k in range(RUNS)]
    assert [t.seed for t in tasks[:RUNS]] == [t.seed for t in tasks[RUNS:]]  # same worlds for every setting


def test_the_table_has_one_sorted_row_per_mission_with_settings_and_results(reference):
    lines = reference.decode().splitlines()
    header = lines[0].split(",")
    for column in (
        "study",
        "setting",
        "run",
        "seed",
        "n_robots",
        "time_limit",
        "area",
        "success",
        "completion_time_s",
        "collisions",
        "safety_interventions",
        "total_distance_m",
        "messages",
        "neutralised_at_s",
    ):
        assert column in header
    assert len(lines) == 1 + 2 * RUNS
    assert [line.split(",")[2] for line in lines[1:]] == ["0", "1", "2"] * 2


def test_interrupted_then_resumed_gives_the_same_csv(tmp_path, reference):
    def stop_after_two(written: int) -> None:
        if written == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tiny(tmp_path, on_row=stop_after_two)
    assert stored_rows(tmp_path) == 2  # both rows kept, in the store
    again = run_tiny(tmp_path)
    assert (again.resumed, again.ran) == (2, 2 * RUNS - 2)
    assert again.table.read_bytes() == reference


def test_a_finished_study_runs_nothing_again(tmp_path, reference):
    run_tiny(tmp_path)
    again = run_tiny(tmp_path)
    assert (again.resumed, again.ran) == (2 * RUNS, 0)
    assert again.table.read_bytes() == reference


def test_resuming_with_another_seed_or_other_settings_is_an_error(tmp_path):
    run_tiny(tmp_path)
    with pytest.raises(ValueError, match="--seed"):
        run_study(TINY, RUNS, 8, tmp_path, workers=1, loader=LOADER, progress=False)
    other = replace(TINY, base=replace(TINY.base, time_limit=25.0))
    with pytest.raises(ValueError, match="other settings"):
        run_study(other, RUNS, 7, tmp_path, workers=1, loader=LOADER, progress=False)


def test_summary_has_mean_std_and_share_complete_per_setting(reference, tmp_path):
    out = run_tiny(tmp_path)
    lines = out.summary.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:2] == ["n_robots", "runs"]
    assert {"completed_pct", "time_mean_s", "time_std_s", "completion_mean_s", "messages_mean"} <= set(header)
    assert len(lines) == 3
    assert out.figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
