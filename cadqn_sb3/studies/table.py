"""The study tables as CSV, exported from the study store
(:mod:`~cadqn_sb3.studies.store`): one row per finished run, and the summary.

Values are written as text: numbers with ``repr`` (shortest round trip, the same in every
process), ``None`` as an empty field, lists and tuples as JSON.
"""

import csv
import io
import json
from pathlib import Path

from cadqn_sb3.files import write_text


def cell(value: object) -> str:
    """One value as CSV text (see module doc)."""
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value, separators=(",", ":"))
    return repr(value) if isinstance(value, float) else str(value)


def text_row(row: dict) -> dict[str, str]:
    """A row's values as the CSV holds them (what a study's ``summarise`` reads)."""
    return {k: cell(v) for k, v in row.items()}


def write_table(path: Path, columns: list[str], rows: list[dict]) -> Path:
    """Write a whole CSV atomically (a temporary file renamed over ``path``)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    buf.write(",".join(columns) + "\n")
    writer.writerows([cell(row[c]) for c in columns] for row in rows)
    return write_text(path, buf.getvalue())


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV this module wrote (e.g. a summary, to print it)."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
