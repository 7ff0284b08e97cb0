"""Wall time of the paper's "mission time vs swarm size" study (13 swarm sizes x 100 runs
of 200 x 200 m missions) on this machine (the target: under 15 minutes).

Runs the study at a reduced ``--runs R`` on ``--workers`` processes (default: every
core) into a temporary folder and extrapolates to the full size: the runs of a setting
are alike, so the wall time is linear in R once the pool has started,

    T_full = T_start + (T_R - T_start) * 100 / R

with ``T_start`` the fixed cost (policy loading, rewriting the table, the summary and
the figure), measured as the wall time of a call with no task left (a second call on
the finished folder). ``--runs 100`` measures
the full study instead. The machine is shared; the figure is for this run.

    python benchmarks/study_speed.py --runs 4                    # shipped policies
    python benchmarks/study_speed.py --runs 4 --policies double  # the tests' greedy stand-in
    python benchmarks/study_speed.py --runs 100 --out DIR        # the full study, tables kept in DIR
    python benchmarks/study_speed.py --runs 5 --compare-ray      # local pool vs Ray, same run
"""

import argparse
import os
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from cadqn_sb3.runtime.policies import load_policy_pair
from cadqn_sb3.studies.catalog import STUDIES
from cadqn_sb3.studies.runner import run_study

FULL_RUNS = 100


def loader(kind: str) -> partial:
    """The shipped policies, or the tests' greedy double."""
    if kind == "double":
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
        from doubles import double_pair

        return partial(double_pair, "extended", "default")
    return partial(load_policy_pair, "extended", "default")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help=f"runs per swarm size, 1..{FULL_RUNS} (default: 4)")
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help=f"worker processes (default: {os.cpu_count()})"
    )
    parser.add_argument(
        "--policies", choices=("shipped", "double"), default="shipped", help="policies to run (default: shipped)"
    )
    parser.add_argument("--out", type=Path, default=None, help="keep the tables in this new folder (default: a temporary one)")
    parser.add_argument(
        "--compare-ray",
        action="store_true",
        help="also run the same study on a local Ray (--executor ray) and report the ratio",
    )
    args = parser.parse_args()
    if not 1 <= args.runs <= FULL_RUNS:
        parser.error(f"--runs must be 1..{FULL_RUNS}, got {args.runs}")
    study = STUDIES["time_vs_robots"]
    load = loader(args.policies)
    try:
        load()
    except ValueError as err:
        print(f"study_speed: {err} (use --policies double for the stand-in)", file=sys.stderr)
        return 2
    if args.out is not None and args.out.exists():
        parser.error(f"--out: {args.out} exists; the timing needs a new folder")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        t0 = time.perf_counter()
        output = run_study(study, args.runs, 0, out, args.workers, load, progress=True)
        t_runs = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_study(study, args.runs, 0, out, args.workers, load, progress=False)
        t_start = time.perf_counter() - t0
        summary = output.summary.read_text().splitlines()
        local_csv = output.table.read_bytes()
    n_settings = len(study.settings())
    full = t_start + (t_runs - t_start) * FULL_RUNS / args.runs
    print(f"policies: {args.policies}; {args.workers} workers on {os.cpu_count()} cores")
    print(
        f"measured: {n_settings} sizes x {args.runs} runs = {n_settings * args.runs} missions in {t_runs:.1f} s wall "
        f"({(t_runs - t_start) / (n_settings * args.runs):.2f} s per mission per pool)"
    )
    print(f"fixed cost (a call with nothing to run): T_start = {t_start:.1f} s")
    print(
        f"full study ({n_settings} x {FULL_RUNS}): "
        f"T_full = {t_start:.1f} + ({t_runs:.1f} - {t_start:.1f}) x {FULL_RUNS}/{args.runs} = {full:.0f} s "
        f"= {full / 60:.1f} min (target < 15 min)"
    )
    print("summary per swarm size:")
    print("\n".join("  " + line for line in summary))
    if args.compare_ray:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            on_ray = run_study(study, args.runs, 0, Path(tmp), args.workers, load, progress=False, executor="ray")
            t_ray = time.perf_counter() - t0
            same = on_ray.table.read_bytes() == local_csv
        print(
            f"ray: {t_ray:.1f} s wall vs local pool {t_runs:.1f} s: {t_ray / t_runs:.2f}x (target <= 1.3x); same CSV: {same}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
