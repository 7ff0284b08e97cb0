"""The study tables on disk: one CSV row per finished run, appended and flushed as it
finishes, so an interrupted study loses nothing that was done.

Values are written as text: numbers with ``repr`` (shortest round trip, the same in every
process), ``None`` as an empty field, lists and tuples as JSON. A run killed in the middle
of writing a row leaves at most one line without its newline; :func:`read_rows` drops
that line and truncates it from the file, so appending resumes on a clean line.
"""

import csv
import io
import json
import os
from pathlib import Path

from cadqn_sb3.files import write_text


def cell(value: object) -> str:
    """One value as CSV text (see module doc)."""
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value, separators=(",", ":"))
    return repr(value) if isinstance(value, float) else str(value)


def format_line(columns: list[str], row: dict) -> str:
    """One CSV line (with its newline) of ``row`` in ``columns`` order."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([cell(row[c]) for c in columns])
    return buf.getvalue()


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """The header and the complete rows of a study CSV (``[], []`` if it does not exist);
    a torn last line is removed from the file."""
    if not path.exists():
        return [], []
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        data = data[: data.rfind(b"\n") + 1]
        with path.open("r+b") as f:
            f.truncate(len(data))
    lines = data.decode("utf-8").splitlines()
    if not lines:
        return [], []
    reader = csv.DictReader(lines)
    return list(reader.fieldnames or []), list(reader)


class RowAppender:
    """Appends rows to a study CSV, each flushed to disk as it is written; writes the
    header first if the file is new (``columns`` fixes the order)."""

    def __init__(self, path: Path, columns: list[str]):
        self.columns = columns
        new = not path.exists() or path.stat().st_size == 0
        self._file = path.open("a", encoding="utf-8", newline="")
        if new:
            self._write(",".join(columns) + "\n")

    def _write(self, line: str) -> None:
        self._file.write(line)
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict) -> None:
        """Write one row; its keys must be the columns."""
        if sorted(row) != sorted(self.columns):
            raise ValueError("--out: the table's columns differ from this version's rows (made by another version?); use another --out")
        self._write(format_line(self.columns, row))

    def close(self) -> None:
        self._file.close()


def write_table(path: Path, columns: list[str], rows: list[dict]) -> Path:
    """Write a whole CSV atomically (a temporary file renamed over ``path``)."""
    return write_text(path, ",".join(columns) + "\n" + "".join(format_line(columns, row) for row in rows))
