"""Compare two ``make train`` run folders: is every result the same, bit for bit?

    python scripts/compare_runs.py runs/train-A runs/train-B

For every curriculum stage both runs trained to the end (``logs/<stage>/``): the best
and final models' network weights and rl-zoo's evaluation record (``evaluations.npz``); for every policy
both runs packaged (``pretrained/<name>/``): ``evaluation.json`` byte for byte and the
portable weights array by array. Files that record times (Monitor CSVs, TensorBoard,
zip timestamps, the fine-tune's CPU seconds) are not compared. Exit 0 if all agree.
"""

import argparse
import io
import sys
import zipfile
from pathlib import Path

import numpy as np

from cadqn_sb3.portable.format import read_policy_file


def zip_weights(path: Path) -> dict[str, np.ndarray]:
    """The network weights in the SB3 checkpoint ``path`` (its ``policy.pth``), as arrays."""
    import torch as th

    with zipfile.ZipFile(path) as archive:
        state = th.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True)
    return {k: v.numpy() for k, v in state.items()}


def npz_arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def same_arrays(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return sorted(a) == sorted(b) and all(a[k].shape == b[k].shape and a[k].tobytes() == b[k].tobytes() for k in a)


def finished_stages(run: Path) -> dict[Path, list[Path]]:
    """The rl-zoo stages of ``run`` that ran to the end (rl-zoo saved the final model
    ``<env id>.zip`` beside ``best_model.zip``): stage run folder -> its final models."""
    out = {}
    for best in (run / "logs").glob("*/dqn/*/best_model.zip"):
        final = [p for p in best.parent.glob("*.zip") if p.name != "best_model.zip"]
        if final:
            out[best.parent.relative_to(run / "logs")] = final
    return out


def checks(a: Path, b: Path) -> list[tuple[str, bool]]:
    """(what, identical) for every result both runs hold."""
    out = []
    for stage in sorted(finished_stages(a).keys() & finished_stages(b).keys()):
        for name in ("best_model.zip", *(p.name for p in finished_stages(a)[stage])):
            out.append(
                (
                    f"{stage}/{name} weights",
                    same_arrays(zip_weights(a / "logs" / stage / name), zip_weights(b / "logs" / stage / name)),
                )
            )
        out.append(
            (
                f"{stage}/evaluations.npz",
                same_arrays(
                    npz_arrays(a / "logs" / stage / "evaluations.npz"), npz_arrays(b / "logs" / stage / "evaluations.npz")
                ),
            )
        )
    for policy in sorted(p.parent.name for p in (a / "pretrained").glob("*/evaluation.json")):
        there = b / "pretrained" / policy
        if (there / "evaluation.json").is_file():
            here = a / "pretrained" / policy
            out.append(
                (
                    f"{policy}/evaluation.json",
                    (here / "evaluation.json").read_bytes() == (there / "evaluation.json").read_bytes(),
                )
            )
            out.append(
                (
                    f"{policy}/policy.safetensors arrays",
                    same_arrays(
                        read_policy_file(here / "policy.safetensors")[1], read_policy_file(there / "policy.safetensors")[1]
                    ),
                )
            )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="a make train run folder")
    parser.add_argument("b", type=Path, help="another one")
    args = parser.parse_args(argv)
    results = checks(args.a, args.b)
    if not results:
        print("nothing to compare: the runs share no trained stage or packaged policy", file=sys.stderr)
        return 2
    for what, same in results:
        print(f"{'identical' if same else 'DIFFERENT'}  {what}")
    return 0 if all(same for _, same in results) else 1


if __name__ == "__main__":
    sys.exit(main())
