"""Studies on a Ray cluster: the same tasks as the local pool, run as Ray tasks.

``cadqn study NAME --executor ray [--address ADDR]`` hands the tasks still to run to an
existing Ray cluster (``ADDR``, e.g. ``ray://head:10001`` or ``auto``) or, without an
address, to a local Ray instance on this machine's cores. Each Ray task runs a batch of
study tasks with the resources loaded once for the batch, and returns their rows; the
runner writes the rows as they come back, exactly as it does for the local pool, so the
table, resume after an interruption and the final sorted CSV are the same (the rows'
contents depend only on the task, never on where it ran). Ray is an optional dependency
(``pip install 'cadqn-sb3[cluster]'``).
"""

from collections.abc import Iterator
from typing import Any

from cadqn_sb3.studies.study import Loader, Study, Task

#: Study tasks per Ray task: enough to amortise a task's scheduling and the policies'
#: loading, few enough that an interruption loses little and the cores stay busy.
BATCH = 8


def _ray():
    try:
        import ray
    except ImportError:
        raise ValueError("--executor ray needs Ray: pip install 'cadqn-sb3[cluster]' (or pip install ray)") from None
    return ray


def ray_rows(study: Study, loader: Loader, tasks: list[Task], execute, address: str | None, workers: int) -> Iterator[dict[str, Any]]:
    """Rows of ``tasks``, in completion order, computed by Ray tasks (``execute(study,
    resources, task)`` is the runner's own row function). Connects to ``address`` (None:
    starts a local Ray with ``workers`` CPUs) and shuts Ray down when done."""
    ray = _ray()
    started_here = not ray.is_initialized()
    if started_here:
        try:
            ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise ValueError(f"--address: cannot connect to a Ray cluster at {address!r}: {err}") from None

    @ray.remote
    def run_batch(batch: list[Task]) -> list[dict[str, Any]]:
        resources = loader()
        return [execute(study, resources, task) for task in batch]

    pending = [run_batch.remote(tasks[i:i + BATCH]) for i in range(0, len(tasks), BATCH)]
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield from ray.get(ready[0])
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()
