"""The paper's convergence curve (mean return over the last 100 episodes) from rl-zoo runs."""

from pathlib import Path

import numpy as np

from cadqn_sb3.files import atomic_path


def read_run(run: Path) -> tuple[np.ndarray, np.ndarray]:
    """Episode returns and lengths of an rl-zoo run, in the order the episodes ended over
    all its training envs (SB3's ``load_results`` of its ``<rank>.monitor.csv`` files)."""
    from stable_baselines3.common.monitor import LoadMonitorResultsError, load_results

    try:
        episodes = load_results(str(run))
    except LoadMonitorResultsError:
        raise FileNotFoundError(f"no monitor CSV in {run}") from None
    return episodes["r"].to_numpy(dtype=float), episodes["l"].to_numpy(dtype=int)


def rolling_mean(values: np.ndarray, window: int = 100) -> np.ndarray:
    """Mean of the last ``window`` values at every index (fewer at the start)."""
    csum = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(idx - window, 0)
    return (csum[idx] - csum[lo]) / (idx - lo)


def plot_curve(stages: list[tuple[str, Path]], out: Path, title: str, window: int = 100) -> None:
    """Plot the rolling mean return of consecutive training stages (label, run folder) to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    offset = 0
    for label, run in stages:
        returns, lengths = read_run(run)
        steps = offset + np.cumsum(lengths)
        ax.plot(steps, rolling_mean(returns, window), label=label, lw=1)
        offset = int(steps[-1])
        ax.axvline(offset, color="grey", lw=0.5, ls=":")
    ax.axhline(0.9, color="k", lw=0.8, ls="--", label="best return 0.9")
    ax.set_xlabel("training steps")
    ax.set_ylabel(f"mean return, last {window} episodes")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
