"""Run a study: every (setting, run) task once, over a process pool, resumable.

* **Pool**: ``workers`` processes (a ``multiprocessing`` pool, forked where the platform
  can, so a caller needs no ``__main__`` guard; spawned elsewhere, which needs a picklable
  ``loader``); each loads its resources (the policies) once through ``loader`` and then
  runs tasks as they come. The pool starts before the progress bar's thread, so nothing
  but the main thread is forked.
* **Resume**: every finished task's row is appended to ``<out>/<study>.csv`` and flushed
  to disk at once. Started again with the same options, a study skips the tasks whose rows
  are there; a row cut short by a kill is dropped and redone. Each row carries
  ``config_hash``, a digest of everything the task depended on (the full mission config,
  or the policy and batch size), so resuming with other settings (say another
  ``--time-limit``) into the same folder is an error, not a silent mix.
* **One writer**: a study holds an exclusive lock (``flock``) on its output folder while it
  runs, so a second study into the same ``--out`` is refused at once instead of mixing
  rows. Rows read back to resume are checked (:func:`~cadqn_sb3.studies.table.check_table`):
  damaged or repeated rows are dropped, reported in one line by row number, and run again.
* **Workers** die with the study: they take the default ``SIGPIPE`` action (no
  ``BrokenPipeError`` traceback when the parent is gone) and, on Linux, ``SIGTERM`` when
  the parent dies.
* **Determinism**: a task's seed depends only on the study seed and the run index
  (:func:`~cadqn_sb3.studies.study.run_seed`), and when every task is done the table is
  rewritten sorted by setting (study order) and run, so the same options give the same
  CSV, interrupted or not, with any number of workers.
"""

import ctypes
import hashlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

try:
    from tqdm import tqdm
except ImportError:  # the robot-side install (numpy and scipy only): no progress bar
    tqdm = None

try:
    import fcntl
except ImportError:  # not POSIX (Windows): no folder lock
    fcntl = None

from cadqn_sb3.studies.figures import can_draw
from cadqn_sb3.studies.study import Loader, Study, Task, run_seed
from cadqn_sb3.studies.table import CheckedTable, RowAppender, check_table, read_rows, write_table

HASH_COLUMN = "config_hash"


@dataclass(frozen=True)
class StudyOutput:
    """Where a study wrote its table, summary and figure (None where matplotlib is not
    installed), and how many tasks it found done (``resumed``) and ran now (``ran``)."""

    table: Path
    summary: Path
    figure: Path | None
    resumed: int
    ran: int


def plan(study: Study, runs: int, study_seed: int) -> list[Task]:
    """Every task of the study: its settings x ``runs``, setting-major."""
    return [Task(i, s, k, run_seed(study_seed, k)) for i, s in enumerate(study.settings()) for k in range(runs)]


def task_hash(study: Study, task: Task) -> str:
    """A digest of what the task's result depends on, besides its seed."""
    return hashlib.sha256(study.describe(task.setting).encode()).hexdigest()[:16]


_WORKER: dict[str, Any] = {}


#: ``prctl`` option: the signal a process gets when its parent dies (Linux).
_PR_SET_PDEATHSIG = 1


def _init_worker(study: Study, loader: Loader, lock_fd: int | None = None) -> None:
    # Ctrl-C reaches the whole process group: the parent handles it and ends the pool
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a result sent to a parent that is gone ends the worker quietly, not in a traceback
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):
            pass
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(0)
    if lock_fd is not None:  # a forked copy of the parent's lock: only the parent holds it
        try:
            os.close(lock_fd)
        except OSError:
            pass
    _WORKER["study"], _WORKER["resources"] = study, loader()


def lock_folder(out: Path) -> int:
    """Take the exclusive lock on folder ``out`` (an open descriptor, closed to release);
    ``ValueError`` if another study holds it."""
    fd = os.open(out, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    if fcntl is None:
        return fd
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise ValueError(f"--out: another cadqn study is writing into {out}; wait for it to finish or choose another --out") from None
    return fd


def _say(message: str) -> None:
    print(f"cadqn study: {message}", file=sys.stderr)


def _recover(table: Path, checked: CheckedTable, notice: Callable[[str], None]) -> None:
    """Rewrite ``table`` with only its intact rows and report the dropped ones in one line."""
    if not checked.dropped:
        return
    shown = "; ".join(f"row {n}: {why}" for n, why in checked.dropped[:4])
    more = f"; and {len(checked.dropped) - 4} more" if len(checked.dropped) > 4 else ""
    notice(f"{table}: dropped {len(checked.dropped)} damaged or repeated row(s), to be run again ({shown}{more})")
    write_table(table, checked.columns, checked.rows)


def _execute(study: Study, resources: Any, task: Task) -> dict[str, Any]:
    """One task's table row: the key columns (study, setting, run, seed, config hash),
    then the study's columns."""
    row = {"study": study.name, "setting": task.label, "run": task.run, "seed": task.seed, HASH_COLUMN: task_hash(study, task)}
    row.update(study.run(task.setting, task.seed, resources))
    return row


def _work(task: Task) -> dict[str, Any]:
    return _execute(_WORKER["study"], _WORKER["resources"], task)


def _check_resume(study: Study, tasks: list[Task], rows: list[dict[str, str]], table: Path) -> set[tuple[str, int]]:
    """The keys of the planned tasks already done; ``ValueError`` if a finished row was
    made with another seed or other settings."""
    planned = {(t.label, t.run): t for t in tasks}
    done = set()
    for row in rows:
        key = (row["setting"], int(row["run"]))
        task = planned.get(key)
        if row["study"] != study.name:
            raise ValueError(f"--out: {table} holds study {row['study']!r}, not {study.name!r}; choose another --out")
        if task is None:
            continue
        if int(row["seed"]) != task.seed:
            raise ValueError(f"--seed: {table} was made with another study seed (run {task.run} has seed {row['seed']}, expected {task.seed}); use that --seed or another --out")
        if row[HASH_COLUMN] != task_hash(study, task):
            raise ValueError(f"--out: {table} holds {key[0]} run {task.run} made with other settings; use the same options or another --out")
        done.add(key)
    return done


def _sorted_rows(tasks: list[Task], rows: list[dict[str, str]]) -> list[dict[str, str]]:
    order = {t.label: t.index for t in tasks}
    return sorted(rows, key=lambda r: (order.get(r["setting"], len(order)), r["setting"], int(r["run"])))


def _summarise(study: Study, rows: list[dict[str, str]], table: Path) -> list[dict[str, Any]]:
    """``study.summarise`` of ``rows``; ``ValueError`` naming the first row it cannot read."""
    try:
        return study.summarise(study.settings(), rows)
    except (ValueError, KeyError, TypeError):
        for number, row in enumerate(rows, start=2):
            try:
                study.summarise(study.settings(), [row])
            except (ValueError, KeyError, TypeError) as err:
                raise ValueError(
                    f"--out: {table} row {number} ({row['setting']} run {row['run']}) holds a value that cannot be read "
                    f"({type(err).__name__}: {err}); delete that row to run it again"
                ) from None
        raise


def run_study(
    study: Study,
    runs: int,
    study_seed: int,
    out: Path,
    workers: int,
    loader: Loader,
    progress: bool = True,
    on_row: Callable[[int], None] | None = None,
    notice: Callable[[str], None] = _say,
    executor: str = "local",
    address: str | None = None,
) -> StudyOutput:
    """Run (or resume) ``study`` with ``runs`` runs per setting into folder ``out``.

    :param loader: loads the resources every task needs (called once in this process, to
        fail early, and once per worker).
    :param on_row: called with the number of rows written so far after each one
        (e.g. a progress hook; it may raise ``KeyboardInterrupt`` to stop the study).
    :param notice: reports, in one line, rows dropped from a damaged table.
    :param executor: ``local`` (a process pool of ``workers``) or ``ray``
        (:mod:`~cadqn_sb3.studies.ray_executor`; ``address`` names an existing cluster).
    :raises ValueError: one line, if another study is writing into ``out``, the table
        cannot be resumed, or it holds another study, seed or settings.
    """
    out.mkdir(parents=True, exist_ok=True)
    lock = lock_folder(out)
    try:
        return _run_locked(study, runs, study_seed, out, workers, loader, progress, on_row, notice, lock, executor, address)
    finally:
        os.close(lock)


def _run_locked(study, runs, study_seed, out, workers, loader, progress, on_row, notice, lock, executor="local", address=None) -> StudyOutput:
    table = out / f"{study.name}.csv"
    tasks = plan(study, runs, study_seed)
    try:
        checked = check_table(table)
    except ValueError as err:
        raise ValueError(f"--out: {err}") from None
    columns, rows = checked.columns, checked.rows
    done = _check_resume(study, tasks, rows, table)
    _recover(table, checked, notice)
    todo = [t for t in tasks if (t.label, t.run) not in done]
    resources = loader()
    appender: RowAppender | None = None
    written = 0
    pool = None
    if executor == "ray":
        from cadqn_sb3.studies.ray_executor import ray_rows

        results = ray_rows(study, loader, todo, _execute, address, workers) if todo else iter(())
    elif workers > 1 and len(todo) > 1:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        pool = multiprocessing.get_context(method).Pool(min(workers, len(todo)), initializer=_init_worker, initargs=(study, loader, lock if method == "fork" else None))
        results = pool.imap_unordered(_work, todo)
    else:
        results = (_execute(study, resources, t) for t in todo)
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=study.name, unit="run", disable=not progress) if tqdm else None
    try:
        for row in results:
            if appender is None:
                appender = RowAppender(table, columns or list(row))
            appender.append(row)
            written += 1
            if bar is not None:
                bar.update()
            if on_row is not None:
                on_row(written)
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
        if hasattr(results, "close"):
            results.close()  # a Ray generator: cancel what is left, shut Ray down
        if appender is not None:
            appender.close()
        if bar is not None:
            bar.close()
    columns, rows = read_rows(table)
    rows = _sorted_rows(tasks, rows)
    write_table(table, columns, rows)
    planned = {(t.label, t.run) for t in tasks}
    summary = _summarise(study, [r for r in rows if (r["setting"], int(r["run"])) in planned], table)
    summary_path = write_table(out / f"{study.name}_summary.csv", list(summary[0]) if summary else ["setting"], summary)
    figure = study.plot(summary, out / f"{study.name}.png") if can_draw() else None
    return StudyOutput(table, summary_path, figure, len(done), written)
