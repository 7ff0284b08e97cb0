"""Pictures of a mission trace: the PNG and the GIF are valid images, written
atomically, and draw what the trace says (full paths, lost robots, target states)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cadqn_sb3.runtime.pictures import PNG_DPI, PNG_INCHES, save_gif, save_png
from cadqn_sb3.runtime.trace import Trace, TraceRecorder

SECONDS = 8.0
DT = 0.1


@pytest.fixture(scope="module")
def trace() -> Trace:
    """8 s of a small mission: 4 robots circling a drifting HALE, robot 3 lost at 5 s;
    SRTs 0 and 1, MRTs 2 (needs 3) and 3 (needs 2), neutralised one visit at a time."""
    rng = np.random.default_rng(7)
    targets = np.array([[20.0, 20.0], [70.0, 30.0], [40.0, 60.0], [80.0, 80.0]])
    initial = np.array([1, 1, 3, 2])
    rec = TraceRecorder((100.0, 90.0), 15.0, targets, initial)
    need, alive = initial.copy(), np.ones(4, dtype=bool)
    visits = {10: 0, 25: 2, 40: 2, 60: 3, 70: 3}  # sample -> target visited
    for k in range(int(SECONDS / DT) + 1):
        t = k * DT
        hale = np.array([30.0 + 3 * t, 30.0 + 2 * t])
        angle = 0.8 * t + np.arange(4) * np.pi / 2
        robots = hale + 10 * np.c_[np.cos(angle), np.sin(angle)] + rng.normal(0, 0.2, (4, 2))
        if k == 50:
            alive[3] = False
        if k in visits:
            need[visits[k]] -= 1
        rec.record(t, robots, angle + np.pi / 2, alive, hale, need)
    return rec.trace()


def only_files(folder: Path) -> list[str]:
    return sorted(os.listdir(folder))


def test_the_png_is_a_valid_image_of_the_documented_size(trace, tmp_path):
    path = save_png(trace, tmp_path / "mission.png", title="a small mission")
    assert path == tmp_path / "mission.png"
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        side = round(PNG_INCHES * PNG_DPI)
        assert im.size == (side, side)
        assert len(set(im.convert("RGB").getdata())) > 10  # something was drawn
    assert only_files(tmp_path) == ["mission.png"]  # no temporary left


def test_the_gif_has_a_frame_per_second_of_mission(trace, tmp_path):
    path = save_gif(trace, tmp_path / "mission.gif", fps=5)
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == int(SECONDS) + 1  # t = 0, 1, ..., 8 s
        assert im.info["duration"] == 200
        im.seek(im.n_frames - 1)
    assert only_files(tmp_path) == ["mission.gif"]
    assert path.stat().st_size < 1_000_000


def test_the_gif_is_subsampled_to_its_frame_limit(trace, tmp_path):
    path = save_gif(trace, tmp_path / "m.gif", seconds_per_frame=0.5, max_frames=4, trail_seconds=None)
    with Image.open(path) as im:
        assert im.n_frames == 4


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"fps": 0}, "fps"),
        ({"seconds_per_frame": -1.0}, "seconds_per_frame"),
        ({"trail_seconds": 0.0}, "trail_seconds"),
        ({"max_frames": 0}, "max_frames"),
    ],
)
def test_bad_gif_settings_are_refused_and_nothing_is_written(trace, tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        save_gif(trace, tmp_path / "m.gif", **kwargs)
    assert only_files(tmp_path) == []


@pytest.mark.parametrize("save", [save_png, save_gif], ids=["png", "gif"])
def test_writing_into_a_missing_folder_creates_it_and_leaves_only_the_picture(trace, tmp_path, save):
    save(trace, tmp_path / "absent" / "picture")
    assert only_files(tmp_path / "absent") == ["picture"]


def test_a_failed_write_keeps_the_old_picture_and_leaves_no_temporary(trace, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    path = tmp_path / "m.png"
    path.write_bytes(b"the old picture")

    def fail(self, fname, **kwargs):
        Path(fname).write_bytes(b"half a picture")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", fail)
    with pytest.raises(OSError, match="disk full"):
        save_png(trace, path)
    assert only_files(tmp_path) == ["m.png"] and path.read_bytes() == b"the old picture"


def scene_at(trace: Trace, k: int, trail_seconds=None):
    from cadqn_sb3.runtime.pictures import _figure, _Scene

    scene = _Scene(_figure(4, 50), trace, title=None, trail_seconds=trail_seconds, fontsize=7)
    scene.show(k)
    return scene


def test_paths_go_through_every_sample_and_a_lost_robot_stops_where_it_was_lost(trace):
    scene = scene_at(trace, trace.n_samples - 1)
    for i in range(3):
        x, y = scene.paths[i].get_data()
        np.testing.assert_array_equal(np.c_[x, y], trace.robots[:, i])  # no chords
        assert scene.ends[i].get_marker() != "x"
    x, y = scene.paths[3].get_data()
    np.testing.assert_array_equal(np.c_[x, y], trace.robots[:50, 3])  # alive up to sample 49
    assert scene.ends[3].get_marker() == "x"
    np.testing.assert_array_equal(np.ravel(scene.ends[3].get_data()), trace.robots[49, 3])


def test_a_gif_frame_shows_the_recent_trail_over_the_faint_history(trace):
    k = 70  # t = 7 s, trail of the last 2 s
    scene = scene_at(trace, k, trail_seconds=2.0)
    trail = np.column_stack(scene.paths[0].get_data())
    history = np.column_stack(scene.history[0].get_data())
    np.testing.assert_array_equal(trail, trace.robots[50 : k + 1, 0])
    np.testing.assert_array_equal(history, trace.robots[:51, 0])  # meets the trail


def test_targets_are_coloured_by_their_state_at_that_time_with_mrt_needs_written(trace):
    from matplotlib.colors import to_rgba

    red, green = to_rgba("tab:red"), to_rgba("tab:green")
    early = scene_at(trace, 5)
    assert [tuple(c) for c in early.srt.get_facecolors()] == [red, red]
    assert [label.get_text() for label in early.labels] == ["3", "2"]
    late = scene_at(trace, trace.n_samples - 1)  # SRT 0 done, MRT 2 has 1 left, MRT 3 done
    assert [tuple(c) for c in late.srt.get_facecolors()] == [green, red]
    assert [tuple(c) for c in late.mrt.get_facecolors()] == [red, green]
    assert [label.get_text() for label in late.labels] == ["1", ""]
    x0, y0 = late.box.get_xy()
    np.testing.assert_allclose([x0, y0], trace.hale[-1] - 15.0)
    assert late.box.get_width() == 30.0
    assert late.heading.get_text().startswith("t = 8.0 s, neutralised 2/4")


def test_importing_the_pictures_does_not_import_matplotlib():
    code = "import sys, cadqn_sb3.runtime.pictures; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ)
    assert out.stdout.strip() == "False"
