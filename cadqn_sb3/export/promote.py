"""Ship the policies a ``make train`` run packaged: show what changes, then copy them.

``python -m cadqn_sb3.export.promote RUN`` (``make promote RUN=...``) prints, for every
policy in ``RUN/pretrained/``, its evaluation beside the shipped one (``evaluation.json``,
score by score) and whether the weights differ, then copies the policy's files into
the package's ``pretrained/`` (and ``RUN/figures/`` into ``docs/figures/``), rewriting
the rl-zoo layout. ``--dry-run`` only prints.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cadqn_sb3.export.pretrained import write_zoo_entry
from cadqn_sb3.files import write_bytes
from cadqn_sb3.portable.format import read_policy_file
from cadqn_sb3.portable.shipped import PRETRAINED_DIR, SHIPPED

#: The files of a packaged policy folder, all copied on promotion.
POLICY_FILES = (
    "model.zip",
    "config.yml",
    "args.yml",
    "training_curve.png",
    "evaluation.json",
    "evaluation.txt",
    "policy.safetensors",
    "policy.onnx",
    "provenance.json",
    "README.md",
)
#: Where the repository keeps the training curves the docs show.
FIGURES_DIR = PRETRAINED_DIR.parent.parent / "docs" / "figures"


def _scores(path: Path) -> dict[str, float]:
    """``evaluation.json``'s scores as ``"<row> <score>" -> value`` (empty if missing)."""
    if not path.is_file():
        return {}
    scores = {}
    for row in json.loads(path.read_text())["scores"]:
        index = "n_robots" if "n_robots" in row else "n_masked"
        where = f"{row[index]} {'robots' if index == 'n_robots' else 'masked'}"
        scores |= {f"{where} {key}": value for key, value in row.items() if key not in (index, "episodes")}
    return scores


def evaluation_diff(old: Path, new: Path) -> list[str]:
    """Lines comparing the policy folders ``old`` (shipped) and ``new`` (the run's):
    every score of ``evaluation.json``, old -> new, and whether the weights changed."""
    before, after = _scores(old / "evaluation.json"), _scores(new / "evaluation.json")
    lines = []
    for key in sorted(set(before) | set(after), key=lambda k: (k.split()[0], k)):
        a, b = before.get(key), after.get(key)
        mark = "  " if a == b else "* "
        lines.append(f"{mark}{key:<34} {'-' if a is None else f'{a:.5f}':>9} -> {'-' if b is None else f'{b:.5f}':>9}")
    lines.append(f"  weights (policy.safetensors): {weights_diff(old / 'policy.safetensors', new / 'policy.safetensors')}")
    return lines


def weights_diff(old: Path, new: Path) -> str:
    """``"identical"`` if the two policy files hold the same arrays bit for bit (their
    metadata, the provenance, may differ), else how they differ."""
    if not old.is_file():
        return "new"
    (_, a), (_, b) = read_policy_file(old), read_policy_file(new)
    if sorted(a) != sorted(b) or any(a[k].shape != b[k].shape for k in a):
        return "differ (other arrays)"
    largest = max(float(np.max(np.abs(a[k].astype(np.float64) - b[k]), initial=0.0)) for k in a)
    same = all(a[k].tobytes() == b[k].tobytes() for k in a)
    return "identical" if same else f"differ (largest difference {largest:.3g})"


def promote(run: Path, dest: Path = PRETRAINED_DIR, figures: Path | None = FIGURES_DIR, dry_run: bool = False) -> list[str]:
    """Print the evaluation diff of every policy ``run/pretrained`` holds and, unless
    ``dry_run``, copy them into ``dest``; the policies' names.

    :raises FileNotFoundError: if the run packaged no policy or a policy lacks a file.
    """
    names = [name for name in SHIPPED if (run / "pretrained" / name).is_dir()]
    if not names:
        raise FileNotFoundError(f"no packaged policy in {run / 'pretrained'} (valid run: a make train folder)")
    for name in names:
        src = run / "pretrained" / name
        missing = [f for f in POLICY_FILES if not (src / f).is_file()]
        if missing:
            raise FileNotFoundError(f"{src} lacks {missing}: its packaging did not finish")
        print(f"{name}: shipped -> {src}")
        print("\n".join(evaluation_diff(dest / name, src)))
    if dry_run:
        return names
    for name in names:
        for f in POLICY_FILES:
            write_bytes(dest / name / f, (run / "pretrained" / name / f).read_bytes())
        write_zoo_entry(name, dest)
        curve = run / "figures" / f"training_curve_{name}.png"
        if figures is not None and curve.is_file():
            write_bytes(figures / curve.name, curve.read_bytes())
    print(f"promoted {', '.join(names)} into {dest}")
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cadqn_sb3.export.promote", description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a make train run folder (holding pretrained/ and figures/)")
    parser.add_argument("--dry-run", action="store_true", help="only print the evaluation diff")
    args = parser.parse_args(argv)
    try:
        promote(args.run, dry_run=args.dry_run)
    except (FileNotFoundError, ValueError) as err:
        print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
