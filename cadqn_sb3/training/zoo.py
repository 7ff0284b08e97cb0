"""rl-zoo's own scripts with the plugin loaded: ``train`` and ``enjoy`` with MaskablePPO
(sb3-contrib) available as ``--algo ppo_mask``, which rl-zoo's algorithm table lacks
(rl_zoo3 2.9); ``record_video``, which has no ``--gym-packages``; and
``plots.plot_train``, which only shows its figure, with ``-o FILE`` to save it (headless).

    python -m cadqn_sb3.training.zoo train --algo ppo_mask --env CADQN-Mission-v0 \\
        --gym-packages cadqn_sb3 -conf zoo_configs/ppo_mask.yml -n 20000
    python -m cadqn_sb3.training.zoo enjoy --algo ppo_mask --env CADQN-Mission-v0 \\
        --gym-packages cadqn_sb3 -f logs --no-render --trust-checkpoint
    python -m cadqn_sb3.training.zoo record_video --algo dqn --env CADQN-ConflictFree-v0 \\
        -f "$(python -c 'import cadqn_sb3; print(cadqn_sb3.pretrained_zoo_folder())')" --exp-id 1 -n 200 -o videos \\
        --trust-checkpoint
    python -m cadqn_sb3.training.zoo plot_train -o curve.png -a dqn -e CADQN-ConflictFree-v0 -f logs -y success

Everything else is rl-zoo's command line unchanged (its scripts are called, not copied);
importing this module registers the plugin's envs (``import cadqn_sb3``).

rl-zoo's ``enjoy`` and ``record_video`` read the run folder's ``config.yml`` and
``args.yml`` with PyYAML's ``UnsafeLoader``, import and call the class paths they name
(env wrappers, callbacks) and unpickle the model ``.zip`` and ``vecnormalize.pkl``: any
of these files can run code. So they run here only with ``--trust-checkpoint`` (taken
off before rl-zoo sees the options), for run folders one made or trusts.
"""

import argparse
import runpy
import sys

#: The name rl-zoo's ``--algo`` gets for MaskablePPO.
MASKABLE_PPO = "ppo_mask"
COMMANDS = ("train", "enjoy", "record_video", "plot_train")
#: The commands that load a run folder (rl-zoo unpickles it), and the flag that allows them.
LOADING_COMMANDS = ("enjoy", "record_video")
TRUST_FLAG = "--trust-checkpoint"


def register_maskable_ppo() -> None:
    """Add MaskablePPO to rl-zoo's algorithm table (idempotent)."""
    from rl_zoo3.utils import ALGOS
    from sb3_contrib import MaskablePPO

    ALGOS.setdefault(MASKABLE_PPO, MaskablePPO)


def plot_train(argv: list[str]) -> None:
    """``rl_zoo3.plots.plot_train`` on the Agg backend, its figure saved to ``-o FILE``
    (any format matplotlib writes, by the file's suffix)."""
    parser = argparse.ArgumentParser(prog="python -m cadqn_sb3.training.zoo plot_train", add_help=False)
    parser.add_argument("-o", "--output", required=True, help="the image file to write (e.g. curve.png)")
    args, rest = parser.parse_known_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rl_zoo3.plots.plot_train import plot_train as zoo_plot_train

    from cadqn_sb3.files import atomic_path

    sys.argv = ["rl_zoo3.plots.plot_train", *rest]
    zoo_plot_train()
    with atomic_path(args.output) as tmp:
        plt.gcf().savefig(tmp)
    print(f"wrote {args.output}")


def main(argv: list[str] | None = None) -> None:
    """``zoo {train|enjoy|record_video|plot_train} [rl-zoo options]``."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in COMMANDS:
        sys.exit(f"usage: python -m cadqn_sb3.training.zoo {{{'|'.join(COMMANDS)}}} [rl-zoo options] (got {argv[:1]})")
    command, rest = argv[0], argv[1:]
    if command in LOADING_COMMANDS and TRUST_FLAG not in rest:
        print(
            f"python -m cadqn_sb3.training.zoo {command}: error: rl-zoo's {command} unpickles the run folder's model "
            "and reads its YAML with an unsafe loader, so it can run code from the folder: unsafe on untrusted "
            f"folders; pass {TRUST_FLAG} for a folder you made or trust",
            file=sys.stderr,
        )
        sys.exit(2)
    if command == "plot_train":
        plot_train(rest)
        return
    register_maskable_ppo()
    sys.argv = [f"rl_zoo3.{command}", *(a for a in rest if a != TRUST_FLAG)]
    runpy.run_module(f"rl_zoo3.{command}", run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
