"""``cadqn study NAME``: regenerate one of the paper's studies as CSV tables and a PNG figure.

Writes ``OUT/NAME.csv`` (one row per mission or batch of conflict cases: seed, settings,
results), ``OUT/NAME_summary.csv`` (per setting: mean, std, % complete) and
``OUT/NAME.png`` (mean +- std, like the paper's figure). Paper-size by default; ``--runs``
shrinks it. Runs are spread over ``--workers`` processes; an interrupted study (Ctrl-C,
kill) resumes where it stopped when the same command is run again.
"""

import argparse
import os
from dataclasses import replace
from functools import partial
from pathlib import Path

from cadqn_sb3.cli.args import CliError, int_in, positive_int, seed
from cadqn_sb3.cli.commands import SUMMARIES
from cadqn_sb3.cli.mission import name_option
from cadqn_sb3.files import check_output_folder
from cadqn_sb3.portable.shipped import aliases
from cadqn_sb3.runtime.policies import DecisionPolicy, load_policy, load_policy_pair
from cadqn_sb3.studies.catalog import STUDIES
from cadqn_sb3.studies.config_sweep import ConfigSweep
from cadqn_sb3.studies.conflict_study import CASES_PER_RUN, ConflictStudy
from cadqn_sb3.studies.mission_study import MissionStudy
from cadqn_sb3.studies.runner import run_study
from cadqn_sb3.studies.study import Study
from cadqn_sb3.studies.table import read_rows

#: Most runs per setting (100 x the paper's 100) and worker processes.
MAX_RUNS = 10_000
MAX_WORKERS = 64
#: How a worker loads the mission studies' policies (a picklable function; tests swap it).
mission_policies = load_policy_pair


def conflict_policies(specs: tuple[str, ...]) -> dict[str, DecisionPolicy]:
    """The conflict policies of the collision study, by their ``--conflict-policy`` spec."""
    out = {}
    for spec in specs:
        out[spec] = load_policy(spec, "conflict", "--conflict-policy")
    return out


def _listing() -> str:
    lines = ["studies (paper setting and result):"]
    for s in STUDIES.values():
        lines.append(f"  {s.name:<21} {s.paper}; default --runs {s.default_runs}")
    lines.append(f"conflict_collisions: one run is a batch of {CASES_PER_RUN} random cases.")
    return "\n".join(lines)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``cadqn study``."""
    p = sub.add_parser(
        "study",
        help=SUMMARIES["study"],
        description=__doc__.splitlines()[0].split(": ", 1)[1],
        epilog=_listing(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", choices=sorted(STUDIES), metavar="NAME", help=f"the study: {', '.join(STUDIES)}")
    p.add_argument(
        "--runs",
        type=int_in(1, MAX_RUNS),
        default=None,
        metavar="N",
        help=f"runs per setting (default: the paper's count, listed below; at most {MAX_RUNS})",
    )
    p.add_argument(
        "--robots",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="N",
        help="swarm sizes to sweep, or the one swarm size of mrt_share / sensing_radius, or the robot counts "
        "(2..4) of conflict_collisions (default: the paper's: 3..15, 6, 2 3 4)",
    )
    p.add_argument(
        "--seed",
        type=seed,
        default=0,
        help="study seed, >= 0; run k of every setting uses the mission seed drawn from (seed, k) (default: 0)",
    )
    p.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="where the missions run: local (a process pool of --workers) or ray (Ray tasks; needs the [cluster] extra) "
        "(default: local)",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --executor ray: the Ray cluster to use, e.g. auto or ray://HEAD:10001 "
        "(default: a local Ray on --workers CPUs)",
    )
    p.add_argument(
        "--workers",
        type=int_in(1, MAX_WORKERS),
        default=min(os.cpu_count() or 1, MAX_WORKERS),
        metavar="N",
        help=f"worker processes (default: {min(os.cpu_count() or 1, MAX_WORKERS)}, the machine's cores; "
        f"at most {MAX_WORKERS})",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/studies"),
        metavar="DIR",
        help="folder for the CSV tables and the PNG (default: out/studies)",
    )
    p.add_argument(
        "--targets", type=positive_int, default=None, metavar="M", help="targets per mission (default: the study's, 15)"
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="mission time limit, s (default: the study's: 1200 at 200x200 m, 600 or 300 at 90x90 m)",
    )
    p.add_argument(
        "--area",
        type=float,
        nargs=2,
        metavar=("W", "H"),
        default=None,
        help="search area width and height, m (default: the study's, 200 200 or 90 90)",
    )
    p.add_argument(
        "--conflict-policy",
        default=None,
        metavar="paper|extended|PATH",
        help="conflict policy: shipped (paper, extended, paper-dqn) or an exported .json "
        "(default: extended; conflict_collisions: paper and extended)",
    )
    p.add_argument(
        "--free-policy",
        default="default",
        metavar="default|PATH",
        help="conflict-free policy: the shipped one or an exported .json (default: default)",
    )
    p.add_argument(
        "--configs",
        type=int_in(1, 100_000),
        default=None,
        metavar="N",
        help="config_sweep: random configurations to draw, refused ones included (default: 200)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a bar on stderr)")
    p.set_defaults(handler=run)


def _mission_study(study: MissionStudy, args: argparse.Namespace) -> MissionStudy:
    overrides = {k: v for k, v in (("n_targets", args.targets), ("time_limit", args.time_limit)) if v is not None}
    if args.area is not None:
        overrides["area"] = tuple(args.area)
    axes = dict(study.axes_values)
    if args.robots is not None:
        if "n_robots" in axes:
            axes["n_robots"] = tuple(args.robots)
        elif len(args.robots) == 1:
            overrides["n_robots"] = args.robots[0]
        else:
            raise CliError(f"--robots: {study.name} runs one swarm size, got {len(args.robots)} values")
    try:
        study = replace(study, base=replace(study.base, **overrides), axes_values=axes)
        for setting in study.settings():
            study.config(setting)
    except ValueError as err:
        raise CliError(name_option(str(err))) from None
    return study


def _conflict_study(study: ConflictStudy, args: argparse.Namespace) -> ConflictStudy:
    for option, value in (("--targets", args.targets), ("--time-limit", args.time_limit), ("--area", args.area)):
        if value is not None:
            raise CliError(f"{option}: {study.name} plays conflict cases on the 2x2 board, not missions; drop {option}")
    if args.robots is not None and not set(args.robots) <= {2, 3, 4}:
        raise CliError(f"--robots: the conflict board holds 2, 3 or 4 robots, got {' '.join(map(str, args.robots))}")
    return replace(
        study,
        policies=study.policies if args.conflict_policy is None else (args.conflict_policy,),
        robot_counts=study.robot_counts if args.robots is None else tuple(args.robots),
    )


def _config_sweep(study: ConfigSweep, args: argparse.Namespace) -> ConfigSweep:
    for option, value in (
        ("--robots", args.robots),
        ("--targets", args.targets),
        ("--time-limit", args.time_limit),
        ("--area", args.area),
    ):
        if value is not None:
            raise CliError(f"{option}: {study.name} draws every setting of each configuration itself; drop {option}")
    return replace(study, n_configs=args.configs if args.configs is not None else study.n_configs)


def configure(args: argparse.Namespace) -> tuple[Study, partial]:
    """The study the options describe and the loader of its policies; ``CliError`` naming
    the option if a value is invalid."""
    study = STUDIES[args.name]
    if isinstance(study, ConflictStudy):
        study = _conflict_study(study, args)
        return study, partial(conflict_policies, study.policies)
    if args.configs is not None and not isinstance(study, ConfigSweep):
        raise CliError(f"--configs: only config_sweep draws configurations; drop --configs for {study.name}")
    if isinstance(study, ConfigSweep):
        study = _config_sweep(study, args)
    elif (
        args.conflict_policy is not None
        and args.conflict_policy not in aliases("conflict")
        and not Path(args.conflict_policy).exists()
    ):
        raise CliError(f"--conflict-policy: expected paper, extended or an existing policy path, got {args.conflict_policy!r}")
    if not isinstance(study, ConfigSweep):
        study = _mission_study(study, args)
    return study, partial(mission_policies, args.conflict_policy or "extended", args.free_policy)


def _short(text: str) -> str:
    """A summary value for the terminal: numbers to 4 significant digits."""
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text


def run(args: argparse.Namespace) -> int:
    """Handler of ``cadqn study``."""
    check_output_folder(args.out, "--out")
    study, loader = configure(args)
    runs = args.runs or study.default_runs
    if args.address is not None and args.executor != "ray":
        raise CliError("--address: only with --executor ray")
    if args.address is not None:
        from cadqn_sb3.studies.ray_pool import check_reachable

        check_reachable(args.address)  # before any file is written
    output = run_study(
        study,
        runs,
        args.seed,
        args.out,
        args.workers,
        loader,
        progress=not args.no_progress,
        executor=args.executor,
        address=args.address,
    )
    print(f"{study.name}: {output.ran} runs now, {output.resumed} found done; {runs} runs per setting, seed {args.seed}")
    for row in read_rows(output.summary):
        print("  " + ", ".join(f"{k}={_short(v)}" for k, v in row.items()))
    for path in (output.table, output.summary, output.figure):
        print(f"wrote {path}" if path is not None else f"no {study.name}.png: matplotlib is not installed")
    return 0
