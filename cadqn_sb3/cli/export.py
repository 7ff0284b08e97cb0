"""``cadqn export``: an SB3 checkpoint of a CA-DQN policy → portable policy files."""

import argparse
from pathlib import Path

from cadqn_sb3.cli.args import CliError, add_trust_checkpoint
from cadqn_sb3.cli.commands import SUMMARIES
from cadqn_sb3.files import check_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``export`` on the ``cadqn`` subcommand parser ``sub``."""
    p = sub.add_parser(
        "export",
        help=SUMMARIES["export"],
        description="Write the policy in CHECKPOINT as POLICY.json (header: game, observation mode, sizes, "
        "action names, layers, provenance, weights hash) and POLICY.npz (weights), which "
        "cadqn_sb3.portable runs with numpy only. The export is checked against the "
        "torch network before anything is written, and files appear only when complete.",
    )
    p.add_argument("checkpoint", type=Path, help="an SB3 .zip checkpoint of a CA-DQN policy (e.g. as rl-zoo writes it)")
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        help="output path without suffix; writes OUTPUT.json and OUTPUT.npz, creating folders; an "
        "existing folder means FOLDER/policy (default: 'policy' beside the checkpoint, the name the "
        "shipped policies use)",
    )
    p.add_argument(
        "--onnx",
        action="store_true",
        help="also write OUTPUT.onnx (input network_input, output raw q_values), checked with onnxruntime "
        "(default: off)",
    )
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Export ``args.checkpoint`` and print the files written."""
    from cadqn_sb3.export.policy_export import export_checkpoint

    if args.checkpoint.suffix != ".zip":
        raise CliError(f"CHECKPOINT must be an SB3 .zip checkpoint, got {str(args.checkpoint)!r}")
    output = args.output if args.output is not None else args.checkpoint.with_name("policy")
    if output.is_dir():
        output = output / "policy"
    if output.suffix in (".json", ".npz", ".onnx"):
        output = output.with_suffix("")
    suffixes = (".json", ".npz") + ((".onnx",) if args.onnx else ())
    check_outputs((("--output", output.with_name(output.name + s)) for s in suffixes), (("CHECKPOINT", args.checkpoint),))
    written = export_checkpoint(args.checkpoint, output, onnx=args.onnx, trust=args.trust_checkpoint)
    for path in (written.header, written.weights, written.onnx):
        if path is not None:
            print(f"wrote {path}")
    return 0
