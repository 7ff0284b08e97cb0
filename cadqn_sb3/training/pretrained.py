"""Package the curriculum's rl-zoo runs as the shipped pretrained policies.

``python -m cadqn_sb3.training.pretrained --logs logs/curriculum --out cadqn_sb3/pretrained``
(run by ``make train`` after ``scripts/train_curriculum.sh``) writes, for each shipped policy
(:data:`~cadqn_sb3.portable.shipped.SHIPPED`), a folder with its SB3 checkpoint
(``model.zip``: the last rl-zoo stage's best model, or the fine-tune's result), the zoo config and arguments it was trained with, the
training curve over all curriculum stages (``training_curve.png``), the ``cadqn
evaluate`` report on 10,000 instances per robot count (``evaluation.json`` and ``.txt``),
the exported portable policy (``policy.safetensors`` + ``policy.onnx``) and
``provenance.json`` (stages, seed, versions), and then from those files alone

* the model card ``README.md`` (the Hugging Face SB3 convention: YAML front matter with
  ``library_name: stable-baselines3``, the tags and a ``model-index`` whose metrics are
  ``evaluation.json``'s), and
* rl-zoo's folder layout ``<out>/rl_zoo/dqn/<env id>_<exp id>/`` (``<env id>.zip``,
  ``<env id>/config.yml``, ``<env id>/args.yml``) as relative symlinks to the policy's
  files, so ``rl_zoo3.enjoy -f <out>/rl_zoo --exp-id N`` loads it with no second copy.

``--refresh`` rewrites only the last two from the files already in ``--out`` (no logs).
"""

import argparse
import io
import json
import os
import sys
from contextlib import redirect_stdout
from pathlib import Path

import cadqn_sb3
import cadqn_sb3.cli
from cadqn_sb3.files import write_bytes, write_text
from cadqn_sb3.portable.shipped import SHIPPED

#: The repository's citation file, the source of the model cards' citation.
CITATION_FILE = Path(cadqn_sb3.__file__).resolve().parent.parent / "CITATION.cff"

#: Scores that are fractions, shown as percentages in the model cards.
PERCENT_KEYS = {"collision_free": "collision-free", "solved": "solved", "reached": "reached"}

#: The env each game trains on.
ENV_IDS = {"conflict": cadqn_sb3.CONFLICT_ENV_ID, "conflict_free": cadqn_sb3.CONFLICT_FREE_ENV_ID}


def run_folder(logs: Path, stage: str, env_id: str) -> Path:
    """The rl-zoo run folder of ``stage`` (each stage trains in a fresh ``-f`` folder)."""
    runs = sorted((logs / stage / "dqn").glob(f"{env_id}_*"))
    if not runs:
        raise FileNotFoundError(f"no rl-zoo run for stage {stage} in {logs / stage}")
    return runs[-1]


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
    plot_curve([(s, r) for s, r in zip(stages, runs)], dest / "training_curve.png", f"{name}: {' -> '.join(stages)}")
    if figures is not None:
        figures.mkdir(parents=True, exist_ok=True)
        write_bytes(figures / f"training_curve_{name}.png", (dest / "training_curve.png").read_bytes())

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
        "commands": "scripts/train_curriculum.sh (rl-zoo"
        + (", then python -m cadqn_sb3.training.fine_tune" if policy.fine_tune else "")
        + "), then python -m cadqn_sb3.training.pretrained",
    }
    if policy.fine_tune is not None:
        provenance["fine_tune"] = json.loads((best / "fine_tune.json").read_text())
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


def _load_yaml(path: Path):
    """rl-zoo's saved YAML (``OrderedDict`` objects; our own files, read as rl-zoo does)."""
    import yaml

    with open(path) as f:
        return dict(yaml.load(f, Loader=yaml.UnsafeLoader) or {})


def _citation() -> tuple[str, str]:
    """(BibTeX of the paper, BibTeX of this software) from ``CITATION.cff``."""
    import yaml

    cff = yaml.safe_load(CITATION_FILE.read_text())
    paper = cff["preferred-citation"]
    authors = " and ".join(f"{a['family-names']}, {a['given-names']}" for a in paper["authors"])
    paper_bib = f"@article{{cadqn,\n  title = {{{paper['title']}}},\n  author = {{{authors}}}\n}}"
    soft_authors = " and ".join(a.get("name") or f"{a['family-names']}, {a['given-names']}" for a in cff["authors"])
    soft_bib = (
        f"@software{{cadqn_sb3,\n  title = {{{cff['title']}}},\n  author = {{{soft_authors}}},\n"
        f"  version = {{{cff['version']}}},\n  license = {{{cff['license']}}}\n}}"
    )
    return paper_bib, soft_bib


def _metrics(evaluation: dict) -> list[dict]:
    """The model-index metrics: every score of every row of ``evaluation.json``."""
    metrics = []
    for row in evaluation["scores"]:
        index_key = "n_robots" if "n_robots" in row else "n_masked"
        where = f"{row[index_key]} robots" if index_key == "n_robots" else f"{row[index_key]} masked nodes"
        tag = f"{'robots' if index_key == 'n_robots' else 'masked'}_{row[index_key]}"
        for key, value in row.items():
            if key in (index_key, "episodes"):
                continue
            if key in PERCENT_KEYS:
                metrics.append({"type": f"{key}_pct_{tag}", "value": round(100 * value, 2),
                                "name": f"{PERCENT_KEYS[key]} % ({where})", "verified": False})
            else:
                metrics.append({"type": f"{key}_{tag}", "value": round(value, 6),
                                "name": f"{key.replace('_', ' ')} ({where})", "verified": False})
    return metrics


def model_card(name: str, out: Path) -> str:
    """The Hugging Face SB3 model card (``README.md``) of policy ``name``, from its files."""
    import yaml

    src, policy = out / name, SHIPPED[name]
    env_id = ENV_IDS[policy.game]
    evaluation = json.loads((src / "evaluation.json").read_text())
    provenance = json.loads((src / "provenance.json").read_text())
    config, args = _load_yaml(src / "config.yml"), _load_yaml(src / "args.yml")
    env_kwargs = args.get("env_kwargs") or config.get("env_kwargs") or {}
    command = (src / "evaluation.txt").read_text().splitlines()[0].removeprefix("$ ")
    table = "\n".join((src / "evaluation.txt").read_text().splitlines()[1:]).rstrip()
    meta = {
        "library_name": "stable-baselines3",
        "tags": ["reinforcement-learning", "stable-baselines3", "deep-reinforcement-learning", env_id],
        "model-index": [{
            "name": "DQN",
            "results": [{
                "task": {"type": "reinforcement-learning", "name": "reinforcement-learning"},
                "dataset": {"name": env_id, "type": env_id},
                "metrics": _metrics(evaluation),
            }],
        }],
    }
    what = (
        "the CA-DQN conflict game: robots on a small board each move to their goal without "
        "communicating, and a vertex or swap collision ends the game; the Q-network reads the "
        f"`{policy.obs_mode}` observation and the action mask masks its argmax, and every robot "
        "runs the same policy"
        if policy.game == "conflict"
        else "the CA-DQN conflict-free game: one robot moves to its target on the context grid, "
        "around masked nodes; the action mask masks the Q-network's argmax"
    )
    stages = " -> ".join(s["stage"] for s in provenance["stages"])
    tuned = provenance.get("fine_tune")
    shipped_model = (
        "the last stage's best model was then fine-tuned by `python -m cadqn_sb3.training.fine_tune` "
        "(best-response policy search on the exact self-play return of every instance, collisions scored "
        f"{tuned['config']['collision_reward']}, {len(tuned['rounds'])} round(s), {tuned['cpu_seconds']} s of CPU; "
        "the record is `provenance.json`'s `fine_tune`), and that network (`model.zip`) ships"
        if tuned
        else "the last stage's best model (`model.zip`) ships"
    )
    hyper = {k: v for k, v in config.items() if k not in ("env_kwargs", "callback", "replay_buffer_class")}
    hyper_lines = "\n".join(f"| `{k}` | `{v}` |" for k, v in hyper.items())
    kwargs_text = ", ".join(f"`{k}={v!r}`" for k, v in env_kwargs.items()) or "the defaults (none given)"
    make_kwargs = ", ".join(f"{k}={v!r}" for k, v in env_kwargs.items())
    enjoy = (
        f"python -m rl_zoo3.enjoy --algo dqn --env {env_id} --gym-packages cadqn_sb3 \\\n"
        f"    -f \"$(python -c 'import cadqn_sb3; print(cadqn_sb3.pretrained_zoo_folder())')\" \\\n"
        f"    --exp-id {policy.exp_id} --no-render -n 1000 --num-threads 1"
    )
    enjoy_note = (
        "`enjoy`'s success rate is the presented robot beside the env's default teammates "
        "(the exact solver's plan), not every robot on the policy as above, so it differs "
        "from the evaluation; use it to watch the policy."
        if policy.game == "conflict"
        else "`enjoy` plays the env with the kwargs above, the training game."
    )
    paper_bib, soft_bib = _citation()
    body = f"""
# DQN (CA-DQN) on {env_id}: `{name}`

The shipped `{name}` policy of cadqn-sb3, the Stable-Baselines3 / rl-baselines3-zoo implementation of CA-DQN (Context-Aware Deep
Q-Network): an action-masked DQN for {what}.

*This card is generated by `python -m cadqn_sb3.training.pretrained` from the files beside
it (`evaluation.json`, `config.yml`, `args.yml`, `provenance.json`); do not edit it by hand.*

## Environment

`{env_id}` (registered by `import cadqn_sb3`), env kwargs {kwargs_text}
(`args.yml`; rl-zoo's `enjoy` builds the env from them).

## Evaluation

`{command}` (seed {evaluation['seed']}, every robot on the policy):

```
{table}
```

## Training

rl-baselines3-zoo (`scripts/train_curriculum.sh`, then this packaging step), seed
{provenance['seed']}, curriculum stages {stages}; {shipped_model}. Hyperparameters of the last
rl-zoo stage (`config.yml`):

| hyperparameter | value |
| --- | --- |
{hyper_lines}

Training curve over all stages: `training_curve.png`.

## Usage

With SB3 (this folder's `model.zip`; `cadqn_sb3` provides the policy classes):

```python
import gymnasium as gym
import cadqn_sb3
from stable_baselines3 import DQN

model = DQN.load("model.zip", custom_objects={{"learning_rate": 0.0, "lr_schedule": lambda _: 0.0}})
env = gym.make("{env_id}"{", " + make_kwargs if make_kwargs else ""})
obs, info = env.reset(seed=0)
action, _ = model.predict(obs, deterministic=True)
```

The portable export (numpy only, no torch or SB3):

```python
from cadqn_sb3.portable import load_pretrained
policy = load_pretrained("{name}")
```

rl-zoo's `enjoy` on the installed package's rl-zoo layout (experiment id {policy.exp_id}):

```bash
{enjoy}
```

{enjoy_note}

## Pushing to the Hugging Face Hub

Nothing has been pushed. The owner can push this folder, card included, with the
`huggingface_hub` client that `huggingface_sb3` installs (after `huggingface-cli login`):

```python
from huggingface_hub import HfApi
HfApi().create_repo("<user>/dqn-{env_id}-{name}", exist_ok=True)
HfApi().upload_folder(repo_id="<user>/dqn-{env_id}-{name}", folder_path="cadqn_sb3/pretrained/{name}")
```

and a user then gets the checkpoint with
`huggingface_sb3.load_from_hub("<user>/dqn-{env_id}-{name}", "model.zip")`.
`python -m rl_zoo3.push_to_hub ... -f <rl-zoo layout> --exp-id {policy.exp_id}` works too, but it
re-evaluates with `enjoy`'s env and writes its own card in place of this one.

## Citation

The CA-DQN paper (preferred):

```bibtex
{paper_bib}
```

This software:

```bibtex
{soft_bib}
```
"""
    return "---\n" + yaml.safe_dump(meta, sort_keys=False) + "---\n" + body


def write_model_card(name: str, out: Path) -> Path:
    """Write ``out/<name>/README.md`` (:func:`model_card`) and return it."""
    path = out / name / "README.md"
    write_text(path, model_card(name, out))
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, default=Path("logs/curriculum"), help="curriculum log folder")
    parser.add_argument("--out", type=Path, default=Path("cadqn_sb3/pretrained"), help="where the policies go")
    parser.add_argument("--episodes", type=int, default=10_000, help="evaluation instances per robot count")
    parser.add_argument("--seed", type=int, default=0, help="the curriculum's seed (recorded), and the evaluation's")
    parser.add_argument("--only", choices=sorted(SHIPPED), nargs="+", help="package only these")
    parser.add_argument("--figures", type=Path, help="also copy each training curve here (e.g. docs/figures)")
    parser.add_argument(
        "--refresh", action="store_true", help="only rewrite the model cards and the rl-zoo layout from the files in --out"
    )
    args = parser.parse_args(argv)
    for name in args.only or SHIPPED:
        if args.refresh:
            write_model_card(name, args.out)
            write_zoo_entry(name, args.out)
        else:
            package(name, args.logs, args.out, args.episodes, args.seed, args.figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
