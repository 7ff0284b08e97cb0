"""Run a study: every (setting, run) task once, over a process pool, resumable.

* **Pool**: ``workers`` processes (a ``multiprocessing`` pool, forked where the platform
  can, so a caller needs no ``__main__`` guard; spawned elsewhere, which needs a picklable
  ``loader``), or with ``executor="ray"`` Ray's drop-in ``ray.util.multiprocessing.Pool``
  on a local Ray or a cluster: the same pool code either way. Each worker loads its
  resources (the policies) once through ``loader`` and then runs tasks as they come. The
  pool starts before the progress bar's thread, so nothing but the main thread is forked.
* **Store**: every finished task's row goes into ``<out>/<study>.db``
  (:mod:`~cadqn_sb3.studies.store`, SQLite), one transaction per row. Started again with
  the same options, a study skips the tasks whose rows are there; a row whose stored
  values were changed since is reported by setting and run and run again. Each row
  carries ``config_hash``, a digest of everything the task depended on (the full mission
  config, or the policy and batch size), so resuming with other settings (say another
  ``--time-limit``) into the same folder is an error, not a silent mix.
* **One writer**: a study holds an exclusive lock (``filelock``, the file
  :data:`LOCK_NAME`) on its output folder while it runs, so a second study into the same
  ``--out`` is refused at once instead of mixing rows.
* **Exports**: the table ``<out>/<study>.csv``, the summary and the figure are written
  from the store when every task is done.
* **Workers** die with the study: they take the default ``SIGPIPE`` action (no
  ``BrokenPipeError`` traceback when the parent is gone) and, on Linux, ``SIGTERM`` when
  the parent dies.
* **Determinism**: a task's seed depends only on the study seed and the run index
  (:func:`~cadqn_sb3.studies.study.run_seed`), and the table is exported sorted by setting
  (study order) and run, so the same options give the same CSV, interrupted or not, with
  any number of workers, locally or on Ray.

A study plugs in through the :class:`~cadqn_sb3.studies.study.Study` protocol alone
(settings, ``describe``, ``run``, ``summarise``, ``plot``) and a name in
:mod:`~cadqn_sb3.studies.catalog`; the runner needs nothing else.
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
except ImportError:  # the robot-side install (no tqdm): no progress bar
    tqdm = None

from filelock import FileLock, Timeout

from cadqn_sb3.studies.figures import can_draw
from cadqn_sb3.studies.store import StudyStore
from cadqn_sb3.studies.study import Loader, Study, Task, run_seed
from cadqn_sb3.studies.table import text_row, write_table

HASH_COLUMN = "config_hash"
#: The columns every study row starts with (the runner's keys).
KEY_COLUMNS = ("study", "setting", "run", "seed", HASH_COLUMN)
#: The lock file a running study holds in its output folder.
LOCK_NAME = ".cadqn-study.lock"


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


def _init_worker(study: Study, loader: Loader) -> None:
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
    _WORKER["study"], _WORKER["resources"] = study, loader()


def lock_folder(out: Path) -> FileLock:
    """Take the exclusive lock on folder ``out`` (the file :data:`LOCK_NAME` in it, through
    ``filelock``; ``release()`` it when done); ``ValueError`` if another study holds it."""
    lock = FileLock(out / LOCK_NAME)
    try:
        lock.acquire(timeout=0)
    except Timeout:
        raise ValueError(
            f"--out: another cadqn study is writing into {out}; wait for it to finish or choose another --out"
        ) from None
    except OSError as err:
        raise ValueError(f"--out: cannot lock {out} ({err.strerror or err})") from None
    return lock


def _say(message: str) -> None:
    print(f"cadqn study: {message}", file=sys.stderr)


def _execute(study: Study, resources: Any, task: Task) -> dict[str, Any]:
    """One task's table row: the key columns (study, setting, run, seed, config hash),
    then the study's columns."""
    row = {"study": study.name, "setting": task.label, "run": task.run, "seed": task.seed, HASH_COLUMN: task_hash(study, task)}
    row.update(study.run(task.setting, task.seed, resources))
    return row


def _work(task: Task) -> dict[str, Any]:
    return _execute(_WORKER["study"], _WORKER["resources"], task)


def _check_resume(study: Study, tasks: list[Task], rows: dict[tuple[str, int], dict], store: Path) -> set[tuple[str, int]]:
    """The keys of the planned tasks already done; ``ValueError`` if a finished row was
    made with another seed or other settings."""
    planned = {(t.label, t.run): t for t in tasks}
    done = set()
    for key, row in rows.items():
        task = planned.get(key)
        if task is None:
            continue
        if row["seed"] != task.seed:
            raise ValueError(
                f"--seed: {store} was made with another study seed (run {task.run} has seed {row['seed']}, expected "
                f"{task.seed}); use that --seed or another --out"
            )
        if row[HASH_COLUMN] != task_hash(study, task):
            raise ValueError(
                f"--out: {store} holds {key[0]} run {task.run} made with other settings; use the same options or another --out"
            )
        done.add(key)
    return done


def _export(study: Study, tasks: list[Task], rows: dict[tuple[str, int], dict], out: Path) -> tuple[Path, Path, Path | None]:
    """Write the table (every stored row, sorted by setting in study order, then run), the
    summary of the planned rows and the figure (none without matplotlib); their paths."""
    order = {t.label: t.index for t in tasks}
    ordered = [rows[k] for k in sorted(rows, key=lambda k: (order.get(k[0], len(order)), k[0], k[1]))]
    columns = list(ordered[0]) if ordered else list(KEY_COLUMNS)
    if any(list(row) != columns for row in ordered):
        raise ValueError(
            f"--out: {out} holds rows with other columns than this version's (made by another version?); use another --out"
        )
    table = write_table(out / f"{study.name}.csv", columns, ordered)
    planned = [text_row(rows[t.label, t.run]) for t in tasks if (t.label, t.run) in rows]
    summary = study.summarise(study.settings(), planned)
    summary_path = write_table(out / f"{study.name}_summary.csv", list(summary[0]) if summary else ["setting"], summary)
    return table, summary_path, study.plot(summary, out / f"{study.name}.png") if can_draw() else None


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
    :param notice: reports, in one line, stored rows found changed (run again).
    :param executor: ``local`` (a process pool of ``workers``) or ``ray`` (Ray's pool of
        ``workers``, :mod:`~cadqn_sb3.studies.ray_pool`; ``address`` names an existing
        cluster).
    :raises ValueError: one line, if another study is writing into ``out``, the table
        cannot be resumed, or it holds another study, seed or settings.
    """
    out.mkdir(parents=True, exist_ok=True)
    lock = lock_folder(out)
    try:
        store = _open_store(study, out)
        try:
            return _run_locked(
                study, runs, study_seed, out, workers, loader, progress, on_row, notice, store, executor, address
            )
        finally:
            store.close()
    finally:
        lock.release()


def _open_store(study: Study, out: Path) -> StudyStore:
    """The study's store in ``out``; ``ValueError`` if a table is there without one (the
    CSV alone cannot be resumed from: it is an export)."""
    path, table = out / f"{study.name}.db", out / f"{study.name}.csv"
    if not path.exists() and table.exists():
        raise ValueError(
            f"--out: {table} exists without its study store {path.name} (made by an older version, or the store "
            "was removed); move the CSV away or choose another --out"
        )
    try:
        return StudyStore(path, study.name)
    except ValueError as err:
        raise ValueError(f"--out: {err}") from None


def _pool(executor: str, workers: int, tasks: int, initargs: tuple, address: str | None):
    """A pool of study workers, each set up by :func:`_init_worker`: a
    ``multiprocessing`` pool (forked where the platform can) or Ray's drop-in
    ``ray.util.multiprocessing.Pool`` (:mod:`~cadqn_sb3.studies.ray_pool`)."""
    if executor == "ray":
        from cadqn_sb3.studies.ray_pool import ray_pool

        return ray_pool(workers, _init_worker, initargs, address)
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    return multiprocessing.get_context(method).Pool(min(workers, tasks), initializer=_init_worker, initargs=initargs)


def _run_locked(
    study, runs, study_seed, out, workers, loader, progress, on_row, notice, store, executor, address
) -> StudyOutput:
    tasks = plan(study, runs, study_seed)
    rows = store.rows(notice)
    done = _check_resume(study, tasks, rows, store.path)
    todo = [t for t in tasks if (t.label, t.run) not in done]
    resources = loader()
    written = 0
    pool = None
    if todo and (executor == "ray" or (workers > 1 and len(todo) > 1)):
        pool = _pool(executor, workers, len(todo), (study, loader), address)
        results = pool.imap_unordered(_work, todo)
    else:
        results = (_execute(study, resources, t) for t in todo)
    bar = (
        tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=study.name, unit="run", disable=not progress)
        if tqdm
        else None
    )
    try:
        for row in results:
            rows[row["setting"], row["run"]] = store.add(row)
            written += 1
            if bar is not None:
                bar.update()
            if on_row is not None:
                on_row(written)
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
        if bar is not None:
            bar.close()
    table, summary, figure = _export(study, tasks, rows, out)
    return StudyOutput(table, summary, figure, len(done), written)
