"""``cadqn evaluate``: score a policy on random game instances against the exact solvers."""

import argparse
import json
import sys
from pathlib import Path

from cadqn_sb3.cli.args import CliError, add_trust_checkpoint, int_in, policy_files, seed
from cadqn_sb3.cli.commands import SUMMARIES
from cadqn_sb3.files import check_outputs, write_text
from cadqn_sb3.training.evaluation import (
    MASKED_COUNTS,
    ROBOT_COUNTS,
    evaluate_actor,
    evaluation_report,
    load_checkpoint,
    score_table,
)

#: Most instances per setting (100 x the paper's 10,000).
MAX_EPISODES = 1_000_000
#: Most masked nodes on the 5 x 5 conflict-free grid (start and target need two).
MAX_MASKED = 23


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help=SUMMARIES["evaluate"],
        description="Play N random instances per robot count with every robot on the policy (greedy, masked) "
        "and report collision-free rate, solved rate, mean return and mean gap to the exact optimum "
        "(conflict game), or reach rate and path length over the shortest path (conflict-free game).",
    )
    p.add_argument(
        "checkpoint", type=Path, help="an SB3 .zip checkpoint or an exported policy .safetensors (or a legacy .json)"
    )
    p.add_argument(
        "--episodes",
        type=int_in(1, MAX_EPISODES),
        default=10_000,
        help=f"instances per robot count, at most {MAX_EPISODES} (default: 10000)",
    )
    p.add_argument(
        "--robots",
        type=int_in(2, 4),
        nargs="+",
        default=None,
        help="robot counts, each 2..4, conflict game only (default: 2 3 4)",
    )
    p.add_argument(
        "--masked",
        type=int_in(0, MAX_MASKED),
        nargs="+",
        default=None,
        help=f"masked nodes, each 0..{MAX_MASKED}, conflict-free game only (default: 0 2)",
    )
    p.add_argument("--seed", type=seed, default=0, help="seed of the instance draws, >= 0 (default: 0)")
    p.add_argument("--game", choices=("conflict", "conflict_free"), help="fail unless the checkpoint is for this game")
    p.add_argument("--obs-mode", choices=("paper", "extended"), help="fail unless the checkpoint reads this observation")
    p.add_argument("--json", type=Path, help="also write the report as JSON to this file")
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def load_actor(path: Path, trust: bool = False):
    """An actor for ``path``: an SB3 ``.zip`` (needs SB3; unpickled only if ``trust``) or
    an exported ``.safetensors`` policy (or a legacy ``.json``)."""
    if not path.exists():
        raise CliError(f"checkpoint not found: {path}")
    if path.suffix == ".zip":
        return load_checkpoint(path, trust=trust)[1]
    from cadqn_sb3 import portable

    return portable.load(path)


def run(args: argparse.Namespace) -> int:
    inputs = (
        [("CHECKPOINT", args.checkpoint)] if args.checkpoint.suffix == ".zip" else policy_files("CHECKPOINT", args.checkpoint)
    )
    check_outputs((("--json", args.json),), inputs)
    actor = load_actor(args.checkpoint, args.trust_checkpoint)
    if args.game and actor.game != args.game:
        raise CliError(f"{args.checkpoint} is a {actor.game} policy, not {args.game}")
    if args.obs_mode and actor.obs_mode != args.obs_mode:
        raise CliError(f"{args.checkpoint} reads the {actor.obs_mode} observation, not {args.obs_mode}")
    if actor.game == "conflict" and args.masked is not None:
        raise CliError(
            f"--masked: {args.checkpoint} is a conflict policy; --masked is for conflict-free policies (use --robots)"
        )
    if actor.game == "conflict_free" and args.robots is not None:
        raise CliError(
            f"--robots: {args.checkpoint} is a conflict-free policy (one robot); "
            "--robots is for conflict policies (use --masked)"
        )
    robots, masked = args.robots or ROBOT_COUNTS, args.masked if args.masked is not None else MASKED_COUNTS
    act = actor.act if hasattr(actor, "act") else actor
    scores = evaluate_actor(act, actor.game, args.episodes, args.seed, robots, masked)
    print(score_table(scores))
    report = evaluation_report(str(args.checkpoint), actor, args.seed, scores)
    if args.json:
        write_text(args.json, json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.json}", file=sys.stderr)
    return 0
