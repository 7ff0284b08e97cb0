"""The policy format before safetensors (format version 1), read for one more release:
``POLICY.json``, the header with the fields of :mod:`~cadqn_sb3.portable.format` and a
``weights`` entry naming ``POLICY.npz`` beside it by SHA-256, and that ``.npz`` of the
weights. Loading one warns (:class:`~cadqn_sb3.portable.format.LegacyFormatWarning`);
``cadqn export OLD.json -o NEW`` rewrites it as a ``.safetensors`` policy.

Reading is as safe as the current format's: nothing is unpickled (``allow_pickle=False``),
the ``.npz`` must match the header's SHA-256, and each member's size is bounded by the
shape the header gives before it is decompressed.
"""

import io
import warnings
from pathlib import Path

import numpy as np

from cadqn_sb3.portable.format import (
    MAX_HEADER_BYTES,
    MAX_WEIGHTS_BYTES,
    LegacyFormatWarning,
    PolicyFileError,
    check_header,
    check_names,
    parse_header,
    read_capped,
    sha256_of,
)

#: The suffixes of the two files.
SUFFIXES = (".json", ".npz")
#: Room for a .npy header in a zip member, beyond the array data.
NPY_HEADER_ALLOWANCE = 4096


def read_legacy(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """The header and weights of the legacy policy whose ``.json`` (or ``.npz``) is
    ``path``, after a :class:`LegacyFormatWarning`."""
    header_path = path.with_suffix(".json")
    header = parse_header(read_capped(header_path, MAX_HEADER_BYTES, "policy header"))
    shapes = check_header(header)
    if header["format_version"] != 1:
        raise PolicyFileError(f"a .json policy header must have format_version 1, got {header['format_version']}")
    weights_path = header_path.parent / header["weights"]["file"]
    if path.suffix == ".npz" and weights_path.name != path.name:
        raise PolicyFileError(f"header names the weights {weights_path.name!r}, not {path.name!r}")
    data = read_capped(weights_path, MAX_WEIGHTS_BYTES, "weights file")
    if sha256_of(data) != header["weights"]["sha256"]:
        raise PolicyFileError(f"{weights_path.name} does not match the SHA-256 in the header (altered or swapped)")
    arrays = read_weights(data, shapes)
    warnings.warn(
        f"{header_path}: the .json + .npz policy format is deprecated and will not be read after the next release; "
        f"convert it with: cadqn export {header_path} -o {header_path.with_suffix('')}",
        LegacyFormatWarning,
        stacklevel=3,
    )
    return header, arrays


def read_weights(data: bytes, shapes: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` archive ``data``, read with ``allow_pickle=False``; each
    member's size is bounded by the shape the header gives before it is decompressed."""
    try:
        archive = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as err:  # untrusted bytes: any parse failure is a bad file
        raise PolicyFileError(f"weights are not an .npz archive ({type(err).__name__}: {err})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise PolicyFileError("weights are a single .npy array, not an .npz archive")
    with archive:
        members = archive.zip.namelist()
        if len(set(members)) != len(members) or not all(m.endswith(".npy") for m in members):
            raise PolicyFileError(f"weights archive members must be distinct .npy arrays, got {members}")
        check_names(archive.files, shapes)
        arrays = {}
        for name, shape in shapes.items():
            limit = 8 * int(np.prod(shape)) + NPY_HEADER_ALLOWANCE
            if archive.zip.getinfo(f"{name}.npy").file_size > limit:
                raise PolicyFileError(f"array {name!r} is larger than its header shape {shape} allows")
            try:
                arrays[name] = archive[name]
            except Exception as err:  # as above
                raise PolicyFileError(f"array {name!r} cannot be read ({type(err).__name__}: {err})") from None
            if not isinstance(arrays[name], np.ndarray):  # NpzFile returns a non-.npy member's bytes
                raise PolicyFileError(f"array {name!r} cannot be read: {name}.npy is not in .npy format")
    return arrays
