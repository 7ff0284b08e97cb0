"""The cadqn command: what rl-zoo does not do (evaluate, export, mission, study, games).

A plain dispatcher: each subcommand is a module of this package with
``add_parser(subparsers)`` and a handler that returns an exit code, imported only when it
is the one chosen, so ``cadqn --help``, ``mission`` and ``study`` start on the robot-side
install (numpy, scipy, safetensors and filelock) and a command that needs what is not installed there says so in
one line. Bad input raises :class:`CliError` (or ``ValueError`` from the library,
``OSError`` from a file), which prints one line and exits 2.
"""

import argparse
import importlib
import sys
from collections.abc import Sequence

from cadqn_sb3 import __version__
from cadqn_sb3.cli.args import CliError, OneLineParser, positive_int
from cadqn_sb3.cli.commands import SUMMARIES

__all__ = ["CliError", "build_parser", "main", "positive_int"]


class MissingDependency(Exception):
    """A subcommand needs a package this install does not have."""


def _needs(command: str, err: ModuleNotFoundError) -> MissingDependency:
    """The one-line refusal of ``command``, which needs the module ``err`` did not find;
    an error of the package itself (a module of cadqn_sb3 missing) is raised as it is."""
    if err.name is None or err.name.split(".")[0] == "cadqn_sb3":
        raise err
    return MissingDependency(
        f"cadqn {command}: error: needs {err.name.split('.')[0]}, which is not installed here (the robot-side "
        "install, numpy, scipy, safetensors and filelock, runs mission and study); install cadqn-sb3 with its dependencies "
        f"for {command}"
    )


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The ``cadqn`` parser; only the subcommand ``argv`` chooses (its first word) is
    imported and given its options, the others are listed by their summary.

    :raises MissingDependency: if the chosen subcommand's module needs a missing package.
    """
    parser = OneLineParser(prog="cadqn", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"cadqn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    chosen = argv[0] if argv else None
    for name, summary in SUMMARIES.items():
        if name != chosen:
            sub.add_parser(name, help=summary)
            continue
        try:
            module = importlib.import_module(f"cadqn_sb3.cli.{name}")
        except ModuleNotFoundError as err:
            raise _needs(name, err) from None
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser(argv)
    except MissingDependency as err:
        print(err, file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except (CliError, ValueError, OSError) as err:  # OSError: a file that cannot be read or written
        print(f"cadqn {args.command}: error: {err}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as err:  # an option that needs a package this install lacks (--png: matplotlib)
        print(_needs(args.command, err), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cadqn {args.command}: interrupted", file=sys.stderr)
        return 130
