"""Test-session settings."""

import os

# One torch thread per test process (and for the subprocesses tests start): the networks
# are tiny, and pytest-xdist already runs one worker per core.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
