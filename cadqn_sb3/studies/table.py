"""The study tables on disk: one CSV row per finished run, appended and flushed as it
finishes, so an interrupted study loses nothing that was done.

Values are written as text: numbers with ``repr`` (shortest round trip, the same in every
process), ``None`` as an empty field, lists and tuples as JSON. A run killed in the middle
of writing a row leaves at most one line without its newline; :func:`read_rows` drops
that line and truncates it from the file, so appending resumes on a clean line.

:func:`check_table` reads a table to resume from as untrusted: a header without the key
columns is refused; a row that is damaged (wrong field count, a key value that does not
parse, not UTF-8) or repeats an earlier one is dropped and reported by its row number.
"""

import csv
import io
import json
import os
import re
import stat
from dataclasses import dataclass, field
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


#: The columns every study row starts with (the runner's keys).
KEY_COLUMNS = ("study", "setting", "run", "seed", "config_hash")
_INT = re.compile(r"[0-9]{1,20}")
_HASH = re.compile(r"[0-9a-f]{16}")


@dataclass
class CheckedTable:
    """A study table read for resuming: its header, the intact rows, and the rows dropped
    as ``(row number, reason)`` (row 1 is the header)."""

    columns: list[str] = field(default_factory=list)
    rows: list[dict[str, str]] = field(default_factory=list)
    dropped: list[tuple[int, str]] = field(default_factory=list)


def _row_defect(values: dict[str, str]) -> str | None:
    for name in ("run", "seed"):
        if not _INT.fullmatch(values[name]):
            return f"{name} {values[name][:20]!r} is not an integer >= 0"
    if not _HASH.fullmatch(values["config_hash"]):
        return f"config_hash {values['config_hash'][:20]!r} is not 16 hex digits"
    if not values["study"] or not values["setting"]:
        return "study or setting is empty"
    return None


def check_table(path: Path) -> CheckedTable:
    """Read the study table at ``path`` for resuming (see the module doc); an empty
    :class:`CheckedTable` if there is none.

    :raises ValueError: naming the file (and row 1) if it is not a regular file or its
        header is not a study table's.
    """
    if not path.exists():
        return CheckedTable()
    if not stat.S_ISREG(path.stat().st_mode):
        raise ValueError(f"{path} is not a regular file (a folder?); move it away or choose another --out")
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):  # a row torn by a kill: drop it from the file
        data = data[: data.rfind(b"\n") + 1]
        with path.open("r+b") as f:
            f.truncate(len(data))
    lines = data.split(b"\n")[:-1]
    if not lines:
        return CheckedTable()
    try:
        header = next(csv.reader([lines[0].decode("utf-8")]))
    except (UnicodeDecodeError, csv.Error, StopIteration) as err:
        raise ValueError(f"{path} row 1: not a study table header ({err}); move the file away or choose another --out") from None
    missing = [c for c in KEY_COLUMNS if c not in header]
    if missing or len(set(header)) != len(header) or header[: len(KEY_COLUMNS)] != list(KEY_COLUMNS):
        raise ValueError(
            f"{path} row 1: not a study table header (it must start with {','.join(KEY_COLUMNS)} and name each "
            f"column once, got {','.join(header)[:80]!r}); move the file away or choose another --out"
        )
    table = CheckedTable(columns=header)
    first: dict[tuple[str, str], int] = {}  # (setting, run) -> index in table.rows
    numbers: list[int] = []  # row number of each kept row
    for number, line in enumerate(lines[1:], start=2):
        try:
            fields = next(csv.reader([line.decode("utf-8")]), [])
        except (UnicodeDecodeError, csv.Error) as err:
            table.dropped.append((number, f"unreadable ({type(err).__name__})"))
            continue
        if len(fields) != len(header):
            table.dropped.append((number, f"has {len(fields)} fields, not {len(header)} (cut short or run together)"))
            continue
        values = dict(zip(header, fields))
        defect = _row_defect(values)
        if defect:
            table.dropped.append((number, defect))
            continue
        key = (values["setting"], values["run"])
        if key in first:
            earlier = table.rows[first[key]]
            if earlier is not None and earlier != values:
                table.dropped.append((numbers[first[key]], f"{key[0]} run {key[1]} differs from row {number}"))
                table.rows[first[key]] = None  # both go: neither can be trusted
            table.dropped.append((number, f"repeats {key[0]} run {key[1]} of row {numbers[first[key]]}"))
            continue
        first[key] = len(table.rows)
        table.rows.append(values)
        numbers.append(number)
    table.rows = [r for r in table.rows if r is not None]
    table.dropped.sort()
    return table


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
