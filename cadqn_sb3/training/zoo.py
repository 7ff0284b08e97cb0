"""rl-zoo's own ``train`` and ``enjoy`` with MaskablePPO (sb3-contrib) available as
``--algo ppo_mask``, which rl-zoo's algorithm table lacks (rl_zoo3 2.9).

    python -m cadqn_sb3.training.zoo train --algo ppo_mask --env CADQN-Mission-v0 \\
        --gym-packages cadqn_sb3 -conf zoo_configs/ppo_mask.yml -n 20000
    python -m cadqn_sb3.training.zoo enjoy --algo ppo_mask --env CADQN-Mission-v0 \\
        --gym-packages cadqn_sb3 -f logs --no-render --trust-checkpoint

Everything else is rl-zoo's command line unchanged (its scripts are called, not copied).

rl-zoo's ``enjoy`` reads the run folder's ``config.yml`` and ``args.yml`` with PyYAML's
``UnsafeLoader``, imports and calls the class paths they name (env wrappers, callbacks)
and unpickles the model ``.zip`` and ``vecnormalize.pkl``: any of these files can run
code. So ``enjoy`` here runs only with ``--trust-checkpoint`` (taken off before rl-zoo
sees the options), for run folders one made or trusts.
"""

import sys

#: The name rl-zoo's ``--algo`` gets for MaskablePPO.
MASKABLE_PPO = "ppo_mask"
COMMANDS = ("train", "enjoy")
#: The flag that lets ``enjoy`` load a run folder.
TRUST_FLAG = "--trust-checkpoint"


def register_maskable_ppo() -> None:
    """Add MaskablePPO to rl-zoo's algorithm table (idempotent)."""
    from rl_zoo3.utils import ALGOS
    from sb3_contrib import MaskablePPO

    ALGOS.setdefault(MASKABLE_PPO, MaskablePPO)


def main(argv: list[str] | None = None) -> None:
    """``zoo {train|enjoy} [rl-zoo options]``."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in COMMANDS:
        sys.exit(f"usage: python -m cadqn_sb3.training.zoo {{{'|'.join(COMMANDS)}}} [rl-zoo options] (got {argv[:1]})")
    if argv[0] == "enjoy" and TRUST_FLAG not in argv:
        print(
            "python -m cadqn_sb3.training.zoo enjoy: error: rl-zoo's enjoy unpickles the run folder's model and "
            "reads its YAML with an unsafe loader, so it can run code from the folder: unsafe on untrusted "
            f"folders; pass {TRUST_FLAG} for a folder you made or trust",
            file=sys.stderr,
        )
        sys.exit(2)
    register_maskable_ppo()
    sys.argv = [f"rl_zoo3.{argv[0]}", *(a for a in argv[1:] if a != TRUST_FLAG)]
    if argv[0] == "train":
        from rl_zoo3.train import train

        train()
    else:
        from rl_zoo3.enjoy import enjoy

        enjoy()


if __name__ == "__main__":
    main()
