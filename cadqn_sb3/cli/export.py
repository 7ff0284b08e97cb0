"""``cadqn export``: an SB3 checkpoint of a CA-DQN policy → portable policy files."""

import argparse
from pathlib import Path

from cadqn_sb3.cli.args import CliError, add_trust_checkpoint, policy_files
from cadqn_sb3.cli.commands import SUMMARIES
from cadqn_sb3.files import check_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``export`` on the ``cadqn`` subcommand parser ``sub``."""
    p = sub.add_parser(
        "export",
        help=SUMMARIES["export"],
        description="Write the policy in CHECKPOINT as POLICY.safetensors (the weights, and as its metadata the "
        "header: game, observation mode, sizes, action names, layers, provenance), which "
        "cadqn_sb3.portable runs with numpy only. The export is checked against the "
        "torch network before anything is written, and files appear only when complete. "
        "Given a policy .json of the legacy .json + .npz format instead, rewrites it as "
        "POLICY.safetensors with the same weights.",
    )
    p.add_argument(
        "checkpoint",
        type=Path,
        help="an SB3 .zip checkpoint of a CA-DQN policy (e.g. as rl-zoo writes it), or a legacy policy .json to convert",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        help="output path without suffix; writes OUTPUT.safetensors, creating folders; an "
        "existing folder means FOLDER/policy (default: 'policy' beside the checkpoint, the name the "
        "shipped policies use)",
    )
    p.add_argument(
        "--onnx",
        action="store_true",
        help="also write OUTPUT.onnx (input network_input, output raw q_values), checked with onnxruntime (default: off)",
    )
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Export (or convert) ``args.checkpoint`` and print the files written."""
    from cadqn_sb3.export.policy_export import convert_legacy, export_checkpoint, output_stem

    if args.checkpoint.suffix not in (".zip", ".json"):
        raise CliError(f"CHECKPOINT must be an SB3 .zip checkpoint (or a legacy policy .json), got {str(args.checkpoint)!r}")
    legacy = args.checkpoint.suffix == ".json"
    if legacy and args.onnx:
        raise CliError("--onnx: a legacy policy .json is converted as it is; export the checkpoint for an ONNX model")
    output = args.output if args.output is not None else args.checkpoint.with_name("policy")
    if output.is_dir():
        output = output / "policy"
    output = output_stem(output)
    suffixes = (".safetensors",) + ((".onnx",) if args.onnx else ())
    inputs = policy_files("CHECKPOINT", args.checkpoint) if legacy else [("CHECKPOINT", args.checkpoint)]
    check_outputs((("--output", output.with_name(output.name + s)) for s in suffixes), inputs)
    if legacy:
        written = convert_legacy(args.checkpoint, output)
    else:
        written = export_checkpoint(args.checkpoint, output, onnx=args.onnx, trust=args.trust_checkpoint)
    for path in (written.policy, written.onnx):
        if path is not None:
            print(f"wrote {path}")
    return 0
