"""How an exported policy was made: package versions, the checkpoint's hash, and the
rl-zoo run it came from when the zoo's files lie beside the checkpoint.

rl-zoo saves a run as ``logs/<algo>/<env>_<n>/<env>.zip`` (also ``best_model.zip`` and
``rl_model_<k>_steps.zip``) with ``<env>/config.yml``, ``<env>/args.yml`` and
``<env>/command.txt`` next to them. Its YAML files carry Python tags
(``!!python/object/apply:collections.OrderedDict``); they are read here with a safe
loader that turns those tags into plain data and never constructs an object.
"""

from pathlib import Path

import yaml

from cadqn_sb3.portable.format import sha256_of

ZOO_FILES = ("config.yml", "args.yml", "command.txt")


class _ZooLoader(yaml.SafeLoader):
    """A safe loader that reads rl-zoo's ``!!python/...`` tags as plain data."""


def _python_tag(loader: yaml.SafeLoader, suffix: str, node: yaml.Node):
    """OrderedDict → dict, tuple → list, anything else (a class path, ...) → a string."""
    if isinstance(node, yaml.SequenceNode):
        items = loader.construct_sequence(node, deep=True)
        if suffix == "object/apply:collections.OrderedDict" and items:
            return {str(k): v for k, v in items[0]}
        return list(items)
    if isinstance(node, yaml.MappingNode):
        return {str(k): v for k, v in loader.construct_mapping(node, deep=True).items()}
    return f"{suffix}:{loader.construct_scalar(node)}".rstrip(":")


_ZooLoader.add_multi_constructor("tag:yaml.org,2002:python/", _python_tag)


def zoo_run(checkpoint: Path) -> dict:
    """The rl-zoo files beside ``checkpoint`` (``{}`` if there are none): the env folder
    name, ``config`` and ``args`` as data (raw text if unreadable) and the ``command``."""
    for folder in sorted(p for p in checkpoint.parent.iterdir() if p.is_dir()):
        found = {name: folder / name for name in ZOO_FILES if (folder / name).is_file()}
        if not found:
            continue
        run: dict = {"env": folder.name}
        for name, path in found.items():
            text = path.read_text(errors="replace")
            key = name.split(".")[0]
            if name.endswith(".yml"):
                try:
                    run[key] = yaml.load(text, Loader=_ZooLoader)  # noqa: S506 - a safe loader
                except yaml.YAMLError:
                    run[key] = text
            else:
                run[key] = text.strip()
        return run
    return {}


def provenance(checkpoint: Path, model) -> dict:
    """The ``provenance`` block of a header for the SB3 ``model`` loaded from ``checkpoint``."""
    import stable_baselines3
    import torch

    import cadqn_sb3

    policy = model.policy
    run = zoo_run(checkpoint)
    args = run.get("args") if isinstance(run.get("args"), dict) else {}
    return {
        "cadqn_sb3_version": cadqn_sb3.__version__,
        "stable_baselines3_version": stable_baselines3.__version__,
        "torch_version": torch.__version__,
        "checkpoint": {"file": checkpoint.name, "sha256": sha256_of(checkpoint.read_bytes())},
        "policy_class": f"{type(policy).__module__}.{type(policy).__qualname__}",
        "net_arch": list(policy.net_arch),
        "num_timesteps": int(model.num_timesteps),
        "seed": args.get("seed", model.seed),
        "zoo": run,
    }
