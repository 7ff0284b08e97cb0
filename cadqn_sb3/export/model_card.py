"""The Hugging Face model card (``README.md``) of a packaged policy, from its files.

The card's metadata is ``huggingface_hub``'s :class:`~huggingface_hub.ModelCardData`
(the SB3 convention: ``library_name: stable-baselines3``, the tags, the license and a
``model-index`` of :class:`~huggingface_hub.EvalResult` rows, one per score of
``evaluation.json``); its text is read off ``evaluation.txt``, ``config.yml``,
``args.yml`` and ``provenance.json``.
"""

from pathlib import Path

import yaml
from huggingface_hub import EvalResult, ModelCard, ModelCardData

import cadqn_sb3
from cadqn_sb3.files import write_text
from cadqn_sb3.portable.shipped import SHIPPED, ShippedPolicy
from cadqn_sb3.safe_files import MAX_JSON_BYTES, UnsafeFileError, read_json, read_text, read_yaml

#: The repository's citation file, the source of the cards' citation and license.
CITATION_FILE = Path(cadqn_sb3.__file__).resolve().parent.parent / "CITATION.cff"

#: Scores that are fractions, shown as percentages in the model cards.
PERCENT_KEYS = {"collision_free": "collision-free", "solved": "solved", "reached": "reached"}

#: The env each game trains on.
ENV_IDS = {"conflict": cadqn_sb3.CONFLICT_ENV_ID, "conflict_free": cadqn_sb3.CONFLICT_FREE_ENV_ID}

#: Settings of the last stage's ``config.yml`` that the card's hyperparameter table leaves
#: out: the env and callbacks are described in the text, and each stage's step count (the
#: ``-n`` of its command, which overrides ``n_timesteps``) is in the stages table.
NOT_HYPERPARAMETERS = ("env_kwargs", "callback", "replay_buffer_class", "n_timesteps")


def load_zoo_yaml(path: Path) -> dict:
    """rl-zoo's saved ``config.yml`` or ``args.yml`` at ``path`` as plain data (its
    ``OrderedDict`` tags read as dicts, no object ever constructed)."""
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise UnsafeFileError(f"{path}: expected a mapping of settings, got a {type(data).__name__}")
    return dict(data)


def citations() -> tuple[str, str, str]:
    """(BibTeX of the paper, BibTeX of this software, the software's SPDX license id)
    from ``CITATION.cff``."""
    cff = yaml.safe_load(CITATION_FILE.read_text())
    paper = cff["preferred-citation"]
    authors = " and ".join(f"{a['family-names']}, {a['given-names']}" for a in paper["authors"])
    paper_bib = f"@article{{cadqn,\n  title = {{{paper['title']}}},\n  author = {{{authors}}}\n}}"
    soft_authors = " and ".join(a.get("name") or f"{a['family-names']}, {a['given-names']}" for a in cff["authors"])
    soft_bib = (
        f"@software{{cadqn_sb3,\n  title = {{{cff['title']}}},\n  author = {{{soft_authors}}},\n"
        f"  version = {{{cff['version']}}},\n  license = {{{cff['license']}}}\n}}"
    )
    return paper_bib, soft_bib, cff["license"]


def eval_results(evaluation: dict, env_id: str) -> list[EvalResult]:
    """The model-index rows: every score of every row of ``evaluation.json``."""
    results = []
    for row in evaluation["scores"]:
        index_key = "n_robots" if "n_robots" in row else "n_masked"
        where = f"{row[index_key]} robots" if index_key == "n_robots" else f"{row[index_key]} masked nodes"
        tag = f"{'robots' if index_key == 'n_robots' else 'masked'}_{row[index_key]}"
        for key, value in row.items():
            if key in (index_key, "episodes"):
                continue
            if key in PERCENT_KEYS:
                metric = (f"{key}_pct_{tag}", round(100 * value, 2), f"{PERCENT_KEYS[key]} % ({where})")
            else:
                metric = (f"{key}_{tag}", round(value, 6), f"{key.replace('_', ' ')} ({where})")
            results.append(
                EvalResult(
                    task_type="reinforcement-learning",
                    task_name="reinforcement-learning",
                    dataset_type=env_id,
                    dataset_name=env_id,
                    metric_type=metric[0],
                    metric_value=metric[1],
                    metric_name=metric[2],
                    verified=False,
                )
            )
    return results


def stage_steps(stage: dict) -> int:
    """The environment steps a curriculum stage of ``provenance.json`` trained for."""
    if "n_timesteps" not in stage:
        raise ValueError(f"provenance stage {stage.get('stage')!r} has no n_timesteps (package it again)")
    return int(stage["n_timesteps"])


def _describe(policy: ShippedPolicy) -> str:
    if policy.game == "conflict":
        return (
            "the CA-DQN conflict game: robots on a small board each move to their goal without "
            "communicating, and a vertex or swap collision ends the game; the Q-network reads the "
            f"`{policy.obs_mode}` observation and the action mask masks its argmax, and every robot "
            "runs the same policy"
        )
    return (
        "the CA-DQN conflict-free game: one robot moves to its target on the context grid, "
        "around masked nodes; the action mask masks the Q-network's argmax"
    )


def _shipped_model(tuned: dict | None) -> str:
    if not tuned:
        return "the last stage's best model (`model.zip`) ships"
    return (
        "the last stage's best model was then fine-tuned by `python -m cadqn_sb3.training.fine_tune` "
        "(best-response policy search on the exact self-play return of every instance, collisions scored "
        f"{tuned['config']['collision_reward']}, {len(tuned['rounds'])} round(s), {tuned['cpu_seconds']} s of CPU; "
        "the record is `provenance.json`'s `fine_tune`), and that network (`model.zip`) ships"
    )


def model_card(name: str, out: Path) -> str:
    """The Hugging Face SB3 model card (``README.md``) of policy ``name`` in ``out/<name>/``."""
    src, policy = out / name, SHIPPED[name]
    env_id = ENV_IDS[policy.game]
    evaluation = read_json(src / "evaluation.json")
    provenance = read_json(src / "provenance.json")
    config, args = load_zoo_yaml(src / "config.yml"), load_zoo_yaml(src / "args.yml")
    env_kwargs = args.get("env_kwargs") or config.get("env_kwargs") or {}
    report = read_text(src / "evaluation.txt", MAX_JSON_BYTES).splitlines()
    command, table = report[0].removeprefix("$ "), "\n".join(report[1:]).rstrip()
    paper_bib, soft_bib, license_id = citations()
    data = ModelCardData(
        license=license_id.lower(),
        library_name="stable-baselines3",
        tags=["reinforcement-learning", "stable-baselines3", "deep-reinforcement-learning", env_id],
        model_name="DQN",
        eval_results=eval_results(evaluation, env_id),
    )
    stage_lines = "\n".join(f"| `{s['stage']}` | {stage_steps(s):,} |" for s in provenance["stages"])
    hyper_lines = "\n".join(f"| `{k}` | `{v}` |" for k, v in config.items() if k not in NOT_HYPERPARAMETERS)
    kwargs_text = ", ".join(f"`{k}={v!r}`" for k, v in env_kwargs.items()) or "the defaults (none given)"
    make_kwargs = "".join(f", {k}={v!r}" for k, v in env_kwargs.items())
    repo = f"<user>/dqn-{env_id}-{name}"
    enjoy_note = (
        "`enjoy`'s success rate is the presented robot beside the env's default teammates "
        "(the exact solver's plan), not every robot on the policy as above, so it differs "
        "from the evaluation; use it to watch the policy."
        if policy.game == "conflict"
        else "`enjoy` plays the env with the kwargs above, the training game."
    )
    body = f"""
# DQN (CA-DQN) on {env_id}: `{name}`

The shipped `{name}` policy of cadqn-sb3, the Stable-Baselines3 / rl-baselines3-zoo \
implementation of CA-DQN (Context-Aware Deep
Q-Network): an action-masked DQN for {_describe(policy)}.

*This card is generated by `python -m cadqn_sb3.export.pretrained` from the files beside
it (`evaluation.json`, `evaluation.txt`, `config.yml`, `args.yml`, `provenance.json`); do not edit it by hand.*

## Environment

`{env_id}` (registered by `import cadqn_sb3`), env kwargs {kwargs_text}
(`args.yml`; rl-zoo's `enjoy` builds the env from them).

## Evaluation

`{command}` (seed {evaluation["seed"]}, every robot on the policy):

```
{table}
```

## Training

rl-baselines3-zoo (`scripts/train_curriculum.sh`, then this packaging step), seed
{provenance["seed"]}: {_shipped_model(provenance.get("fine_tune"))}.

The curriculum's stages, each continuing from the last one's best model:

| stage | environment steps |
| --- | --- |
{stage_lines}

Hyperparameters of the last rl-zoo stage (`config.yml`):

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
env = gym.make("{env_id}"{make_kwargs})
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
python -m rl_zoo3.enjoy --algo dqn --env {env_id} --gym-packages cadqn_sb3 \\
    -f "$(python -c 'import cadqn_sb3; print(cadqn_sb3.pretrained_zoo_folder())')" \\
    --exp-id {policy.exp_id} --no-render -n 1000 --num-threads 1
```

{enjoy_note}

## Pushing to the Hugging Face Hub

Nothing has been pushed. The owner can push this folder, card included, with the `hf`
command of `huggingface_hub` (installed with cadqn-sb3); `hf upload` creates the repository
if it does not exist:

```bash
hf auth login
hf upload {repo} cadqn_sb3/pretrained/{name} .
```

and a user then gets the checkpoint with `hf download {repo} model.zip` (or
`huggingface_sb3.load_from_hub("{repo}", "model.zip")`).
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
    return str(ModelCard(f"---\n{data.to_yaml()}\n---\n{body}"))


def write_model_card(name: str, out: Path) -> Path:
    """Write ``out/<name>/README.md`` (:func:`model_card`) and return it."""
    path = out / name / "README.md"
    write_text(path, model_card(name, out))
    return path
