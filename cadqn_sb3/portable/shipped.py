"""The one registry of the policies that ship inside the package, and how to load them.

Each shipped policy lives in ``cadqn_sb3/pretrained/<name>/`` (``policy.safetensors``,
beside the checkpoint and the reports it was made from). The registry
says what each is (game, observation mode), the short name a user gives on the command
line (``--conflict-policy paper|extended``, ``--free-policy default``) and the
curriculum stages it was trained in (``cadqn_sb3.export.pretrained`` packages them).
"""

from dataclasses import dataclass
from pathlib import Path

from cadqn_sb3.portable.format import PolicyFileError
from cadqn_sb3.portable.runner import Policy, load

PRETRAINED_DIR = Path(__file__).resolve().parent.parent / "pretrained"
#: rl-zoo's folder layout of the shipped policies (``rl_zoo3.enjoy -f``): symlinks into
#: :data:`PRETRAINED_DIR` (``cadqn_sb3.export.pretrained`` writes them).
ZOO_DIR = PRETRAINED_DIR / "rl_zoo"


@dataclass(frozen=True)
class ShippedPolicy:
    """One shipped policy.

    :param name: its folder under ``cadqn_sb3/pretrained``.
    :param game: ``"conflict"`` or ``"conflict_free"``.
    :param obs_mode: the observation it reads (``"paper"`` or ``"extended"``).
    :param alias: the name the command line accepts for it.
    :param stages: the rl-zoo curriculum stages in order; the last one's best model ships,
        unless ``fine_tune`` is set.
    :param exp_id: its experiment id in the rl-zoo layout :data:`ZOO_DIR`
        (``dqn/<env id>_<exp_id>/``, for ``rl_zoo3.enjoy --exp-id``).
    :param fine_tune: the curriculum folder of the ``cadqn_sb3.training.fine_tune`` run
        that continues from the last stage; its ``best_model.zip`` ships.
    """

    name: str
    game: str
    obs_mode: str
    alias: str
    stages: tuple[str, ...]
    exp_id: int
    fine_tune: str | None = None


#: Shipped policies by folder name.
SHIPPED: dict[str, ShippedPolicy] = {
    p.name: p
    for p in (
        ShippedPolicy(
            "conflict_paper", "conflict", "paper", "paper", ("paper_2", "paper_3", "paper_mixed"), 1, "paper_fine_tune"
        ),
        ShippedPolicy(
            "conflict_extended",
            "conflict",
            "extended",
            "extended",
            ("extended_2", "extended_3", "extended_mixed"),
            2,
            "extended_fine_tune",
        ),
        ShippedPolicy("conflict_free", "conflict_free", "paper", "default", ("conflict_free",), 1),
        # the DQN curriculum alone, before the fine-tune (docs/decisions.md, "Training routes")
        ShippedPolicy("conflict_paper_dqn", "conflict", "paper", "paper-dqn", ("paper_2", "paper_3", "paper_mixed"), 3),
    )
}


def aliases(game: str) -> dict[str, str]:
    """Command-line name -> folder name of the shipped policies for ``game``."""
    return {p.alias: p.name for p in SHIPPED.values() if p.game == game}


def load_pretrained(name: str) -> Policy:
    """A policy shipped in ``cadqn_sb3/pretrained/<name>/policy.safetensors``.

    :param name: a key of :data:`SHIPPED`.
    :raises ValueError: for an unknown name; :class:`PolicyFileError` if it is missing or
        not what the registry says.
    """
    if name not in SHIPPED:
        raise ValueError(f"unknown pretrained policy {name!r}; valid names: {sorted(SHIPPED)}")
    path = PRETRAINED_DIR / name / "policy.safetensors"
    if not path.exists():
        raise PolicyFileError(
            f"pretrained policy {name!r} is not installed ({path} is missing); "
            f"make it with: cadqn export {path.parent / 'model.zip'} -o {path.with_suffix('')}"
        )
    policy = load(path)
    want = (SHIPPED[name].game, SHIPPED[name].obs_mode)
    if (policy.game, policy.obs_mode) != want:
        raise PolicyFileError(f"{path} is a {policy.game}/{policy.obs_mode} policy, expected {want}")
    return policy
