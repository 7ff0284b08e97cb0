"""The study store: every finished run's row in one SQLite file, ``<out>/<study>.db``
(the standard library's ``sqlite3``), each written in its own transaction, so an
interrupted study (Ctrl-C, ``kill -9``, a power cut) keeps every row it finished and never
half of one. The CSV table, the summary and the figure are exported from it.

A row is stored as the JSON text of its values (the same text in every process) beside the
SHA-256 of that text. A row whose stored text was changed afterwards (a value edited, text
put in a number's place) no longer matches its checksum: ``StudyStore.rows`` reports
it by setting and run, deletes it, and the runner runs it again; it is never kept.

Schema (``PRAGMA user_version`` = ``SCHEMA_VERSION``)::

    meta(key TEXT PRIMARY KEY, value TEXT)        -- 'study': the study's name
    runs(setting TEXT, run INTEGER, row TEXT, sha256 TEXT, PRIMARY KEY (setting, run))
"""

import hashlib
import json
import sqlite3
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    setting TEXT NOT NULL, run INTEGER NOT NULL, row TEXT NOT NULL, sha256 TEXT NOT NULL,
    PRIMARY KEY (setting, run)
);
"""


def encode_row(row: dict[str, Any]) -> str:
    """The canonical JSON text of a row (keys in the row's order; floats as their shortest
    round trip, NaN and infinities included)."""
    return json.dumps(row, separators=(",", ":"), default=_plain)


def _plain(value: Any) -> Any:
    """A numpy scalar or array as the Python value JSON can write."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"a study row value must be JSON-serialisable, got {type(value).__name__}")


def checksum(text: str) -> str:
    """Hex SHA-256 of a stored row's text."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class StudyStore:
    """The rows of one study in ``path`` (created if missing).

    :param path: the SQLite file, ``<out>/<study>.db``.
    :param study: the study's name; a store of another study is refused.
    :raises ValueError: one line naming the file, if it is not a regular file, not a
        SQLite database, not a study store of this version or holds another study.
    """

    def __init__(self, path: Path, study: str) -> None:
        self.path = path
        if path.exists() and not stat.S_ISREG(path.stat().st_mode):
            raise ValueError(f"{path} is not a regular file; move it away or choose another --out")
        try:
            self._db = sqlite3.connect(path)
        except sqlite3.Error as err:
            raise ValueError(f"cannot open the study store {path}: {err}") from None
        try:
            with self._errors():
                self._open(study)
        except ValueError:
            self._db.close()
            raise

    @contextmanager
    def _errors(self) -> Iterator[None]:
        """Any SQLite error (not a database, a damaged one, a full disk) as one line naming the file."""
        try:
            yield
        except sqlite3.Error as err:
            raise ValueError(
                f"{self.path} is not a usable study store ({err}); move it away or choose another --out"
            ) from None

    def _open(self, study: str) -> None:
        self._db.execute("PRAGMA synchronous = FULL")
        version = self._db.execute("PRAGMA user_version").fetchone()[0]
        if version not in (0, SCHEMA_VERSION):
            raise ValueError(f"{self.path} is a study store of schema {version}, not {SCHEMA_VERSION}; use another --out")
        if version == 0:
            self._db.executescript(_SCHEMA)
            self._db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
        with self._db:
            self._db.execute("INSERT OR IGNORE INTO meta VALUES ('study', ?)", (study,))
        stored = self._db.execute("SELECT value FROM meta WHERE key = 'study'").fetchone()[0]
        if stored != study:
            raise ValueError(f"{self.path} holds study {stored!r}, not {study!r}; choose another --out")

    def rows(self, notice: Callable[[str], None]) -> dict[tuple[str, int], dict[str, Any]]:
        """The intact rows by ``(setting, run)``, in storage order. Rows whose text no
        longer matches its checksum or its key are deleted and reported through ``notice``
        in one line, by setting and run."""
        intact, edited = {}, []
        with self._errors():
            stored = self._db.execute("SELECT setting, run, row, sha256 FROM runs ORDER BY rowid").fetchall()
        for setting, run, text, digest in stored:
            row = _decode(text) if isinstance(text, str) and checksum(text) == digest else None
            if row is None or row.get("setting") != setting or row.get("run") != run:
                edited.append((setting, run))
                continue
            intact[(setting, run)] = row
        if edited:
            with self._errors(), self._db:  # one transaction, committed or rolled back
                self._db.executemany("DELETE FROM runs WHERE setting IS ? AND run IS ?", edited)
            shown = "; ".join(f"{s} run {r}" for s, r in edited[:4]) + (
                f"; and {len(edited) - 4} more" if len(edited) > 4 else ""
            )
            notice(
                f"{self.path}: {len(edited)} row(s) changed after they were stored (checksum mismatch), to be run again: "
                f"{shown}"
            )
        return intact

    def add(self, row: dict[str, Any]) -> dict[str, Any]:
        """Store one finished run's row (keys ``setting`` and ``run`` among its columns), in
        its own transaction, on disk when this returns; returns the row as stored (what
        :meth:`rows` gives back on resume, so an export never depends on which it was)."""
        text = encode_row(row)
        with self._errors(), self._db:  # one transaction, committed or rolled back
            self._db.execute(
                "INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?)", (row["setting"], row["run"], text, checksum(text))
            )
        return json.loads(text)

    def close(self) -> None:
        """Close the database."""
        self._db.close()


def _decode(text: str) -> dict[str, Any] | None:
    try:
        row = json.loads(text)
    except ValueError:
        return None
    return row if isinstance(row, dict) else None
