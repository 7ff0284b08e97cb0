"""The mission trace: recording, the .npz file (exact round trip, refusal of anything
else, never unpickling) and the containment figures re-checked from the trace alone."""

import os
import pickle
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cadqn_sb3.runtime.trace import (
    TRACE_KEYS,
    Trace,
    TraceRecorder,
    containment,
    load_trace,
    save_trace,
)

AREA = (100.0, 100.0)
RADIUS = 15.0


def random_walk_trace(seed: int = 0, samples: int = 50, robots: int = 4, targets: int = 3) -> Trace:
    """A mission-like trace: robots random-walking around a drifting HALE, targets
    losing a visit now and then, one robot lost halfway."""
    rng = np.random.default_rng(seed)
    initial = rng.integers(1, 4, targets)
    rec = TraceRecorder(AREA, RADIUS, rng.uniform(0, 100, (targets, 2)), initial)
    hale = np.array([30.0, 30.0])
    pos = hale + rng.uniform(-10, 10, (robots, 2))
    need, alive = initial.copy(), np.ones(robots, dtype=bool)
    for k in range(samples):
        rec.record(0.1 * k, pos, rng.uniform(-np.pi, np.pi, robots), alive, hale, need)
        hale = hale + 0.05
        pos = pos + rng.normal(0, 0.5, pos.shape)
        if k == samples // 2:
            alive[0] = False
        if k % 7 == 0 and need.any():
            need[np.flatnonzero(need)[0]] -= 1
    return rec.trace()


def trace_of(robots, hale=None, alive=None, area=AREA, radius=RADIUS) -> Trace:
    """A trace from robot positions ``(T, N, 2)`` alone (HALE at the area's centre)."""
    robots = np.asarray(robots, dtype=np.float64)
    n_samples, n = robots.shape[:2]
    hale = np.tile([50.0, 50.0], (n_samples, 1)) if hale is None else np.asarray(hale, dtype=np.float64)
    return Trace(
        t=0.1 * np.arange(n_samples),
        robots=robots,
        headings=np.zeros((n_samples, n)),
        alive=np.ones((n_samples, n), dtype=bool) if alive is None else np.asarray(alive, dtype=bool),
        hale=hale,
        area=np.asarray(area, dtype=np.float64),
        swarm_radius=radius,
        targets=np.zeros((0, 2)),
        need=np.zeros((n_samples, 0), dtype=np.int64),
        initial_need=np.zeros(0, dtype=np.int64),
    )


def fields(trace: Trace) -> dict:
    return {key: getattr(trace, key) for key in TRACE_KEYS}


def assert_same(a: Trace, b: Trace) -> None:
    for key in TRACE_KEYS:
        x, y = getattr(a, key), getattr(b, key)
        if key == "swarm_radius":
            assert type(y) is float and x == y
        else:
            assert x.dtype == y.dtype and x.shape == y.shape, key
            assert x.tobytes() == y.tobytes(), key  # bit for bit, NaNs included


# -- recording ---------------------------------------------------------------------


def test_recorder_stacks_the_samples_with_the_documented_shapes_and_dtypes():
    tr = random_walk_trace(samples=30, robots=5, targets=2)
    assert (tr.n_samples, tr.n_robots, tr.n_targets) == (30, 5, 2)
    assert tr.t.shape == (30,) and tr.t.dtype == np.float64 and tr.t[0] == 0.0
    assert tr.robots.shape == (30, 5, 2) and tr.robots.dtype == np.float64
    assert tr.headings.shape == (30, 5) and tr.alive.dtype == np.bool_
    assert tr.hale.shape == (30, 2) and tr.area.shape == (2,)
    assert tr.need.shape == (30, 2) and tr.need.dtype == np.int64
    assert tr.initial_need.dtype == np.int64 and isinstance(tr.swarm_radius, float)


def test_recorder_keeps_copies_so_the_caller_may_reuse_its_arrays():
    rec = TraceRecorder(AREA, RADIUS, [[1.0, 2.0]], [2])
    pos, alive, need = np.zeros((2, 2)), np.ones(2, dtype=bool), np.array([2])
    rec.record(0.0, pos, np.zeros(2), alive, np.zeros(2), need)
    pos += 5.0
    alive[1] = False
    need[0] = 0
    rec.record(0.1, pos, np.zeros(2), alive, np.zeros(2), need)
    tr = rec.trace()
    np.testing.assert_array_equal(tr.robots[:, 0], [[0, 0], [5, 5]])
    np.testing.assert_array_equal(tr.alive[:, 1], [True, False])
    np.testing.assert_array_equal(tr.need[:, 0], [2, 0])
    assert len(rec) == 2


def test_recorder_refuses_a_sample_of_the_wrong_shape_naming_it():
    rec = TraceRecorder(AREA, RADIUS, [[1.0, 2.0]], [1])
    rec.record(0.0, np.zeros((3, 2)), np.zeros(3), np.ones(3, bool), np.zeros(2), [1])
    with pytest.raises(ValueError, match=r"record robots: expected shape \(3, 2\)"):
        rec.record(0.1, np.zeros((4, 2)), np.zeros(4), np.ones(4, bool), np.zeros(2), [1])
    with pytest.raises(ValueError, match="record need"):
        rec.record(0.1, np.zeros((3, 2)), np.zeros(3), np.ones(3, bool), np.zeros(2), [1, 1])
    assert len(rec) == 1  # nothing half-recorded


def test_an_empty_recorder_has_no_trace():
    with pytest.raises(ValueError, match="no sample"):
        TraceRecorder(AREA, RADIUS, np.zeros((0, 2)), []).trace()


@pytest.mark.parametrize(
    ("key", "bad", "message"),
    [
        ("robots", np.zeros((50, 4, 3)), r"robots: expected shape \(T, N, 2\) with T=50"),
        ("headings", np.zeros((50, 5)), r"headings: expected shape \(T, N\)"),
        ("alive", np.ones((50, 4)), "alive: .*dtype bool, got dtype float64"),
        ("hale", np.zeros((49, 2)), r"hale: expected shape \(T, 2\)"),
        ("area", np.array([100.0, 100.0, 1.0]), r"area: expected shape \(2,\)"),
        ("need", np.zeros((50, 3)), "need: .*dtype int64, got dtype float64"),
        ("initial_need", np.ones(2, dtype=np.int64), r"initial_need: expected shape \(M,\) with .*M=3"),
        ("t", [0.0, 0.1], "t: .*got a list"),
        ("t", 0.1 * np.arange(50)[::-1], "t: expected finite, strictly increasing"),
        ("area", np.array([100.0, 0.0]), "area: expected a positive"),
        ("swarm_radius", -1.0, "swarm_radius: expected a finite radius >= 0"),
    ],
)
def test_a_trace_refuses_inconsistent_fields_naming_the_field(key, bad, message):
    values = fields(random_walk_trace(samples=50, robots=4, targets=3))
    values[key] = bad
    with pytest.raises(ValueError, match=message):
        Trace(**values)


# -- the file ----------------------------------------------------------------------

finite = st.floats(-1e6, 1e6, allow_nan=False)


@st.composite
def traces(draw) -> Trace:
    """Any valid trace, down to extreme positions and huge needs (finite: a trace file
    with a NaN or infinite position or heading is refused, see test_bad_input)."""
    n_samples, n, m = draw(st.integers(1, 12)), draw(st.integers(0, 4)), draw(st.integers(0, 3))
    steps = draw(hnp.arrays(np.float64, n_samples - 1, elements=st.floats(1e-3, 10.0)))
    ints = st.integers(0, 2**62)
    return Trace(
        t=np.concatenate([[0.0], np.cumsum(steps)]),
        robots=draw(hnp.arrays(np.float64, (n_samples, n, 2), elements=finite)),
        headings=draw(hnp.arrays(np.float64, (n_samples, n), elements=finite)),
        alive=draw(hnp.arrays(np.bool_, (n_samples, n))),
        hale=draw(hnp.arrays(np.float64, (n_samples, 2), elements=finite)),
        area=draw(hnp.arrays(np.float64, 2, elements=st.floats(1e-3, 1e6))),
        swarm_radius=draw(st.floats(0, 1e3)),
        targets=draw(hnp.arrays(np.float64, (m, 2), elements=finite)),
        need=draw(hnp.arrays(np.int64, (n_samples, m), elements=ints)),
        initial_need=draw(hnp.arrays(np.int64, m, elements=ints)),
    )


@settings(max_examples=40, deadline=None)
@given(traces())
def test_save_then_load_gives_back_every_array_bit_for_bit(trace):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "mission.npz"
        assert save_trace(trace, path) == path
        assert_same(trace, load_trace(path))
        assert os.listdir(folder) == ["mission.npz"]


def test_the_file_holds_exactly_the_trace_keys_and_loads_without_pickle(tmp_path):
    path = save_trace(random_walk_trace(), tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as archive:
        assert sorted(archive.files) == sorted(TRACE_KEYS)
        assert archive["swarm_radius"].shape == () and archive["swarm_radius"].dtype == np.float64


def test_the_name_is_used_as_given(tmp_path):
    save_trace(random_walk_trace(), tmp_path / "mission.trace")
    assert os.listdir(tmp_path) == ["mission.trace"]  # no ".npz" appended


def write_npz(path: Path, values: dict, **savez) -> Path:
    with open(path, "wb") as f:
        np.savez(f, **values, **savez)
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda v: v.pop("need"), r"missing keys \['need'\]"),
        (lambda v: v.update(seed=np.int64(3)), r"extra keys \['seed'\]"),
        (lambda v: (v.pop("hale"), v.update(HALE=np.zeros((50, 2)))), r"missing keys \['hale'\] and extra keys \['HALE'\]"),
        (lambda v: v.update(robots=np.zeros((50, 4))), r"robots: expected shape \(T, N, 2\)"),
        (lambda v: v.update(need=v["need"].astype(np.int32)), "need: .*dtype int64, got dtype int32"),
        (lambda v: v.update(swarm_radius=np.array([15.0, 15.0])), "swarm_radius: expected a real number"),
    ],
)
def test_a_file_that_is_not_a_trace_is_refused_naming_the_problem(tmp_path, change, message):
    values = fields(random_walk_trace(samples=50))
    change(values)
    path = write_npz(tmp_path / "bad.npz", values)
    with pytest.raises(ValueError, match=message):
        load_trace(path)


def write_npy(path: Path, array: np.ndarray) -> None:
    with open(path, "wb") as f:
        np.save(f, array)


UNPICKLED = []


def _unpickled() -> str:
    """Called if anything ever unpickles a ``Trap``: the test then fails."""
    UNPICKLED.append(True)
    return "trapped"


class Trap:
    def __reduce__(self):
        return (_unpickled, ())


def test_a_pickled_object_array_is_refused_not_unpickled(tmp_path):
    values = fields(random_walk_trace(samples=50, targets=2))
    values["targets"] = np.array([Trap(), Trap()], dtype=object)
    path = write_npz(tmp_path / "pickled.npz", values, allow_pickle=True)
    with pytest.raises(ValueError, match="targets: cannot be read without unpickling"):
        load_trace(path)
    assert UNPICKLED == []


@pytest.mark.parametrize(
    "write",
    [
        lambda p: p.write_bytes(pickle.dumps({"t": Trap()})),
        lambda p: write_npy(p, np.zeros(3)),
        lambda p: p.write_bytes(b"PK\x03\x04 not really a zip"),
        lambda p: p.write_bytes(b""),
    ],
    ids=["pickle", "npy", "broken-zip", "empty"],
)
def test_a_file_that_is_not_an_npz_is_refused(tmp_path, write):
    path = tmp_path / "not.npz"
    write(path)
    with pytest.raises(ValueError, match="not a trace file"):
        load_trace(path)
    assert UNPICKLED == []


def test_a_missing_file_is_a_file_not_found_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_trace(tmp_path / "nothing.npz")


def test_saving_into_a_missing_folder_creates_it_and_leaves_only_the_file(tmp_path):
    """The package's one atomic writer (``cadqn_sb3.files``) creates missing folders; the
    commands refuse a missing folder before any work instead."""
    save_trace(random_walk_trace(), tmp_path / "absent" / "m.npz")
    assert os.listdir(tmp_path / "absent") == ["m.npz"]


def test_a_failed_save_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    path = save_trace(random_walk_trace(seed=1), tmp_path / "m.npz")
    before = path.read_bytes()

    def fail(f, **arrays):
        f.write(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", fail)
    with pytest.raises(OSError, match="disk full"):
        save_trace(random_walk_trace(seed=2), path)
    assert os.listdir(tmp_path) == ["m.npz"] and path.read_bytes() == before


# -- containment -------------------------------------------------------------------


def test_a_robot_17_m_from_the_hale_is_one_box_violation_of_2_m():
    # HALE at (50, 50), box half side 15 m. Robot 0 goes 10 m then 17 m east; robot 1
    # sits on a diagonal 10 m away in x and y (Chebyshev 10, not 14.1); robot 2 is 16 m
    # north: 1 m over the box, within the 1 m tolerance.
    robots = [[[60, 50], [60, 60], [50, 66]], [[67, 50], [60, 60], [50, 66]]]
    c = containment(trace_of(robots))
    assert c["max_box_excess_m"] == pytest.approx(2.0)
    assert c["box_violations"] == 1


def test_the_box_excess_is_negative_when_the_swarm_stays_inside():
    c = containment(trace_of([[[55, 50], [50, 42]]]))
    assert c["max_box_excess_m"] == pytest.approx(-7.0)
    assert c["box_violations"] == 0 and c["area_violations"] == 0 and c["max_area_excess_m"] == 0.0


def test_the_box_follows_the_hale():
    robots = [[[50, 50]], [[80, 50]]]
    hale = [[50, 50], [70, 50]]
    assert containment(trace_of(robots, hale=hale))["max_box_excess_m"] == pytest.approx(-5.0)


def test_a_robot_outside_the_area_by_half_a_metre():
    # Off the left edge by 0.5 m, then off the top-right corner by (0.3, 0.4): 0.5 m
    # too; on the edge counts as inside.
    robots = [[[-0.5, 50], [0, 50]], [[100.3, 100.4], [100, 0]]]
    c = containment(trace_of(robots, hale=[[50, 50], [90, 90]], radius=60.0))
    assert c["max_area_excess_m"] == pytest.approx(0.5)
    assert c["area_violations"] == 2


def test_a_pair_crossing_under_2_m_twice_is_two_close_pairs():
    gaps = [5.0, 1.5, 3.0, 1.9, 1.0, 2.0, 5.0]
    robots = [[[40, 50], [40 + g, 50]] for g in gaps]
    c = containment(trace_of(robots))
    assert c["close_pairs"] == 2
    assert c["min_separation_m"] == pytest.approx(1.0)


def test_a_pair_close_from_the_start_counts_once():
    robots = [[[40, 50], [41, 50]]] * 5
    assert containment(trace_of(robots))["close_pairs"] == 1


def test_robots_not_alive_count_for_nothing():
    # Robot 1 is lost at sample 1, then sits on robot 0 and far outside box and area.
    robots = [[[40, 50], [45, 50]], [[40, 50], [40, 50]], [[40, 50], [-200, 50]]]
    alive = [[True, True], [True, False], [True, False]]
    c = containment(trace_of(robots, alive=alive))
    assert c["close_pairs"] == 0 and c["min_separation_m"] == pytest.approx(5.0)
    assert c["box_violations"] == 0 and c["area_violations"] == 0


def test_with_no_robot_alive_the_extremes_are_infinite():
    c = containment(trace_of([[[40, 50]]], alive=[[False]]))
    assert c["max_box_excess_m"] == -np.inf and c["min_separation_m"] == np.inf
    assert c["close_pairs"] == 0 and c["box_violations"] == 0


def test_the_safety_distance_is_a_parameter():
    robots = [[[40, 50], [42.5, 50]]]
    assert containment(trace_of(robots))["close_pairs"] == 0
    assert containment(trace_of(robots), safety_distance=3.0)["close_pairs"] == 1


def naive_containment(trace: Trace, safety: float = 2.0) -> dict:
    """The definitions, one sample and one pair at a time."""
    excess, violations, area_excess, outside, min_sep, approaches = [], 0, [0.0], 0, np.inf, 0
    w, h = trace.area
    n = trace.n_robots
    close = {}
    for k in range(trace.n_samples):
        for i in range(n):
            if not trace.alive[k, i]:
                continue
            x, y = trace.robots[k, i]
            e = max(abs(x - trace.hale[k, 0]), abs(y - trace.hale[k, 1])) - trace.swarm_radius
            excess.append(e)
            violations += e > 1.0
            d = float(np.hypot(max(-x, 0, x - w), max(-y, 0, y - h)))
            area_excess.append(d)
            outside += d > 1e-9
        for i in range(n):
            for j in range(i + 1, n):
                both = trace.alive[k, i] and trace.alive[k, j]
                d = float(np.hypot(*(trace.robots[k, i] - trace.robots[k, j])))
                if both:
                    min_sep = min(min_sep, d)
                now = both and d < safety
                approaches += now and not close.get((i, j), False)
                close[(i, j)] = now
    return {
        "max_box_excess_m": max(excess, default=-np.inf),
        "box_violations": violations,
        "max_area_excess_m": max(area_excess),
        "area_violations": outside,
        "min_separation_m": min_sep,
        "close_pairs": approaches,
    }


@pytest.mark.parametrize("seed", range(3))
def test_containment_agrees_with_the_definitions_across_time_chunks(seed):
    # 700 samples: three chunks of the pairwise part, with crowded robots so that close
    # pairs straddle the chunk boundaries.
    rng = np.random.default_rng(seed)
    n_samples, n = 700, 6
    robots = 50 + np.cumsum(rng.normal(0, 0.4, (n_samples, n, 2)), axis=0) * 0.3
    robots[:, :, 0] += np.linspace(-60, 60, n_samples)[:, None]  # drift out of the area
    alive = np.cumsum(rng.random((n_samples, n)) < 0.002, axis=0) == 0
    hale = np.tile([50.0, 50.0], (n_samples, 1))
    tr = trace_of(robots, hale=hale, alive=alive)
    got, want = containment(tr), naive_containment(tr)
    assert got.keys() == want.keys()
    for key in want:
        assert got[key] == pytest.approx(want[key]), key
    assert want["close_pairs"] > 3 and want["area_violations"] > 0


def test_containment_of_a_long_mission_is_fast():
    # 3000 samples (300 s) of 15 robots: the paper's largest size.
    import time

    tr = random_walk_trace(samples=3000, robots=15, targets=5)
    start = time.perf_counter()
    c = containment(tr)
    assert time.perf_counter() - start < 1.0
    assert all(isinstance(v, (int, float)) for v in c.values())
