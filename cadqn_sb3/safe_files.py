"""Bounded readers for files that may be hostile: the one home of every read the package
makes of a file it did not just write.

Every reader here opens the file without blocking and checks that it is a regular file
before reading (a FIFO, a device, a folder, or a symlink to one of them is refused at
once instead of blocking or reading forever), reads at most a fixed number of bytes, and
never runs code from the file: YAML is parsed by a safe loader, ``.npz`` members are
read with ``allow_pickle=False`` after their declared sizes were checked, JSON is plain
JSON. Each refusal is one :class:`UnsafeFileError` line naming the file.

numpy and PyYAML only (PyYAML imported when YAML is read), so the mission runtime can
use it.
"""

from __future__ import annotations

import functools
import json
import math
import os
import stat
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "MAX_JSON_BYTES",
    "MAX_YAML_BYTES",
    "UnsafeFileError",
    "open_regular",
    "read_capped",
    "read_json",
    "read_npz",
    "read_text",
    "read_yaml",
    "yaml_loader",
]

#: Most bytes a JSON file may have (summaries, reports, provenance records).
MAX_JSON_BYTES = 16 << 20
#: Most bytes a YAML file may have (rl-zoo's ``config.yml`` and ``args.yml`` are ~2 kB).
MAX_YAML_BYTES = 1 << 20
#: Largest ``.npy`` header accepted (numpy's own default limit).
_MAX_NPY_HEADER = 10_000
#: Bytes an ``.npz`` file may have beyond its arrays' (zip and ``.npy`` headers).
_ZIP_SLACK = 1 << 20


class UnsafeFileError(ValueError):
    """A file that is not what a reader accepts: missing, not a regular file, too large,
    malformed, or holding something only code could rebuild."""


def open_regular(path: str | Path) -> IO[bytes]:
    """``path`` opened for binary reading, once it is known to be a regular file.

    Opened with ``O_NONBLOCK`` (opening a FIFO does not wait for a writer) and checked
    with ``fstat`` on the open descriptor (so what is read is what was checked; a
    symlink to a regular file is fine, one to a device is not).

    :raises UnsafeFileError: naming ``path`` if it cannot be opened or is not a regular file.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as err:
        raise UnsafeFileError(f"{path}: cannot be read ({err.strerror or err})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise UnsafeFileError(f"{path} is not a regular file")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_capped(path: str | Path, limit: int) -> bytes:
    """The bytes of the regular file ``path``, refused if there are more than ``limit``."""
    with open_regular(path) as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise UnsafeFileError(f"{path} is larger than the {limit} bytes allowed")
    return data


def read_text(path: str | Path, limit: int) -> str:
    """The UTF-8 text of the regular file ``path``, refused beyond ``limit`` bytes."""
    try:
        return read_capped(path, limit).decode("utf-8")
    except UnicodeDecodeError as err:
        raise UnsafeFileError(f"{path} is not UTF-8 text ({err.reason} at byte {err.start})") from None


def read_json(path: str | Path, limit: int = MAX_JSON_BYTES) -> Any:
    """The JSON value in ``path`` (at most ``limit`` bytes)."""
    try:
        return json.loads(read_text(path, limit))
    except (ValueError, RecursionError) as err:
        if isinstance(err, UnsafeFileError):
            raise
        raise UnsafeFileError(f"{path} is not JSON ({err})") from None


def _python_tag(loader, suffix: str, node):
    """rl-zoo's ``!!python/...`` tags as plain data, never as objects: an
    ``OrderedDict`` becomes a dict, a tuple a list, anything else (a class path, ...) a
    string naming it."""
    import yaml

    if isinstance(node, yaml.SequenceNode):
        items = loader.construct_sequence(node, deep=True)
        if suffix == "object/apply:collections.OrderedDict" and items:
            try:
                return {str(k): v for k, v in items[0]}
            except (TypeError, ValueError):
                raise yaml.constructor.ConstructorError(
                    None, None, "an OrderedDict must be a list of key-value pairs", node.start_mark
                ) from None
        return list(items)
    if isinstance(node, yaml.MappingNode):
        return {str(k): v for k, v in loader.construct_mapping(node, deep=True).items()}
    return f"{suffix}:{loader.construct_scalar(node)}".rstrip(":")


@functools.cache
def yaml_loader() -> type:
    """The package's YAML loader: PyYAML's ``SafeLoader`` that also reads rl-zoo's
    ``!!python/...`` tags as plain data and refuses aliases (``*name``), so no document
    constructs an object or expands to more than its own size."""
    import yaml

    class ZooSafeLoader(yaml.SafeLoader):
        """A ``SafeLoader`` for rl-zoo's files; see :func:`yaml_loader`."""

        def compose_node(self, parent, index):  # PyYAML hook
            if self.check_event(yaml.AliasEvent):
                raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed", self.peek_event().start_mark)
            return super().compose_node(parent, index)

    ZooSafeLoader.add_multi_constructor("tag:yaml.org,2002:python/", _python_tag)
    return ZooSafeLoader


def read_yaml(path: str | Path, limit: int = MAX_YAML_BYTES) -> Any:
    """The YAML document in ``path`` (at most ``limit`` bytes) as plain data
    (:func:`yaml_loader`)."""
    import yaml

    text = read_text(path, limit)
    try:
        return yaml.load(text, Loader=yaml_loader())  # a SafeLoader subclass
    except (yaml.YAMLError, RecursionError) as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise UnsafeFileError(f"{path} is not plain YAML ({first})") from None


def _npy_header(member: IO[bytes]) -> tuple[tuple[int, ...], np.dtype]:
    """The shape and dtype an ``.npy`` stream declares, read from its header alone."""
    version = np.lib.format.read_magic(member)
    readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
    if version not in readers:
        raise ValueError(f"unsupported .npy format version {version}")
    shape, _, dtype = readers[version](member, max_header_size=_MAX_NPY_HEADER)
    return shape, dtype


def read_npz(path: str | Path, max_bytes: int) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` archive ``path``, nothing unpickled.

    Before any array is read: the archive's members must be distinct ``.npy`` files whose
    sizes, as its central directory declares them, add up to at most ``max_bytes``, and
    each member's ``.npy`` header must declare a plain (not object) dtype and a shape
    whose data fits in the member's declared size (the zip reader never yields more than
    that). So no archive makes the reader allocate more than ``max_bytes``.

    :raises UnsafeFileError: one line naming ``path`` and the member.
    """
    try:
        with open_regular(path) as f:
            if os.fstat(f.fileno()).st_size > max_bytes + _ZIP_SLACK:
                raise UnsafeFileError(f"{path} is larger than the {max_bytes + _ZIP_SLACK} bytes allowed")
            return _npz_arrays(path, zipfile.ZipFile(f), max_bytes)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError) as err:
        if isinstance(err, UnsafeFileError):
            raise
        raise UnsafeFileError(f"{path}: not an .npz archive of arrays ({type(err).__name__}: {err})") from None


def _npz_arrays(path: str | Path, archive: zipfile.ZipFile, max_bytes: int) -> dict[str, np.ndarray]:
    """The checks and reads of :func:`read_npz` on the open ``archive``."""
    with archive:
        infos = archive.infolist()
        names = [i.filename for i in infos]
        if len(set(names)) != len(names) or not all(n.endswith(".npy") for n in names):
            raise UnsafeFileError(f"{path}: the archive's members must be distinct .npy arrays, got {names[:10]}")
        declared = sum(i.file_size for i in infos)
        if declared > max_bytes:
            raise UnsafeFileError(
                f"{path}: the archive declares {declared} bytes of arrays, more than the {max_bytes} allowed"
            )
        arrays = {}
        for info in infos:
            key = info.filename.removesuffix(".npy")
            with archive.open(info) as member:
                shape, dtype = _npy_header(member)
                header = member.tell()
            if dtype.hasobject:
                raise UnsafeFileError(f"{path}: {key}: cannot be read without unpickling (an object array)")
            if math.prod(shape) * dtype.itemsize > info.file_size - header:
                raise UnsafeFileError(
                    f"{path}: {key}: its header declares shape {shape} of {dtype}, more data than the member's "
                    f"{info.file_size} bytes"
                )
            with archive.open(info) as member:
                arrays[key] = np.lib.format.read_array(member, allow_pickle=False)
        return arrays
