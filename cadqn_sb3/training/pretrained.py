"""Package the curriculum's rl-zoo runs as the shipped pretrained policies.

``python -m cadqn_sb3.training.pretrained --logs logs/curriculum --out cadqn_sb3/pretrained``
(run by ``make train`` after ``scripts/train_curriculum.sh``) writes, for each policy
``conflict_paper``, ``conflict_extended`` and ``conflict_free``, a folder with the best SB3
checkpoint (``model.zip``), the zoo config and arguments it was trained with, the
training curve over all curriculum stages (``training_curve.png``), the ``cadqn
evaluate`` report on 10,000 instances per robot count (``evaluation.json`` and ``.txt``),
the exported portable policy (``policy.json`` + ``policy.npz`` + ``policy.onnx``) and
``provenance.json`` (stages, seed, versions).
"""

import argparse
import io
import json
import sys
from contextlib import redirect_stdout
from pathlib import Path

import cadqn_sb3
import cadqn_sb3.cli
from cadqn_sb3.files import write_bytes, write_text
from cadqn_sb3.portable.shipped import SHIPPED

#: The env each game trains on.
ENV_IDS = {"conflict": cadqn_sb3.CONFLICT_ENV_ID, "conflict_free": cadqn_sb3.CONFLICT_FREE_ENV_ID}


def run_folder(logs: Path, stage: str, env_id: str) -> Path:
    """The rl-zoo run folder of ``stage`` (each stage trains in a fresh ``-f`` folder)."""
    runs = sorted((logs / stage / "dqn").glob(f"{env_id}_*"))
    if not runs:
        raise FileNotFoundError(f"no rl-zoo run for stage {stage} in {logs / stage}")
    return runs[-1]


def package(name: str, logs: Path, out: Path, episodes: int, seed: int) -> Path:
    """Write the folder of pretrained policy ``name`` and return it."""
    from cadqn_sb3.export import export_checkpoint
    from cadqn_sb3.training.curve import plot_curve

    env_id, stages = ENV_IDS[SHIPPED[name].game], SHIPPED[name].stages
    runs = [run_folder(logs, s, env_id) for s in stages]
    dest = out / name
    dest.mkdir(parents=True, exist_ok=True)
    write_bytes(dest / "model.zip", (runs[-1] / "best_model.zip").read_bytes())
    for f in ("config.yml", "args.yml"):
        write_bytes(dest / f, (runs[-1] / env_id / f).read_bytes())
    plot_curve([(s, r) for s, r in zip(stages, runs)], dest / "training_curve.png", f"{name}: {' -> '.join(stages)}")

    args = ["evaluate", str(dest / "model.zip"), "--episodes", str(episodes), "--seed", str(seed)]
    table = io.StringIO()
    with redirect_stdout(table):
        code = cadqn_sb3.cli.main([*args, "--json", str(dest / "evaluation.json")])
    if code:
        raise RuntimeError(f"cadqn {' '.join(args)} failed with exit code {code}")
    write_text(dest / "evaluation.txt", f"$ cadqn {' '.join(args)}\n{table.getvalue()}")
    print(f"{name}:\n{table.getvalue()}")

    export_checkpoint(dest / "model.zip", dest / "policy", onnx=True)
    provenance = {
        "policy": name,
        "env_id": env_id,
        "stages": [{"stage": s, "run": str(r)} for s, r in zip(stages, runs)],
        "seed": seed,
        "cadqn_sb3": cadqn_sb3.__version__,
        "commands": "scripts/train_curriculum.sh (rl-zoo), then python -m cadqn_sb3.training.pretrained",
    }
    write_text(dest / "provenance.json", json.dumps(provenance, indent=2) + "\n")
    return dest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, default=Path("logs/curriculum"), help="curriculum log folder")
    parser.add_argument("--out", type=Path, default=Path("cadqn_sb3/pretrained"), help="where the policies go")
    parser.add_argument("--episodes", type=int, default=10_000, help="evaluation instances per robot count")
    parser.add_argument("--seed", type=int, default=0, help="the curriculum's seed (recorded), and the evaluation's")
    parser.add_argument("--only", choices=sorted(SHIPPED), nargs="+", help="package only these")
    args = parser.parse_args(argv)
    for name in args.only or SHIPPED:
        package(name, args.logs, args.out, args.episodes, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
