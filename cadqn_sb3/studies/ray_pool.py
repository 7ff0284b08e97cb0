"""Studies on Ray: Ray's drop-in ``ray.util.multiprocessing.Pool``, so the runner's pool
code is the same for a local process pool and for Ray.

``cadqn study NAME --executor ray [--address ADDR]`` runs the tasks still to do on an
existing Ray cluster (``ADDR``, e.g. ``ray://head:10001``, ``HOST:PORT`` or ``auto``) or,
without an address, on a local Ray instance with ``--workers`` CPUs. The rows come back
to the runner, which stores them exactly as for the local pool, so the table, resume after
an interruption and the exported CSV are the same (a row depends only on its task, never
on where it ran). Ray is an optional dependency (``pip install 'cadqn-sb3[cluster]'``).

Bounded waits: before Ray is asked to connect to a ``HOST:PORT`` address, a TCP connection
and then a gRPC channel (what Ray's head and its client server speak) must come up within
``CONNECT_TIMEOUT_S`` seconds each, so an address where no cluster listens (or
something else does) fails in one line instead of Ray's minutes of retries.

Workers end with the study: the pool's actors belong to the study's Ray job, which Ray
ends when the study's process does, however it ends (``kill -9`` included); a local Ray
started here shares the study's fate (its raylet and GCS end with it).
"""

import socket
from collections.abc import Callable

#: Seconds to wait for a TCP connection to a cluster address before giving up.
CONNECT_TIMEOUT_S = 10.0


def _ray():
    try:
        import ray
    except ImportError:
        raise ValueError("--executor ray needs Ray: pip install 'cadqn-sb3[cluster]' (or pip install ray)") from None
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a ``[ray://]HOST:PORT`` address; ``None`` for ``auto``/``local``."""
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep:
        return None
    if not port.isdigit() or not 0 < int(port) < 65536 or not host:
        raise ValueError(f"--address: expected auto, HOST:PORT or ray://HOST:PORT, got {address!r}")
    return host.strip("[]"), int(port)


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """``ValueError`` in one line unless a TCP connection and then a gRPC channel to the
    ``HOST:PORT`` of ``address`` come up within ``timeout`` seconds each (``auto`` is left
    to Ray, which answers at once when no local cluster runs)."""
    target = _host_port(address)
    if target is None:
        return
    try:
        socket.create_connection(target, timeout=timeout).close()
    except OSError as err:
        raise ValueError(
            f"--address: no Ray cluster answers at {address!r} ({err.strerror or err}; waited at most {timeout:g} s)"
        ) from None
    import grpc  # a dependency of Ray

    channel = grpc.insecure_channel(f"{target[0]}:{target[1]}")
    try:
        grpc.channel_ready_future(channel).result(timeout=timeout)
    except grpc.FutureTimeoutError:
        raise ValueError(
            f"--address: {address!r} accepts connections but does not speak gRPC as a Ray cluster does "
            f"(no answer in {timeout:g} s); is it the Ray head's port (default 6379) or its client port (10001)?"
        ) from None
    finally:
        channel.close()


class RayPool:
    """``ray.util.multiprocessing.Pool`` that also shuts down the Ray it started."""

    def __init__(self, pool, started_here: bool) -> None:
        self._pool, self._started_here = pool, started_here

    def imap_unordered(self, func: Callable, iterable, chunksize: int = 1):
        """As ``multiprocessing.Pool.imap_unordered``."""
        return self._pool.imap_unordered(func, iterable, chunksize)

    def terminate(self) -> None:
        """Stop the pool's actors (and Ray, if this pool started it)."""
        ray = _ray()
        try:
            self._pool.terminate()
        finally:
            if self._started_here:
                ray.shutdown()

    def join(self) -> None:
        """Nothing to wait for: :meth:`terminate` has stopped the actors."""


def ray_pool(workers: int, initializer: Callable, initargs: tuple, address: str | None) -> RayPool:
    """A Ray pool of ``workers`` actors (at most the cluster's CPUs), each set up by
    ``initializer(*initargs)``, on the cluster at ``address`` or (``None``) on a local Ray
    with ``workers`` CPUs.

    :raises ValueError: one line, if Ray is missing or the cluster cannot be reached.
    """
    ray = _ray()
    started_here = not ray.is_initialized()
    if started_here:
        if address is not None:
            check_reachable(address)
        try:
            ray.init(
                address=address,
                num_cpus=None if address else workers,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
            )
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise ValueError(f"--address: cannot connect to a Ray cluster at {address!r}: {err}") from None
    from ray.util.multiprocessing import Pool

    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        processes = min(workers, cpus) if cpus else workers  # a cluster smaller than --workers runs on all it has
        return RayPool(Pool(processes=processes, initializer=initializer, initargs=initargs), started_here)
    except BaseException:
        if started_here:
            ray.shutdown()
        raise
