"""Package the curriculum's rl-zoo runs as the shipped pretrained policies.

``python -m cadqn_sb3.export.pretrained --logs RUN/logs --out RUN/pretrained`` (run by
``make train``, ``scripts/train_curriculum.sh``, as each chain ends) writes, for each
shipped policy (:data:`~cadqn_sb3.portable.shipped.SHIPPED`), a folder with its SB3
checkpoint (``model.zip``: the last rl-zoo stage's best model, or the fine-tune's
result), the zoo config and arguments it was trained with, the training curve over all
curriculum stages (``training_curve.png``), the ``cadqn evaluate`` report on 10,000
instances per robot count (``evaluation.json`` and ``.txt``), the exported portable
policy (``policy.safetensors`` + ``policy.onnx``) and ``provenance.json``
(stages, seed, versions), and then from those files alone

* the model card ``README.md`` (:mod:`cadqn_sb3.export.model_card`), and
* rl-zoo's folder layout ``<out>/rl_zoo/dqn/<env id>_<exp id>/`` (``<env id>.zip``,
  ``<env id>/config.yml``, ``<env id>/args.yml``) as relative symlinks to the policy's
  files, so ``rl_zoo3.enjoy -f <out>/rl_zoo --exp-id N`` loads it with no second copy.

``--refresh`` rewrites only the last two from the files already in ``--out`` (no logs;
default ``--out``: the package's own ``pretrained/``, the only time this writes there).
``make promote RUN=...`` (:mod:`cadqn_sb3.export.promote`) ships a run's policies.
"""

import argparse
import json
import os
import sys
from pathlib import Path

import cadqn_sb3
from cadqn_sb3.export.model_card import ENV_IDS, load_zoo_yaml, write_model_card
from cadqn_sb3.files import write_bytes, write_text
from cadqn_sb3.portable.shipped import PRETRAINED_DIR, SHIPPED
from cadqn_sb3.safe_files import UnsafeFileError, read_json

#: What the evaluation report and its command call the checkpoint: the file beside them,
#: so that a policy's reports read the same in a run folder and once promoted.
CHECKPOINT = "model.zip"


def run_folder(logs: Path, stage: str, env_id: str) -> Path:
    """The rl-zoo run folder of ``stage`` (each stage trains in a fresh ``-f`` folder)."""
    runs = sorted((logs / stage / "dqn").glob(f"{env_id}_*"))
    if not runs:
        raise FileNotFoundError(f"no rl-zoo run for stage {stage} in {logs / stage}")
    return runs[-1]


def stage_steps(run: Path, env_id: str) -> int:
    """The environment steps the rl-zoo run ``run`` trained for: its ``-n`` (``args.yml``),
    or the config's ``n_timesteps`` where ``-n`` was not given."""
    steps = int(load_zoo_yaml(run / env_id / "args.yml").get("n_timesteps", -1))
    return steps if steps > 0 else int(load_zoo_yaml(run / env_id / "config.yml")["n_timesteps"])


def evaluate_policy(dest: Path, episodes: int, seed: int) -> str:
    """Score ``dest/model.zip`` as ``cadqn evaluate`` does and write ``evaluation.json``
    and ``evaluation.txt`` (the command and its table) beside it; the table."""
    from cadqn_sb3.training.evaluation import evaluate_actor, evaluation_report, load_checkpoint, score_table

    _, actor = load_checkpoint(dest / CHECKPOINT)
    scores = evaluate_actor(actor, actor.game, episodes, seed)
    table = score_table(scores)
    write_text(dest / "evaluation.json", json.dumps(evaluation_report(CHECKPOINT, actor, seed, scores), indent=2) + "\n")
    write_text(dest / "evaluation.txt", f"$ cadqn evaluate {CHECKPOINT} --episodes {episodes} --seed {seed}\n{table}\n")
    return table


def package(name: str, logs: Path, out: Path, episodes: int, seed: int, figures: Path | None = None) -> Path:
    """Write the folder of pretrained policy ``name`` and return it; with ``figures``, a
    copy of its training curve goes there too, as ``training_curve_<name>.png``."""
    from cadqn_sb3.export import export_checkpoint
    from cadqn_sb3.training.curve import plot_curve

    policy = SHIPPED[name]
    env_id, stages = ENV_IDS[policy.game], policy.stages
    runs = [run_folder(logs, s, env_id) for s in stages]
    best = runs[-1] if policy.fine_tune is None else logs / policy.fine_tune
    if not (best / "best_model.zip").is_file():
        raise FileNotFoundError(f"no best_model.zip in {best}")
    dest = out / name
    dest.mkdir(parents=True, exist_ok=True)
    write_bytes(dest / "model.zip", (best / "best_model.zip").read_bytes())
    for f in ("config.yml", "args.yml"):
        write_bytes(dest / f, (runs[-1] / env_id / f).read_bytes())
    plot_curve(
        [(s, r) for s, r in zip(stages, runs, strict=True)], dest / "training_curve.png", f"{name}: {' -> '.join(stages)}"
    )
    if figures is not None:
        figures.mkdir(parents=True, exist_ok=True)
        write_bytes(figures / f"training_curve_{name}.png", (dest / "training_curve.png").read_bytes())

    table = evaluate_policy(dest, episodes, seed)
    print(f"{name}:\n{table}")

    export_checkpoint(dest / "model.zip", dest / "policy", onnx=True)
    provenance = {
        "policy": name,
        "env_id": env_id,
        "stages": [
            {"stage": s, "run": str(r.relative_to(logs)), "n_timesteps": stage_steps(r, env_id)}
            for s, r in zip(stages, runs, strict=True)
        ],
        "seed": seed,
        "cadqn_sb3": cadqn_sb3.__version__,
        "commands": "scripts/train_curriculum.sh (rl-zoo"
        + (", then python -m cadqn_sb3.training.fine_tune" if policy.fine_tune else "")
        + "), then python -m cadqn_sb3.export.pretrained",
    }
    if policy.fine_tune is not None:
        provenance["fine_tune"] = read_json(best / "fine_tune.json")
    write_text(dest / "provenance.json", json.dumps(provenance, indent=2) + "\n")
    write_model_card(name, out)
    write_zoo_entry(name, out)
    return dest


def zoo_run(name: str, out: Path) -> Path:
    """The rl-zoo run folder of shipped policy ``name`` under ``out/rl_zoo``."""
    env_id = ENV_IDS[SHIPPED[name].game]
    return out / "rl_zoo" / "dqn" / f"{env_id}_{SHIPPED[name].exp_id}"


def zoo_links(name: str, out: Path) -> dict[Path, Path]:
    """rl-zoo's files for policy ``name`` -> the files of ``out/<name>/`` they point at."""
    env_id = ENV_IDS[SHIPPED[name].game]
    run, src = zoo_run(name, out), out / name
    return {
        run / f"{env_id}.zip": src / "model.zip",
        run / env_id / "config.yml": src / "config.yml",
        run / env_id / "args.yml": src / "args.yml",
    }


def write_zoo_entry(name: str, out: Path) -> Path:
    """Write rl-zoo's layout for policy ``name`` (relative symlinks) and return its run folder.

    ``rl_zoo3.enjoy`` reads ``<run>/<env id>.zip`` and, in ``<run>/<env id>/``,
    ``config.yml`` (hyperparameters, env wrappers) and ``args.yml`` (whose ``env_kwargs``
    build the env, e.g. ``obs_mode``).
    """
    for link, target in zoo_links(name, out).items():
        if not target.is_file():
            raise FileNotFoundError(f"{target} is missing: package {name!r} first")
        link.parent.mkdir(parents=True, exist_ok=True)
        tmp = link.with_name(f".{link.name}.tmp")
        if tmp.is_symlink() or tmp.exists():
            tmp.unlink()
        tmp.symlink_to(os.path.relpath(target, link.parent))
        os.replace(tmp, link)
    return zoo_run(name, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, help="the curriculum's log folder (make train: RUN/logs)")
    parser.add_argument(
        "--out",
        type=Path,
        help="where the policies go (make train: RUN/pretrained); with --refresh, default: the package's shipped policies",
    )
    parser.add_argument("--episodes", type=int, default=10_000, help="evaluation instances per robot count")
    parser.add_argument("--seed", type=int, default=0, help="the curriculum's seed (recorded), and the evaluation's")
    parser.add_argument("--only", choices=sorted(SHIPPED), nargs="+", help="package only these")
    parser.add_argument("--figures", type=Path, help="also copy each training curve here (e.g. docs/figures)")
    parser.add_argument(
        "--refresh", action="store_true", help="only rewrite the model cards and the rl-zoo layout from the files in --out"
    )
    args = parser.parse_args(argv)
    if args.refresh:
        args.out = args.out or PRETRAINED_DIR
    elif args.logs is None or args.out is None:
        parser.error("--logs and --out are required (unless --refresh)")
    for name in args.only or SHIPPED:
        try:
            if args.refresh:
                write_model_card(name, args.out)
                write_zoo_entry(name, args.out)
            else:
                package(name, args.logs, args.out, args.episodes, args.seed, args.figures)
        except UnsafeFileError as err:
            parser.exit(2, f"{parser.prog}: error: {err}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
