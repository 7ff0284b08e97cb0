"""Atomic writes and output-path checks: the one home of both, used by every writer.

Every file the package writes goes to a temporary name beside its destination, is flushed
to disk (``fsync``) and renamed over it only when complete, and the folder is flushed after
the rename, so a reader never sees half a file, a failure (an exception, Ctrl-C) leaves no
temporary behind, and a power cut leaves the old file or the new one, never an empty one. Written files get the usual
permissions (``0666`` less the umask, e.g. ``0644``), not ``mkstemp``'s ``0600``.

The commands check every output path with :func:`check_output` (or
:func:`check_output_folder`) before any work starts, so that a path that cannot be
written is refused at once, with one line naming the option; :func:`check_outputs` also
refuses two outputs of one command at one path and an output at the path of one of the
command's inputs. The checks cover the temporary name beside each output too (it keeps
the output's suffix and at most as much of its stem as fits in a file name).
"""

import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "atomic_path",
    "check_output",
    "check_output_folder",
    "check_outputs",
    "write_bytes",
    "write_files",
    "write_text",
]

#: Longest file name, in bytes, that the usual file systems (ext4, XFS, APFS, NTFS) take.
NAME_MAX = 255
#: Random characters ``tempfile`` puts in a temporary name.
_RANDOM_CHARS = 8


def _file_mode() -> int:
    """``0666`` less the process umask (what ``open(path, "w")`` would give)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _temp_affixes(path: Path) -> tuple[str, str]:
    """The prefix and suffix of the temporary name beside ``path``: ``.STEM.`` (the stem
    cut to fit :data:`NAME_MAX` with the rest) and ``.part`` plus ``path``'s suffix."""
    suffix = f".part{path.suffix}"
    room = max(NAME_MAX - 2 - _RANDOM_CHARS - len(os.fsencode(suffix)), 0)
    stem = os.fsencode(path.stem)[:room].decode("utf-8", errors="ignore")
    return f".{stem}.", suffix


def _check_name(path: Path, what: str) -> None:
    """Refuse a name, or a temporary name beside it, longer than :data:`NAME_MAX` bytes."""
    size = len(os.fsencode(path.name))
    if size > NAME_MAX:
        raise ValueError(
            f"{what} file name {path.name[:40]!r}... is {size} bytes, more than the {NAME_MAX} a file name may have"
        )
    prefix, suffix = _temp_affixes(path)
    if len(os.fsencode(prefix + suffix)) + _RANDOM_CHARS > NAME_MAX:
        raise ValueError(
            f"{what} suffix {path.suffix[:40]!r}... is too long for the temporary name beside it ({NAME_MAX} bytes at most)"
        )


def _probe(folder: Path) -> None:
    """Raise ``OSError`` unless a file can be created in the existing ``folder``."""
    fd, name = tempfile.mkstemp(prefix=".cadqn-probe.", dir=folder)
    os.close(fd)
    os.unlink(name)


def _writable_ancestor(path: Path, what: str, create_folders: bool = True) -> None:
    """Check that ``path``'s nearest existing ancestor is a folder one can write in
    (missing folders below it are created by the writer, if ``create_folders``)."""
    ancestor = path.parent
    while not ancestor.exists():
        if ancestor == ancestor.parent:
            break
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{what} {str(path)!r} is under {str(ancestor)!r}, which is a file, not a folder")
    if not create_folders and ancestor != path.parent:
        raise ValueError(f"{what} folder {str(path.parent)!r} does not exist")
    try:
        _probe(ancestor)
    except OSError as err:
        raise ValueError(
            f"{what} {str(path)!r} cannot be written: folder {str(ancestor)!r} is not writable ({err.strerror})"
        ) from None


def check_output(path: str | Path | None, option: str, *, create_folders: bool = True) -> Path | None:
    """Raise ``ValueError`` naming ``option`` unless a file can be written at ``path``.

    :param path: the output file; ``None`` (option not given) passes.
    :param option: the option or argument name for the message, e.g. ``"--json"``.
    :param create_folders: whether the writer creates missing folders; if not, the
        parent folder must exist.
    :returns: ``path`` as a :class:`~pathlib.Path` (or ``None``).
    """
    if path is None:
        return None
    path = Path(path)
    what = f"{option}:"
    if path.name in ("", ".", ".."):
        raise ValueError(f"{what} expected a file path, got {str(path)!r}")
    _check_name(path, what)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a folder; give a file path")
    if path.exists() and not path.is_file():
        raise ValueError(f"{what} {str(path)!r} exists and is not a regular file")
    _writable_ancestor(path, what, create_folders)
    return path


def _same_file(a: Path, b: Path) -> bool:
    """Whether writing ``a`` would write the file at ``b`` (same resolved path, or the
    same existing file under two names, e.g. a hard link)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_outputs(
    outputs: Iterable[tuple[str, str | Path | None]],
    inputs: Iterable[tuple[str, str | Path | None]] = (),
    *,
    create_folders: bool = True,
) -> None:
    """:func:`check_output` on every output, then refuse (``ValueError`` naming the
    options) two outputs at one path, or an output at an input's path.

    :param outputs: ``(option, path)`` of each output file; ``None`` paths are skipped.
    :param inputs: ``(option, path)`` of each file the command reads.
    :param create_folders: as in :func:`check_output`.
    """
    given = [(option, Path(path)) for option, path in outputs if path is not None]
    for option, path in given:
        check_output(path, option, create_folders=create_folders)
    read = [(option, Path(path)) for option, path in inputs if path is not None]
    for k, (option, path) in enumerate(given):
        for other, earlier in given[:k]:
            if _same_file(path, earlier):
                raise ValueError(f"{option}: {str(path)!r} is also the {other} output; give each output its own path")
        for source, input_path in read:
            if _same_file(path, input_path):
                raise ValueError(f"{option}: {str(path)!r} is the {source} input; an output must not overwrite an input")


def check_output_folder(path: str | Path, option: str) -> Path:
    """Raise ``ValueError`` naming ``option`` unless ``path`` is, or can be created as, a
    folder one can write files in."""
    path = Path(path)
    what = f"{option}:"
    if path.exists():
        if not path.is_dir():
            raise ValueError(f"{what} {str(path)!r} exists and is not a folder")
        try:
            _probe(path)
        except OSError as err:
            raise ValueError(f"{what} folder {str(path)!r} is not writable ({err.strerror})") from None
        return path
    _writable_ancestor(path, what)
    return path


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix, so writers that pick the format from
    it still do) to write to; renamed over ``path`` when the block ends normally, removed
    on any exception. Missing folders are created."""
    with _atomic_paths([Path(path)]) as (tmp,):
        yield tmp


@contextmanager
def _atomic_paths(paths: list[Path]) -> Iterator[list[Path]]:
    temps: list[Path] = []
    try:
        for path in paths:
            path.parent.mkdir(parents=True, exist_ok=True)
            prefix, suffix = _temp_affixes(path)
            fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
            os.close(fd)
            temps.append(Path(name))
        yield list(temps)
        mode = _file_mode()
        for tmp in temps:
            os.chmod(tmp, mode)
            _fsync(tmp)
        for tmp, path in zip(temps, paths, strict=True):
            os.replace(tmp, path)
        for folder in dict.fromkeys(path.parent for path in paths):
            _fsync_folder(folder)
    finally:
        for tmp in temps:
            if os.path.lexists(tmp):
                os.unlink(tmp)


def _fsync(path: Path) -> None:
    """Flush the file ``path``'s data to disk (whoever wrote it)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder: Path) -> None:
    """Flush ``folder``'s entries (a rename into it) to disk; POSIX only (Windows cannot
    open a folder to flush it)."""
    if os.name == "posix":
        _fsync(folder)


def write_files(files: dict[Path, bytes]) -> None:
    """Write several files atomically: all temporaries first, then the renames in order
    (dicts keep insertion order: put the file that refers to the others last)."""
    with _atomic_paths([Path(p) for p in files]) as temps:
        for tmp, data in zip(temps, files.values(), strict=True):
            tmp.write_bytes(data)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    write_files({Path(path): data})
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return write_bytes(path, text.encode("utf-8"))
