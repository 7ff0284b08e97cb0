"""How an exported policy was made: package versions, the checkpoint's hash, and the
rl-zoo run it came from when the zoo's files lie beside the checkpoint.

rl-zoo saves a run as ``logs/<algo>/<env>_<n>/<env>.zip`` (also ``best_model.zip`` and
``rl_model_<k>_steps.zip``) with ``<env>/config.yml``, ``<env>/args.yml`` and
``<env>/command.txt`` next to them. Its YAML files carry Python tags
(``!!python/object/apply:collections.OrderedDict``); they are read with the package's
safe loader (:func:`~cadqn_sb3.safe_files.read_yaml`), which turns those tags into plain
data and never constructs an object.
"""

from pathlib import Path

from cadqn_sb3.portable.format import sha256_of
from cadqn_sb3.safe_files import MAX_YAML_BYTES, UnsafeFileError, read_text, read_yaml

ZOO_FILES = ("config.yml", "args.yml", "command.txt")


def zoo_run(checkpoint: Path) -> dict:
    """The rl-zoo files beside ``checkpoint`` (``{}`` if there are none): the env folder
    name, ``config`` and ``args`` as data and the ``command`` (a line saying why, for a file
    that cannot be read safely)."""
    for folder in sorted(p for p in checkpoint.parent.iterdir() if p.is_dir()):
        found = {name: folder / name for name in ZOO_FILES if (folder / name).is_file()}
        if not found:
            continue
        run: dict = {"env": folder.name}
        for name, path in found.items():
            key = name.split(".")[0]
            try:
                run[key] = read_yaml(path) if name.endswith(".yml") else read_text(path, MAX_YAML_BYTES).strip()
            except UnsafeFileError as err:
                run[key] = f"unreadable: {err}"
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
