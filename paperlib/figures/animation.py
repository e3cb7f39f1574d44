"""The robot in motion: GIF animations (matplotlib's PillowWriter, no ffmpeg) and the static
filmstrips that notebooks show in their place. Each frame is drawn by one function, so a
filmstrip shows exactly frames of its animation. They draw computed results only."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import PillowWriter
from PIL import Image

from .common import SCHEME_STYLE
from .position import draw_field, draw_robot, heading_tip, robot_corners

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping, Sequence

    from matplotlib.figure import Figure
    from numpy.typing import ArrayLike

__all__ = ["animate_heading_step", "animate_path", "plot_heading_step_filmstrip",
           "plot_path_filmstrip"]

#: the three poses drawn for each robot: style of the square. The camera's pose has the
#: colour of the scheme fed with it ("none"), the ghost that of the predictor, as in
#: :data:`paperlib.figures.common.SCHEME_STYLE`.
_POSES = {"true": dict(facecolor="0.75", edgecolor="k", fill=True, linewidth=1.0),
          "measured": dict(edgecolor=SCHEME_STYLE["none"]["color"], linewidth=1.2),
          "ghost": dict(edgecolor=SCHEME_STYLE["predictor"]["color"], linewidth=1.2,
                        linestyle="--")}
_POSE_LABELS = {"true": "true pose", "measured": "camera (late, noisy)",
                "ghost": "predicted (ghost)"}


def _heading_title(scheme):
    """Legend text of a heading loop (:data:`~paperlib.figures.common.SCHEME_STYLE`)."""
    return SCHEME_STYLE[scheme]["legend"] if scheme in SCHEME_STYLE else scheme


def _legend_handles():
    return [plt.Rectangle((0, 0), 1, 1, **({"fill": False} | _POSES[k])) for k in _POSES]


class _Robots:
    """The three squares of each panel, created once and moved frame by frame."""

    def __init__(self, axes, sources, robot_px, kinds=("true", "measured", "ghost")):
        self.robot_px = robot_px
        self.parts = []
        for ax, source in zip(axes, sources, strict=True):
            parts = {}
            for kind in kinds:
                if kind in source:
                    parts[kind] = draw_robot(ax, source[kind][0], robot_px, **_POSES[kind])
            self.parts.append((source, parts))
        self.artists = [a for _, parts in self.parts for pair in parts.values() for a in pair]

    def move(self, k):
        """Put every square and heading tick at its pose of sample ``k``.

        A pose with a non-finite entry hides its square and tick.

        Parameters
        ----------
        k : int
            Sample index [samples]; past a source's end its last pose is shown.
        """
        for source, parts in self.parts:
            for kind, (square, tick) in parts.items():
                pose = source[kind][min(k, len(source[kind]) - 1)]
                visible = bool(np.isfinite(pose).all())
                square.set_visible(visible)
                tick.set_visible(visible)
                if visible:
                    square.set_xy(robot_corners(pose, self.robot_px))
                    tip = heading_tip(pose, self.robot_px)
                    tick.set_data([pose[0], tip[0]], [pose[1], tip[1]])


def _heading_figure(motion, robot_px, zoom_px):
    schemes = list(motion)
    fig = plt.figure(figsize=(6.4, 4.2))
    grid = fig.add_gridspec(2, len(schemes), height_ratios=(1.5, 1.0))
    views = [fig.add_subplot(grid[0, i]) for i in range(len(schemes))]
    trace = fig.add_subplot(grid[1, :])
    for ax, s in zip(views, schemes, strict=True):
        x0, y0 = motion[s]["true"][0, :2]
        ax.set_xlim(x0 - zoom_px, x0 + zoom_px)
        ax.set_ylim(y0 + zoom_px, y0 - zoom_px)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(_heading_title(s), fontsize=8)
    robots = _Robots(views, [motion[s] for s in schemes], robot_px)
    lines = []
    for i, s in enumerate(schemes):
        m = motion[s]
        trace.plot(m["t"], m["true"][:, 2], color=f"C{i}", linewidth=0.8, alpha=0.35)
        (line,) = trace.plot([], [], color=f"C{i}", linewidth=1.4,
                             label=_heading_title(s))
        lines.append((line, m))
    trace.axhline(motion[schemes[0]]["setpoint"], color="0.5", linestyle=":", linewidth=0.8)
    trace.set_xlim(motion[schemes[0]]["t"][0], motion[schemes[0]]["t"][-1])
    trace.set_xlabel("t [s]")
    trace.set_ylabel(r"true $\theta$ [rad]")
    trace.legend(loc="lower right", fontsize=7)
    handles = _legend_handles()
    fig.legend(handles, [_POSE_LABELS[k] for k in _POSES], loc="upper center", ncol=3,
               fontsize=7, frameon=False)
    clock = fig.text(0.02, 0.965, "", fontsize=8)

    def draw(k):
        """Draw frame ``k``: robots at sample ``k``, traces up to it, the clock [s].

        Parameters
        ----------
        k : int
            Sample index [samples].
        """
        robots.move(k)
        for line, m in lines:
            line.set_data(m["t"][:k + 1], m["true"][:k + 1, 2])
        clock.set_text(f"t = {motion[schemes[0]]['t'][k]:.2f} s")

    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.11, top=0.86, hspace=0.3)
    return fig, draw, robots.artists + [line for line, _ in lines] + [clock]


def animate_heading_step(motion: Mapping[str, Mapping[str, Any]], path: str | os.PathLike[str],
                         robot_px: tuple[float, float], every: int = 3, fps: float = 12,
                         dpi: float = 120, zoom_px: float = 45.0) -> int:
    """Animate the heading step (Fig. 10) on the robot: true, measured and ghost poses.

    Parameters
    ----------
    motion : dict
        :func:`paperlib.position.motion.heading_step_motion`.
    path : path-like
        The GIF to write.
    robot_px : tuple
        Robot footprint ``(w, h)`` [px].
    every : int
        One frame every ``every`` control samples.
    fps : float
        Frames per second of the GIF.
    dpi : float
        Resolution (the figure is 6.4 x 4.2 in).
    zoom_px : float
        Half width of the view around the robot [px].

    Returns
    -------
    int
        Number of frames written.
    """
    fig, draw, moving = _heading_figure(motion, robot_px, zoom_px)
    frames = range(0, len(next(iter(motion.values()))["t"]), every)
    _write(fig, draw, moving, frames, path, fps, dpi)
    return len(frames)


def plot_heading_step_filmstrip(motion: Mapping[str, Mapping[str, Any]],
                                robot_px: tuple[float, float], times: Sequence[float],
                                zoom_px: float = 45.0) -> Figure:
    """A few frames of :func:`animate_heading_step` side by side (the robots' views only).

    Parameters
    ----------
    motion : dict
        :func:`paperlib.position.motion.heading_step_motion`.
    robot_px : tuple of float
        Robot footprint ``(w, h)`` [px].
    times : sequence of float
        Instants shown [s].
    zoom_px : float
        Half width of the view around the robot [px].

    Returns
    -------
    matplotlib.figure.Figure
    """
    schemes = list(motion)
    fig, axes = plt.subplots(len(schemes), len(times), figsize=(1.55 * len(times),
                                                                1.75 * len(schemes)),
                             squeeze=False)
    t = motion[schemes[0]]["t"]
    for j, when in enumerate(times):
        k = int(np.argmin(np.abs(t - when)))
        for i, s in enumerate(schemes):
            ax = axes[i, j]
            m = motion[s]
            x0, y0 = m["true"][0, :2]
            ax.set_xlim(x0 - zoom_px, x0 + zoom_px)
            ax.set_ylim(y0 + zoom_px, y0 - zoom_px)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.grid(False)
            for kind in _POSES:
                if np.isfinite(m[kind][k]).all():
                    draw_robot(ax, m[kind][k], robot_px, **_POSES[kind])
            if i == 0:
                ax.set_title(f"t = {t[k]:.2f} s", fontsize=8)
            if j == 0:
                ax.set_ylabel(_heading_title(s).replace(" + ", "\n+ ").replace(", ", ",\n"),
                              fontsize=7)
    handles = _legend_handles()
    fig.legend(handles, [_POSE_LABELS[k] for k in _POSES], loc="lower center", ncol=3,
               fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def _path_figure(panels, waypoints, start, field_px, robot_px, view_px):
    fig, axes = plt.subplots(1, len(panels), figsize=(3.3 * len(panels), 2.6), squeeze=False)
    axes = axes[0]
    points = np.vstack([np.asarray(start)[:2], waypoints])
    traces = []
    for ax, (title, source) in zip(axes, panels.items(), strict=True):
        draw_field(ax, field_px, view_px)
        ax.set_xlabel("")
        ax.tick_params(labelsize=6)
        ax.plot(points[:, 0], points[:, 1], color="0.6", linestyle="--", linewidth=0.8)
        ax.plot(*np.asarray(waypoints).T, "x", color="k", markersize=5)
        colour = SCHEME_STYLE[source["scheme"]]["color"]
        (trace,) = ax.plot([], [], color=colour, linewidth=1.1)
        traces.append((trace, source))
        ax.set_title(title, fontsize=8)
    robots = _Robots(axes, list(panels.values()), robot_px)
    handles = _legend_handles()
    fig.legend(handles, [_POSE_LABELS[k] for k in _POSES], loc="lower center", ncol=3,
               fontsize=7, frameon=False)
    t = next(iter(panels.values()))["t"]
    clock = fig.text(0.01, 0.95, "", fontsize=7)

    def draw(k):
        """Draw frame ``k``: robots at sample ``k``, paths up to it, the clock [s].

        Parameters
        ----------
        k : int
            Sample index [samples].
        """
        robots.move(k)
        for trace, source in traces:
            trace.set_data(source["true"][:k + 1, 0], source["true"][:k + 1, 1])
        clock.set_text(f"t = {t[k]:.2f} s")

    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.16, top=0.88, wspace=0.15)
    return fig, draw, robots.artists + [trace for trace, _ in traces] + [clock]


def animate_path(panels: Mapping[str, Mapping[str, Any]], waypoints: ArrayLike,
                 start: ArrayLike, path: str | os.PathLike[str], field_px: tuple[float, float],
                 robot_px: tuple[float, float], view_px: tuple[float, float] = (350.0, 200.0),
                 every: int = 6, fps: float = 10, dpi: float = 120) -> int:
    """Animate path following: per panel one robot's true, measured and ghost poses.

    Parameters
    ----------
    panels : dict
        Title -> dict with ``scheme``, ``t`` and arrays ``true``, ``measured``,
        ``ghost`` of shape ``(K, 3)`` (``ghost``: the pose the controller acted
        on, or any prediction to show).
    waypoints, start : array_like
        The path [px].
    path : path-like
        The GIF to write.
    field_px, robot_px, view_px : tuple
        Field, robot footprint and view [px].
    every, fps, dpi : see :func:`animate_heading_step`.

    Returns
    -------
    int
        Number of frames written.
    """
    fig, draw, moving = _path_figure(panels, waypoints, start, field_px, robot_px, view_px)
    frames = range(0, len(next(iter(panels.values()))["t"]), every)
    _write(fig, draw, moving, frames, path, fps, dpi)
    return len(frames)


def plot_path_filmstrip(panels: Mapping[str, Mapping[str, Any]], waypoints: ArrayLike,
                        start: ArrayLike, field_px: tuple[float, float],
                        robot_px: tuple[float, float], times: Sequence[float],
                        view_px: tuple[float, float] = (350.0, 200.0)) -> Figure:
    """Frames of :func:`animate_path` at a few instants: one row per panel, one column per instant.

    Parameters
    ----------
    panels : dict
        As for :func:`animate_path`.
    waypoints, start : array_like
        The path [px].
    field_px, robot_px, view_px : tuple of float
        Field, robot footprint and view ``(w, h)`` [px].
    times : sequence of float
        Instants shown [s].

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(len(panels), len(times), figsize=(2.3 * len(times),
                                                               1.55 * len(panels)),
                             squeeze=False, sharex=True, sharey=True)
    points = np.vstack([np.asarray(start)[:2], waypoints])
    for i, (title, source) in enumerate(panels.items()):
        t = source["t"]
        colour = SCHEME_STYLE[source["scheme"]]["color"]
        for j, when in enumerate(times):
            k = int(np.argmin(np.abs(t - when)))
            ax = axes[i, j]
            draw_field(ax, field_px, view_px)
            ax.set_xlabel("")
            ax.tick_params(labelsize=6)
            ax.plot(points[:, 0], points[:, 1], color="0.6", linestyle="--", linewidth=0.8)
            ax.plot(source["true"][:k + 1, 0], source["true"][:k + 1, 1], color=colour,
                    linewidth=1.0)
            for kind in _POSES:
                if np.isfinite(source[kind][k]).all():
                    draw_robot(ax, source[kind][k], robot_px, **_POSES[kind])
            if i == 0:
                ax.set_title(f"t = {t[k]:.1f} s", fontsize=8)
            if j == 0:
                ax.set_ylabel(title, fontsize=7)
    handles = _legend_handles()
    fig.legend(handles, [_POSE_LABELS[k] for k in _POSES], loc="lower center", ncol=3,
               fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


class _BlittingPillowWriter(PillowWriter):
    """PillowWriter that redraws only the moving artists of each frame.

    ``PillowWriter.grab_frame`` redraws the whole figure (axes, ticks, text)
    for every frame, about 0.2 s a frame on a slow machine; here the static
    part is rendered once and each frame restores it and draws the moving
    artists on top (matplotlib's blitting), then hands the image to
    PillowWriter, whose ``finish`` writes the GIF.
    """

    def __init__(self, moving, **kwargs):
        super().__init__(**kwargs)
        self._moving = moving

    def setup(self, fig, outfile, dpi=None):
        """Set up the writer, then render the static background once.

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            The figure to animate.
        outfile : path-like
            The GIF to write.
        dpi : float, optional
            Resolution [dots per inch]; default the figure's.
        """
        super().setup(fig, outfile, dpi=dpi)
        fig.set_dpi(self.dpi)
        for artist in self._moving:
            artist.set_animated(True)
        fig.canvas.draw()
        self._background = fig.canvas.copy_from_bbox(fig.bbox)

    def grab_frame(self, **savefig_kwargs):
        canvas = self.fig.canvas
        canvas.restore_region(self._background)
        for artist in self._moving:
            self.fig.draw_artist(artist)
        width, height = canvas.get_width_height()
        image = Image.frombuffer("RGBA", (width, height), bytes(canvas.buffer_rgba()), "raw",
                                 "RGBA", 0, 1)
        # a fixed palette: GIF needs one, and an adaptive one per frame costs more than the frame
        self._frames.append(image.convert("RGB").convert("P", palette=Image.Palette.WEB,
                                                         dither=Image.Dither.NONE))


def _write(fig, draw, moving, frames, path, fps, dpi):
    """Draw every frame into a GIF through PillowWriter, then close the figure."""
    writer = _BlittingPillowWriter(moving, fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k in frames:
            draw(k)
            writer.grab_frame()
    plt.close(fig)
