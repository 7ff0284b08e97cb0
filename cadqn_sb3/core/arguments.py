"""Command-line pieces every command of the package shares, the ``cadqn`` subcommands
and the ``python -m`` modules alike: the one-line parser and the trust flag."""

import argparse


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # argparse hook
        self.exit(2, f"{self.prog}: error: {message}\n")


#: The help of ``--trust-checkpoint``.
TRUST_HELP = (
    "load an SB3 .zip with SB3's full loader, which unpickles its contents and so can run code "
    "from the file: only for checkpoints you made or trust (default: off; the checkpoint is read "
    "without unpickling: JSON settings, the package's own policy classes, weights with "
    "torch.load(weights_only=True))"
)


def add_trust_checkpoint(parser: argparse.ArgumentParser) -> None:
    """The ``--trust-checkpoint`` flag of the commands that read SB3 checkpoints."""
    parser.add_argument("--trust-checkpoint", action="store_true", help=TRUST_HELP)
