"""cadqn-sb3: CA-DQN for decentralised swarm search and neutralisation, on Stable-Baselines3.

Importing the package registers ``CADQN-Conflict-v0``, ``CADQN-ConflictFree-v0`` and
``CADQN-Mission-v0`` (one robot of the swarm mission) with Gymnasium. The swarm runtime
(:mod:`cadqn_sb3.runtime`) needs numpy only, so registration is skipped where Gymnasium
is not installed (e.g. on a robot computer).
"""

from pathlib import Path

__version__ = "0.1.0"

CONFLICT_ENV_ID = "CADQN-Conflict-v0"
CONFLICT_FREE_ENV_ID = "CADQN-ConflictFree-v0"
MISSION_ENV_ID = "CADQN-Mission-v0"
CONFLICT_MAX_STEPS = 20
CONFLICT_FREE_MAX_STEPS = 40


def zoo_config(name: str = "dqn.yml") -> Path:
    """The path of a shipped rl-zoo hyperparameter file, for ``rl_zoo3.train -conf``:
    ``zoo_configs/<name>`` of the repository, inside the package when installed from a
    wheel. ``FileNotFoundError`` names the files there are."""
    folder = Path(__file__).parent / "zoo_configs"
    path = folder / name
    if not path.is_file():
        there = sorted(p.name for p in folder.glob("*.yml")) if folder.is_dir() else []
        raise FileNotFoundError(f"no zoo config {name!r}; shipped: {there}")
    return path


def pretrained_zoo_folder() -> Path:
    """The shipped policies in rl-zoo's folder layout, for ``rl_zoo3.enjoy -f``:
    ``dqn/CADQN-Conflict-v0_1`` (``conflict_paper``), ``dqn/CADQN-Conflict-v0_2``
    (``conflict_extended``), ``dqn/CADQN-Conflict-v0_3`` (``conflict_paper_dqn``) and
    ``dqn/CADQN-ConflictFree-v0_1`` (``conflict_free``), each
    ``<env id>.zip`` with ``<env id>/config.yml`` and ``args.yml`` (symlinks to the files
    in ``pretrained/<name>/``; an installed wheel holds copies)."""
    return Path(__file__).parent / "pretrained" / "rl_zoo"


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # numpy-only deployment
        return
    if CONFLICT_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=CONFLICT_ENV_ID,
            entry_point="cadqn_sb3.envs.conflict_env:ConflictEnv",
            max_episode_steps=CONFLICT_MAX_STEPS,
        )
    if CONFLICT_FREE_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=CONFLICT_FREE_ENV_ID,
            entry_point="cadqn_sb3.envs.conflict_free_env:ConflictFreeEnv",
            max_episode_steps=CONFLICT_FREE_MAX_STEPS,
        )
    if MISSION_ENV_ID not in gymnasium.registry:  # truncated by the mission's own time limit
        gymnasium.register(id=MISSION_ENV_ID, entry_point="cadqn_sb3.envs.mission_env:MissionEnv")


_register()
