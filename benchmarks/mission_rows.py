"""What the row-per-(variant, swarm size) benchmarks share (``goal_oracle.py``,
``pursuit_delays.py``): their options and a process pool that runs every row's missions."""

import argparse
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor


def row_options(description: str) -> argparse.Namespace:
    """``--seeds``, ``--robots`` and ``--workers``, parsed and checked (exit 2 on a bad value)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--seeds", type=int, default=20, help="missions per row (seeds 0..N-1; default 20)")
    p.add_argument("--robots", type=int, nargs="+", default=[3, 6, 15], help="swarm sizes (default: 3 6 15)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    args = p.parse_args()
    if args.seeds < 1 or args.workers < 1 or min(args.robots) < 1:
        p.error("--seeds, --workers and every --robots value must be >= 1")
    return args


def run_rows(one: Callable[[tuple], dict], rows: list[tuple[str, int]], seeds: int, workers: int) -> list[list[dict]]:
    """``one((variant, robots, seed))`` for every row's seeds 0..``seeds``-1, on ``workers``
    processes; each row's results, in seed order."""
    with ProcessPoolExecutor(workers) as pool:
        results = list(pool.map(one, [(variant, n, seed) for variant, n in rows for seed in range(seeds)]))
    return [results[i * seeds : (i + 1) * seeds] for i in range(len(rows))]
