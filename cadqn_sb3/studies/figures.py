"""The studies' figures, like the paper's: mean +- std against the swept setting.
matplotlib (Agg backend) is imported only when a figure is drawn."""

import importlib.util
from pathlib import Path
from typing import Any

from cadqn_sb3.files import atomic_path


def can_draw() -> bool:
    """Whether matplotlib is installed (the robot-side install has no matplotlib)."""
    return importlib.util.find_spec("matplotlib") is not None


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    return path


def mission_figure(
    summary: list[dict[str, Any]], path: Path, title: str, x_axis: str, series: str | None, x_label: str, x_scale: float = 1.0
) -> Path:
    """Two panels: mission time mean +- std (failures count at the time limit) and the
    share of missions completed, against ``x_axis``, one line per value of ``series``."""
    plt = _pyplot()
    from matplotlib.ticker import MaxNLocator

    fig, (ax_t, ax_c) = plt.subplots(1, 2, figsize=(10, 4))
    groups = sorted({row[series] for row in summary}, key=str) if series else [None]
    for group in groups:
        rows = [r for r in summary if series is None or r[series] == group]
        x = [r[x_axis] * x_scale for r in rows]
        label = None if series is None else f"{group}"
        ax_t.errorbar(
            x, [r["time_mean_s"] for r in rows], yerr=[r["time_std_s"] for r in rows], marker="o", capsize=3, label=label
        )
        ax_c.plot(x, [r["completed_pct"] for r in rows], marker="o", label=label)
    runs = sorted({r["runs"] for r in summary})
    limit = summary[0]["time_limit_s"] if summary else None
    ax_t.set(xlabel=x_label, ylabel="mission time, s (mean ± std)", title=title)
    ax_c.set(
        xlabel=x_label,
        ylabel=f"missions completed within {limit:g} s, %" if limit else "missions completed, %",
        ylim=(-2, 102),
    )
    ax_c.set_title(f"runs per point: {', '.join(map(str, runs))}")
    integer_x = all(float(r[x_axis] * x_scale).is_integer() for r in summary)
    for ax in (ax_t, ax_c):
        ax.grid(alpha=0.3)
        if integer_x:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if series:
        ax_t.legend(title=series)
    fig.tight_layout()
    try:
        return _save(fig, path)
    finally:
        plt.close(fig)


def conflict_figure(summary: list[dict[str, Any]], path: Path, paper_pct: float) -> Path:
    """Collision-free share per robot count, one bar group per policy, with the paper's figure."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    policies = sorted({r["policy"] for r in summary})
    counts = sorted({r["n_robots"] for r in summary})
    width = 0.8 / max(1, len(policies))
    for p, policy in enumerate(policies):
        rows = {r["n_robots"]: r for r in summary if r["policy"] == policy}
        xs = [c + (p - (len(policies) - 1) / 2) * width for c in counts if c in rows]
        ax.bar(xs, [rows[c]["collision_free_pct"] for c in counts if c in rows], width, label=f"{policy}")
    ax.axhline(paper_pct, color="k", ls="--", lw=1, label=f"paper: {paper_pct} %")
    lows = [r["collision_free_pct"] for r in summary]
    ax.set_ylim(min([paper_pct, *lows]) - 1.0, 100.2)
    ax.set_xticks(counts)
    ax.set(xlabel="robots on the 2x2 board", ylabel="collision-free cases, %", title="Conflict policy: collision avoidance")
    ax.legend(title="conflict policy", loc="lower left")
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    try:
        return _save(fig, path)
    finally:
        plt.close(fig)
