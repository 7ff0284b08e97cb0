"""Pictures of a mission, like the paper's figures: the area, the targets (SRT circles,
MRT squares; red while live, green once neutralised), each robot's path with its start
and end, and the HALE's path. matplotlib is imported only here, when a picture is made.
"""

from pathlib import Path

import numpy as np

from cadqn_sb3.files import atomic_path
from cadqn_sb3.runtime.mission import MissionResult


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw(ax, result: MissionResult, upto: int) -> None:
    tr = result.trajectory
    w, h = result.config.area
    ax.clear()
    ax.set_xlim(-2, w + 2)
    ax.set_ylim(-2, h + 2)
    ax.set_aspect("equal")
    ax.add_patch(_rect(w, h))
    need = tr.need[upto]
    for j, (x, y) in enumerate(tr.targets):
        marker = "s" if tr.initial_need[j] > 1 else "o"
        colour = "tab:green" if need[j] == 0 else "tab:red"
        ax.plot(x, y, marker, color=colour, markersize=7, markeredgecolor="k", zorder=3)
        if tr.initial_need[j] > 1 and need[j] > 0:
            ax.annotate(str(need[j]), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
    colours = _pyplot().get_cmap("tab10" if tr.positions.shape[1] <= 10 else "tab20")
    for i in range(tr.positions.shape[1]):
        path = tr.positions[: upto + 1, i]
        c = colours(i % colours.N)
        ax.plot(path[:, 0], path[:, 1], "-", color=c, linewidth=1.0, label=f"R{i + 1}")
        ax.plot(*path[0], "^", color=c, markersize=5)
        ax.plot(*path[-1], "o", color=c, markersize=4, markeredgecolor="k")
    hale = tr.hale[: upto + 1]
    ax.plot(hale[:, 0], hale[:, 1], "--", color="0.3", linewidth=1.0, label="HALE")
    r = result.config.swarm_radius
    ax.add_patch(_rect(2 * r, 2 * r, hale[-1] - r, dashed=True))
    ax.set_title(f"t = {tr.time[upto]:.1f} s, neutralised {int((need == 0).sum())}/{len(need)}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _rect(w: float, h: float, corner=(0.0, 0.0), dashed: bool = False):
    from matplotlib.patches import Rectangle

    return Rectangle(corner, w, h, fill=False, linestyle="--" if dashed else "-", edgecolor="0.5" if dashed else "k")


def save_png(result: MissionResult, path: str | Path) -> Path:
    """Write the whole mission's trajectory picture to ``path`` (atomically)."""
    plt = _pyplot()
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7.6, 6.4))
    _draw(ax, result, len(result.trajectory.time) - 1)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=6, ncol=1 + result.config.n_robots // 16)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return path


def save_gif(result: MissionResult, path: str | Path, fps: int = 10, max_frames: int = 200) -> Path:
    """Animate the mission to a GIF at ``path`` with matplotlib's PillowWriter
    (atomically); ``ValueError`` if pillow is not installed."""
    try:
        import PIL  # noqa: F401
    except ImportError:
        raise ValueError("--gif needs pillow (pip install pillow); the PNG needs only matplotlib") from None
    from matplotlib.animation import FuncAnimation, PillowWriter

    plt = _pyplot()
    path = Path(path)
    n = len(result.trajectory.time)
    frames = np.unique(np.linspace(0, n - 1, min(n, max_frames)).astype(int))
    fig, ax = plt.subplots(figsize=(5, 5))
    anim = FuncAnimation(fig, lambda k: _draw(ax, result, int(k)), frames=frames)
    with atomic_path(path) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path
