"""Pictures of a mission, drawn from its :class:`~cadqn_sb3.runtime.trace.Trace` alone,
like the paper's figures: the area, the targets (SRT circles, MRT squares with the visits
they still need; red while live, green once neutralised), each robot's path with its
start (circle) and end (triangle along its heading, or a cross for a robot lost), the
HALE's path (dashed black) and the swarm box around it.

:func:`save_png` draws the whole mission, :func:`render_rgb` the same as an array;
:func:`save_gif` animates it. matplotlib is
imported only inside them, through its object API (``Figure`` on an Agg canvas): no
pyplot, no global backend switch, so drawing works headless and leaves a notebook's
backend alone. Both write atomically and leave nothing behind on error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cadqn_sb3.files import atomic_path
from cadqn_sb3.runtime.trace import Trace

__all__ = ["render_rgb", "save_gif", "save_png"]

#: The final picture: a 7 x 7 in figure at 120 dpi (840 x 840 px).
PNG_INCHES, PNG_DPI = 7.0, 120
#: The animation: 6 x 6 in at 90 dpi (540 x 540 px).
GIF_INCHES, GIF_DPI = 6.0, 90

LIVE, NEUTRALISED = "tab:red", "tab:green"
HALE_COLOUR, BOX_COLOUR = "k", "0.45"


def save_png(trace: Trace, path: str | Path, title: str | None = None) -> Path:
    """Draw the whole mission to a PNG at ``path`` (atomically) and return ``path``.

    Every robot's path goes through all the samples; targets show their final state;
    the swarm box is the last one (around the HALE's last position).

    :param trace: the mission.
    :param path: the file to write; its folder must exist.
    :param title: a first title line; the second always gives the final time, the
        targets neutralised and the robots still alive.
    """
    with atomic_path(path) as tmp:
        fig = _figure(PNG_INCHES, PNG_DPI)
        _Scene(fig, trace, title=title, trail_seconds=None, fontsize=8).show(trace.n_samples - 1)
        fig.savefig(tmp, format="png", dpi=PNG_DPI)
    return Path(path)


def render_rgb(trace: Trace, inches: float = 5.0, dpi: float = 80, title: str | None = None) -> np.ndarray:
    """The picture :func:`save_png` draws, as an ``(H, W, 3)`` uint8 array (an
    environment's ``rgb_array`` frame; 400 x 400 px by default)."""
    fig = _figure(inches, dpi)
    _Scene(fig, trace, title=title, trail_seconds=None, fontsize=7).show(trace.n_samples - 1)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def save_gif(
    trace: Trace,
    path: str | Path,
    fps: float = 10,
    seconds_per_frame: float = 1.0,
    *,
    title: str | None = None,
    trail_seconds: float | None = 10.0,
    max_frames: int | None = 300,
) -> Path:
    """Animate the mission to a GIF at ``path`` (atomically) and return ``path``.

    One frame every ``seconds_per_frame`` of mission time (the sample at or just after
    it) plus the last sample. Each frame shows the robots where they are, the last
    ``trail_seconds`` of their paths in full colour over a faint line for all of it
    before, the HALE's path so far, the swarm box at that time, the targets in their
    state at that time, and the time in the title. A 120 s mission at the defaults is
    121 frames of 540 x 540 px, well under 1 MB.

    :param trace: the mission.
    :param path: the file to write; its folder must exist.
    :param fps: frames per second of the animation (> 0).
    :param seconds_per_frame: mission time between frames (s, > 0).
    :param title: a first title line above the time.
    :param trail_seconds: how much path is drawn in full colour (s, > 0); ``None``
        draws it all that way.
    :param max_frames: at most this many frames (evenly spread, the last kept);
        ``None`` for no limit.
    """
    if not fps > 0:
        raise ValueError(f"fps: expected frames per second > 0, got {fps}")
    if not seconds_per_frame > 0:
        raise ValueError(f"seconds_per_frame: expected mission seconds > 0, got {seconds_per_frame}")
    if trail_seconds is not None and not trail_seconds > 0:
        raise ValueError(f"trail_seconds: expected seconds > 0 or None (all the path), got {trail_seconds}")
    if max_frames is not None and max_frames < 1:
        raise ValueError(f"max_frames: expected at least 1 or None, got {max_frames}")
    with atomic_path(path) as tmp:
        images = _gif_frames(trace, _frame_samples(trace.t, seconds_per_frame, max_frames), title, trail_seconds)
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=max(round(float(1000 / fps)), 10),
            loop=0,
        )
    return Path(path)


def _gif_frames(trace: Trace, frames: np.ndarray, title: str | None, trail_seconds: float | None) -> list[Any]:
    """The GIF's frames, one palette image per sample index in ``frames``."""
    from PIL import Image  # pillow: a dependency of matplotlib

    fig = _figure(GIF_INCHES, GIF_DPI)
    scene = _Scene(fig, trace, title=title, trail_seconds=trail_seconds, fontsize=7)
    # One palette made of the colours drawn (an adaptive one merges the few pixels of a
    # robot's colour away), no dithering: unchanged pixels stay equal between frames,
    # which is what GIF compresses well.
    palette = Image.new("P", (1, 1))
    palette.putpalette(_palette(scene.colours))
    # Blitting: draw what never moves (axes, area, starts, legend) once, then for each
    # frame paste it back and draw only the artists that move.
    canvas = fig.canvas
    for artist in scene.moving:
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        canvas.restore_region(background)
        scene.show(int(k))
        for artist in scene.moving:
            fig.draw_artist(artist)
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
        images.append(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
    return images


def _palette(robot_colours: list[tuple[float, ...]]) -> list[int]:
    """A GIF palette (256 RGB triples, flat) for a mission picture: a grey ramp, and
    each colour drawn with its blends towards white (antialiasing, faint paths) and
    towards black (marker edges)."""
    from matplotlib.colors import to_rgb

    base = [to_rgb(c) for c in (*robot_colours, LIVE, NEUTRALISED, BOX_COLOUR, "0.55")]
    entries = [(g, g, g) for g in np.linspace(0.0, 1.0, 17)]
    for c in base:
        c = np.asarray(c)
        entries += [tuple(a * c + (1 - a)) for a in (1.0, 0.75, 0.5, 0.3, 0.15)]
        entries.append(tuple(0.5 * c))
    flat = (np.clip(np.round(np.asarray(entries[:256]) * 255), 0, 255).astype(int)).ravel().tolist()
    return flat + [0] * (768 - len(flat))


def _frame_samples(t: np.ndarray, seconds_per_frame: float, max_frames: int | None) -> np.ndarray:
    """Sample indices of the GIF's frames: the first sample at or after each multiple of
    ``seconds_per_frame``, and the last sample."""
    times = t[0] + np.arange(0.0, t[-1] - t[0] + 1e-9, seconds_per_frame)
    frames = np.unique(np.append(np.searchsorted(t, times - 1e-9), len(t) - 1))
    frames = frames[frames < len(t)]
    if max_frames is not None and len(frames) > max_frames:
        frames = frames[np.unique(np.linspace(0, len(frames) - 1, max_frames).round().astype(int))]
    return frames


def _figure(inches: float, dpi: float) -> Any:
    """A matplotlib figure on an Agg canvas (headless, outside pyplot's figure list)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(inches, inches), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _robot_colours(n: int) -> list[tuple[float, ...]]:
    """A colour per robot: tab10 (tab20 beyond 8 robots) without its reds and greens,
    which mean a target's state; repeated beyond 16 robots."""
    from matplotlib import colormaps

    name, skip = ("tab10", {2, 3}) if n <= 8 else ("tab20", {4, 5, 6, 7})
    cmap = colormaps[name]
    colours = [cmap(i) for i in range(cmap.N) if i not in skip]
    return [colours[i % len(colours)] for i in range(n)]


class _Scene:
    """The artists of one mission picture, built once; :meth:`show` moves them to a
    sample (so the GIF updates data instead of redrawing the axes for each frame)."""

    def __init__(self, fig: Any, trace: Trace, title: str | None, trail_seconds: float | None, fontsize: float) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch, Rectangle

        self.trace, self.title, self.trail = trace, title, trail_seconds
        n = trace.n_robots
        samples = np.arange(trace.n_samples)[:, None]
        # Last sample up to each time at which each robot was alive (-1: not yet).
        self.last_alive = np.maximum.accumulate(np.where(trace.alive, samples, -1), axis=0)

        ax = self.ax = fig.add_subplot()
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)", fontsize=fontsize)
        ax.set_ylabel("y (m)", fontsize=fontsize)
        ax.tick_params(labelsize=fontsize)
        w, h = trace.area
        ax.add_patch(Rectangle((0.0, 0.0), w, h, fill=False, edgecolor="k", linewidth=1.0))
        ax.set_xlim(*self._limits(0))
        ax.set_ylim(*self._limits(1))

        self.colours = _robot_colours(n)
        self.history, self.paths, self.ends = [], [], []
        for i, c in enumerate(self.colours):
            if self.trail is not None:
                self.history.append(ax.plot([], [], "-", color=c, linewidth=0.8, alpha=0.3)[0])
            self.paths.append(ax.plot([], [], "-", color=c, linewidth=1.1)[0])
            ax.plot(*trace.robots[0, i], "o", color=c, markersize=4.5, markeredgecolor="k", markeredgewidth=0.5)
            self.ends.append(ax.plot([], [], color=c, markersize=7, markeredgecolor="k", markeredgewidth=0.6, zorder=5)[0])

        self.hale_path = ax.plot([], [], "--", color=HALE_COLOUR, linewidth=1.2)[0]
        self.hale_now = ax.plot([], [], "P", color=HALE_COLOUR, markersize=7, zorder=5)[0]
        r = trace.swarm_radius
        self.box = Rectangle((0.0, 0.0), 2 * r, 2 * r, fill=False, edgecolor=BOX_COLOUR, linestyle="-.", linewidth=1.2)
        ax.add_patch(self.box)

        mrt = trace.initial_need > 1
        self.srt_index, self.mrt_index = np.flatnonzero(~mrt), np.flatnonzero(mrt)
        self.srt = ax.scatter(*trace.targets[~mrt].T, marker="o", s=42, edgecolors="k", linewidths=0.6, zorder=4)
        self.mrt = ax.scatter(*trace.targets[mrt].T, marker="s", s=52, edgecolors="k", linewidths=0.6, zorder=4)
        self.labels = [
            ax.annotate("", trace.targets[j], xytext=(4, 4), textcoords="offset points", fontsize=fontsize - 1, zorder=6)
            for j in self.mrt_index
        ]
        self.heading = ax.set_title("", fontsize=fontsize + 1)
        #: What :meth:`show` changes (drawn in this order over the still background).
        self.moving = [*self.history, *self.paths, self.hale_path, self.box, self.srt, self.mrt, *self.labels]
        self.moving += [*self.ends, self.hale_now, self.heading]

        grey = "0.55"
        legend = [
            Line2D([], [], color=grey, linewidth=1.1, marker="^", markersize=6, markeredgecolor="k", label="robot path, end"),
            Line2D([], [], color=grey, linestyle="", marker="o", markersize=4.5, markeredgecolor="k", label="robot start"),
            Line2D([], [], color=grey, linestyle="", marker="x", markersize=6, label="robot lost"),
            Line2D([], [], color=HALE_COLOUR, linestyle="--", marker="P", markersize=6, label="HALE path"),
            Line2D([], [], color=BOX_COLOUR, linestyle="-.", label="swarm box"),
            Line2D([], [], color="w", linestyle="", marker="o", markersize=6, markeredgecolor="k", label="SRT"),
            Line2D([], [], color="w", linestyle="", marker="s", markersize=6, markeredgecolor="k", label="MRT (visits left)"),
            Patch(facecolor=LIVE, edgecolor="k", label="live"),
            Patch(facecolor=NEUTRALISED, edgecolor="k", label="neutralised"),
        ]
        fig.legend(handles=legend, loc="outside lower center", ncol=5, fontsize=fontsize - 1, frameon=False)
        # Lay out once (with the last sample's title, the longest), then freeze: every
        # frame keeps the same axes.
        self.show(trace.n_samples - 1)
        fig.canvas.draw()
        fig.set_layout_engine("none")

    def _limits(self, axis: int) -> tuple[float, float]:
        """The view along ``axis``: the area, every position a robot had while alive,
        the HALE's path and the swarm box around it, plus a small margin."""
        tr = self.trace
        points = [0.0, tr.area[axis], tr.robots[0, :, axis], tr.robots[..., axis][tr.alive]]
        points += [tr.hale[:, axis] - tr.swarm_radius, tr.hale[:, axis] + tr.swarm_radius]
        values = np.concatenate([np.ravel(p) for p in points])
        values = values[np.isfinite(values)]
        lo, hi = float(values.min()), float(values.max())
        margin = 0.03 * max(hi - lo, 1.0)
        return lo - margin, hi + margin

    def show(self, k: int) -> None:
        """Move every artist to sample ``k``."""
        tr = self.trace
        # (The nanosecond spares a sample lost to rounding: 7.000000000000001 - 2 s.)
        start = 0 if self.trail is None else int(np.searchsorted(tr.t, tr.t[k] - self.trail - 1e-9))
        for i in range(tr.n_robots):
            # A robot lost is drawn up to the last sample it was alive.
            last = int(self.last_alive[k, i])
            path = tr.robots[: last + 1, i]
            self.paths[i].set_data(path[start:, 0], path[start:, 1])
            if self.history:
                self.history[i].set_data(path[: start + 1, 0], path[: start + 1, 1])
            end = self.ends[i]
            if last < 0:
                end.set_data([], [])
                continue
            end.set_data([path[-1, 0]], [path[-1, 1]])
            if tr.alive[k, i]:
                # A triangle's point is up at angle 0: turn it to the heading.
                end.set_marker((3, 0, float(np.degrees(tr.headings[k, i])) - 90.0))
                end.set_markeredgecolor("k")
                end.set_markeredgewidth(0.6)
            else:
                end.set_marker("x")
                end.set_markeredgecolor(self.colours[i])
                end.set_markeredgewidth(1.8)

        hale = tr.hale[: k + 1]
        self.hale_path.set_data(hale[:, 0], hale[:, 1])
        self.hale_now.set_data([hale[-1, 0]], [hale[-1, 1]])
        self.box.set_xy(tuple(hale[-1] - tr.swarm_radius))

        need = tr.need[k]
        colour = np.where(need == 0, NEUTRALISED, LIVE)
        self.srt.set_facecolors(colour[self.srt_index])
        self.mrt.set_facecolors(colour[self.mrt_index])
        for label, j in zip(self.labels, self.mrt_index, strict=True):
            label.set_text(str(need[j]) if need[j] > 0 else "")

        status = (
            f"t = {tr.t[k]:.1f} s, neutralised {int(np.count_nonzero(need == 0))}/{tr.n_targets}, "
            f"robots {int(np.count_nonzero(tr.alive[k]))}/{tr.n_robots}"
        )
        self.heading.set_text(status if self.title is None else f"{self.title}\n{status}")
