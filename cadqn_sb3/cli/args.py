"""What the subcommands share: the error type, the one-line parser and argument types."""

import argparse


class CliError(Exception):
    """A bad command-line value; the message names the option and what is valid."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # noqa: D102 - argparse hook
        self.exit(2, f"{self.prog}: error: {message}\n")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


TRUST_HELP = (
    "load an SB3 .zip with SB3's full loader, which unpickles its contents and so can run code "
    "from the file: only for checkpoints you made or trust (default: off; the checkpoint is read "
    "without unpickling: JSON settings, the package's own policy classes, weights with "
    "torch.load(weights_only=True))"
)


def add_trust_checkpoint(parser: argparse.ArgumentParser) -> None:
    """The ``--trust-checkpoint`` flag of the commands that read SB3 checkpoints."""
    parser.add_argument("--trust-checkpoint", action="store_true", help=TRUST_HELP)
