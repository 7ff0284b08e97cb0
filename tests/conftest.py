"""Test-session settings, and the fixtures many test modules share."""

import os
import signal
from contextlib import contextmanager

import pytest

# One torch thread per test process (and for the subprocesses tests start): the networks
# are tiny, and pytest-xdist already runs one worker per core.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def deadline():
    """``with deadline(s): ...`` fails the test if the block takes more than ``s`` seconds,
    so a read that blocks (a FIFO, a device) fails instead of hanging the suite. SIGALRM
    interrupts a blocking ``open``/``read`` in the main thread."""

    def expired(signum, frame):
        raise TimeoutError("the call blocked past its deadline")

    @contextmanager
    def within(seconds: float):
        previous = signal.signal(signal.SIGALRM, expired)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)

    return within
