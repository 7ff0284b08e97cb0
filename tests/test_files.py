"""cadqn_sb3.files: the one atomic writer and the output-path checks."""

import os
import stat

import pytest

from cadqn_sb3 import files


def unwritable_folder(tmp_path):
    """A folder no file can be created in (as root, chmod does not stop writes: /proc)."""
    if os.geteuid() == 0:
        return "/proc"
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    return str(folder)


def test_write_text_replaces_the_file_and_leaves_nothing_else(tmp_path):
    target = tmp_path / "a.json"
    target.write_text("old")
    files.write_text(target, "new")
    assert target.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_written_files_get_the_umask_permissions_not_mkstemp_0600(tmp_path):
    old = os.umask(0o022)
    try:
        path = files.write_bytes(tmp_path / "w.npz", b"x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_atomic_path_keeps_the_suffix_and_removes_the_temporary_on_failure(tmp_path):
    with pytest.raises(RuntimeError):
        with files.atomic_path(tmp_path / "sub" / "p.png") as tmp:
            assert tmp.suffix == ".png" and tmp.parent == tmp_path / "sub"
            tmp.write_bytes(b"half")
            raise RuntimeError("writer failed")
    assert list((tmp_path / "sub").iterdir()) == []


def test_write_files_removes_its_temporaries_when_a_rename_fails(tmp_path):
    target = tmp_path / "taken"
    target.mkdir()
    (target / "inside").write_text("a directory cannot be replaced by a file")
    with pytest.raises(OSError):
        files.write_files({tmp_path / "a.npz": b"1", target: b"2"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "taken"]


@pytest.mark.parametrize(
    "case, message",
    [
        ("folder", "is a folder"),
        ("under_file", "which is a file, not a folder"),
        ("unwritable", "is not writable"),
        ("dot", "expected a file path"),
    ],
)
def test_check_output_refuses_what_cannot_be_written(tmp_path, case, message):
    (tmp_path / "file.txt").write_text("x")
    path = {
        "folder": tmp_path,
        "under_file": tmp_path / "file.txt" / "deeper" / "out.json",
        "unwritable": f"{unwritable_folder(tmp_path)}/out.json",
        "dot": tmp_path / "..",
    }[case]
    with pytest.raises(ValueError, match=f"^--json: .*{message}"):
        files.check_output(path, "--json")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "locked") == ["file.txt"]


def test_check_output_accepts_a_new_file_in_new_folders_and_creates_nothing(tmp_path):
    assert files.check_output(tmp_path / "a" / "b" / "out.json", "--json") == tmp_path / "a" / "b" / "out.json"
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="does not exist"):
        files.check_output(tmp_path / "a" / "out.json", "--png", create_folders=False)


def test_check_output_folder_refuses_a_file_and_an_unwritable_parent(tmp_path):
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(ValueError, match="exists and is not a folder"):
        files.check_output_folder(tmp_path / "file.txt", "--out")
    with pytest.raises(ValueError, match="which is a file"):
        files.check_output_folder(tmp_path / "file.txt" / "sub", "--out")
    with pytest.raises(ValueError, match="not writable"):
        files.check_output_folder(f"{unwritable_folder(tmp_path)}/sub", "--out")
    assert files.check_output_folder(tmp_path / "new", "--out") == tmp_path / "new"


def test_a_written_file_and_its_folder_are_flushed_to_disk_around_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.path.realpath(f"/proc/self/fd/{fd}")))
        real_fsync(fd)

    def replace(src, dst):
        events.append(("replace", os.fspath(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    target = tmp_path / "sub" / "a.json"
    files.write_text(target, "data")
    kinds = [kind for kind, _ in events]
    assert kinds == ["fsync", "replace", "fsync"], events
    assert events[0][1].startswith(str(target.parent / ".a.")) and events[0][1].endswith(".part.json")  # the temporary
    assert events[2][1] == str(target.parent)  # then the folder that holds the new name
    assert target.read_text() == "data"
