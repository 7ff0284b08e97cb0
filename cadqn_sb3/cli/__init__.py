"""The cadqn command: what rl-zoo does not do (evaluate, export, mission, study, games).

A plain dispatcher: each subcommand is a module of this package with
``add_parser(subparsers)`` and a handler that returns an exit code. Bad input raises
:class:`CliError` (or ``ValueError`` from the library, ``OSError`` from a file), which
prints one line and exits 2.
"""

import argparse
import importlib
import sys
from collections.abc import Sequence

from cadqn_sb3 import __version__
from cadqn_sb3.cli.args import CliError, OneLineParser, positive_int

__all__ = ["CliError", "build_parser", "main", "positive_int"]

#: The subcommand modules, in the order ``--help`` lists them.
SUBCOMMANDS = ("evaluate", "export", "games", "mission", "study")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="cadqn", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"cadqn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in SUBCOMMANDS:
        importlib.import_module(f"cadqn_sb3.cli.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except (CliError, ValueError, OSError) as err:  # OSError: a file that cannot be read or written
        print(f"cadqn {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cadqn {args.command}: interrupted", file=sys.stderr)
        return 130
