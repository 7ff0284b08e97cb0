"""What the subcommands share: the error type, the one-line parser and argument types."""

import argparse
from pathlib import Path

from cadqn_sb3.core.arguments import TRUST_HELP, OneLineParser, add_trust_checkpoint

__all__ = ["TRUST_HELP", "CliError", "OneLineParser", "add_trust_checkpoint", "int_in", "policy_files", "positive_int", "seed"]


class CliError(Exception):
    """A bad command-line value; the message names the option and what is valid."""


def int_in(low: int, high: int | None = None):
    """argparse type: an integer in ``low..high`` (no upper bound if ``high`` is None)."""
    valid = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {valid}, got {text!r}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"expected {valid}, got {value}")
        return value

    parse.__name__ = f"int_in_{low}_{high}"
    return parse


#: argparse type: an integer >= 1.
positive_int = int_in(1)
#: argparse type: a seed, an integer >= 0 (numpy's generators take no negative seed).
seed = int_in(0)


def policy_files(option: str, value: str | Path | None) -> list[tuple[str, Path]]:
    """``(option, path)`` of the files a policy option reads: an exported policy's
    ``.safetensors`` file, or a legacy policy's ``.json`` header and the ``.npz`` beside it
    (none for a shipped policy's name), the inputs that
    :func:`~cadqn_sb3.files.check_outputs` keeps outputs away from."""
    from cadqn_sb3.portable.shipped import SHIPPED

    if value is None or str(value) in {p.alias for p in SHIPPED.values()}:
        return []
    path = Path(value)
    if path.suffix == ".json":
        return [(option, path), (option, path.with_suffix(".npz"))]
    return [(option, path)]
