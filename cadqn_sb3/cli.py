"""The cadqn command: what rl-zoo does not do (evaluate, export, mission, study, games).

Each subcommand lives in the module that owns its concept and registers itself here
through ``add_parser(subparsers)``; it returns an exit code. Bad input raises
:class:`CliError` (or ``ValueError`` from the library), which prints one line and exits 2.
"""

import argparse
import importlib
import sys
from collections.abc import Sequence

#: Modules that provide a subcommand, in the order ``--help`` lists them.
SUBCOMMAND_MODULES = (
    "cadqn_sb3.training.evaluate_cli",
    "cadqn_sb3.export.export_cli",
    "cadqn_sb3.envs.games_cli",
    "cadqn_sb3.runtime.mission_cli",
    "cadqn_sb3.studies.study_cli",
)


class CliError(Exception):
    """A bad command-line value; the message names the option and what is valid."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # noqa: D102 - argparse hook
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="cadqn", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except (CliError, ValueError, FileNotFoundError) as err:
        print(f"cadqn {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cadqn {args.command}: interrupted", file=sys.stderr)
        return 130


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


if __name__ == "__main__":
    # Run the imported module's main, so that `python -m cadqn_sb3.cli` and the
    # subcommand modules share one CliError class (not __main__.CliError).
    from cadqn_sb3 import cli

    sys.exit(cli.main())
