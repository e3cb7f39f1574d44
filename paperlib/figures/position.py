"""Figures of notebook 12: paths in the field drawn to scale, metrics against the dead time,
several robots swapping places. They draw computed results and compute nothing."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon, Rectangle

from ..orientation.schemes import SCHEME_LABELS
from .common import scheme_style

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from numpy.typing import ArrayLike

__all__ = ["draw_field", "draw_robot", "feed_style", "heading_tip", "plot_paths", "plot_swap",
           "plot_sweep", "robot_corners"]


def feed_style(scheme: str) -> dict[str, str]:
    """Colour and label of one feed of the position controller.

    Parameters
    ----------
    scheme : str
        ``"none"``, ``"predictor"`` or ``"observer"``
        (:data:`paperlib.orientation.schemes.PATH_SCHEMES`).

    Returns
    -------
    dict
        ``color`` (:data:`paperlib.figures.common.SCHEME_STYLE`) and ``label``
        (:data:`paperlib.orientation.schemes.SCHEME_LABELS`), keywords of ``ax.plot``.
    """
    return {"color": scheme_style(scheme)["color"], "label": SCHEME_LABELS[scheme]}


def draw_robot(ax: Axes, pose: Sequence[float] | np.ndarray, robot_px: tuple[float, float],
               **style: Any) -> tuple[Polygon, Line2D]:
    """A robot's square footprint at ``pose`` (``x, y`` [px], ``theta``) with a heading tick.

    Returns the polygon and the tick line so an animation can move them.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes in image coordinates [px].
    pose : array_like
        ``x, y`` [px], ``theta`` [rad].
    robot_px : tuple of float
        Footprint ``(w, h)`` [px].
    **style
        Keywords of :class:`matplotlib.patches.Polygon` (``edgecolor``, ``linewidth``, ...);
        the tick takes its ``edgecolor`` (or ``color``) and ``linestyle``.

    Returns
    -------
    square : matplotlib.patches.Polygon
        The footprint.
    tick : matplotlib.lines.Line2D
        The heading tick.
    """
    corners = robot_corners(pose, robot_px)
    square = Polygon(corners, closed=True, **({"fill": False} | style))
    ax.add_patch(square)
    tip = heading_tip(pose, robot_px)
    (tick,) = ax.plot([pose[0], tip[0]], [pose[1], tip[1]], color=style.get("edgecolor",
                      style.get("color", "k")), linewidth=1.0, linestyle=style.get("linestyle",
                                                                                      "-"))
    return square, tick


def robot_corners(pose: Sequence[float] | np.ndarray,
                  robot_px: tuple[float, float]) -> np.ndarray:
    """Corners of a robot's square footprint in the image.

    Parameters
    ----------
    pose : array_like
        ``x, y`` [px], ``theta`` [rad].
    robot_px : tuple
        Footprint ``(w, h)`` [px]: the robot's side in x and in y pixels.

    Returns
    -------
    numpy.ndarray
        Shape ``(4, 2)`` [px].
    """
    x, y, th = pose
    w, h = robot_px
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * 0.5
    c, s = np.cos(th), np.sin(th)
    # the footprint is square in metres: scale the rotated square by the camera's px per m
    dx = local[:, 0] * c - local[:, 1] * s
    dy = local[:, 0] * s + local[:, 1] * c
    return np.column_stack([x + dx * w, y + dy * h])


def heading_tip(pose: Sequence[float] | np.ndarray,
                robot_px: tuple[float, float]) -> tuple[float, float]:
    """End of the heading tick: 0.75 of the footprint ahead of the centre.

    Parameters
    ----------
    pose : array_like
        ``x, y`` [px], ``theta`` [rad].
    robot_px : tuple
        Footprint ``(w, h)`` [px].

    Returns
    -------
    tuple of float
        ``(x, y)`` [px].
    """
    x, y, th = pose
    return x + 0.75 * robot_px[0] * np.cos(th), y + 0.75 * robot_px[1] * np.sin(th)


def draw_field(ax: Axes, field_px: tuple[float, float], view_px: tuple[float, float]) -> None:
    """The field's outline in image coordinates (y grows downwards), to scale.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    field_px : tuple
        Field size ``(w, h)`` [px].
    view_px : tuple
        Part of the image shown, ``(w, h)`` from the origin [px].
    """
    ax.add_patch(Rectangle((0, 0), *field_px, fill=False, linewidth=1.5, color="0.3"))
    ax.set_xlim(0, view_px[0])
    ax.set_ylim(view_px[1], 0)                 # image coordinates: y grows downwards
    ax.set_aspect("equal")
    ax.set_xlabel("x [px]")


def plot_paths(panels: Mapping[str, Mapping[str, np.ndarray]], waypoints: ArrayLike,
               start: ArrayLike, field_px: tuple[float, float], robot_px: tuple[float, float],
               view_px: tuple[float, float] = (350.0, 200.0), every: int = 40,
               ncols: int = 2) -> Figure:
    """Actual trajectories in the field, drawn to scale, one panel per group of runs.

    Parameters
    ----------
    panels : dict
        Panel title -> ``{scheme: array (K, 3)}`` of actual poses ``x, y`` [px], ``theta``.
    waypoints : array_like
        Shape ``(w, 2)`` [px].
    start : array_like
        Start pose ``(x, y, theta)``.
    field_px, robot_px, view_px : tuple
        Field size, robot footprint ``(w, h)`` and the part of the image shown [px].
    every : int
        Draw the robot every ``every`` samples.
    ncols : int
        Panels per row (two: each panel stays legible at a page's width). The legend
        takes the first free panel of the grid, else a line below it.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(panels)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    width = 4.2 * ncols
    # per row: the field drawn to scale in about 3.5 in of a panel's width, plus its labels;
    # a line for the legend below when no panel is free
    height = nrows * (3.5 * view_px[1] / view_px[0] + 0.8) + (0.5 if n == nrows * ncols else 0)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False)
    points = np.vstack([np.asarray(start)[:2], waypoints])
    for ax, (title, runs) in zip(axes.flat, panels.items(), strict=False):
        draw_field(ax, field_px, view_px)
        ax.plot(points[:, 0], points[:, 1], color="0.6", linestyle="--", linewidth=1.0,
                label="path")
        ax.plot(*np.asarray(waypoints).T, "x", color="k", markersize=6)
        for scheme, poses in runs.items():
            style = feed_style(scheme)
            ax.plot(poses[:, 0], poses[:, 1], color=style["color"], linewidth=1.2,
                    label=style["label"])
            for k in range(0, len(poses), every):
                draw_robot(ax, poses[k], robot_px, edgecolor=style["color"], linewidth=0.6,
                           alpha=0.6)
        ax.set_title(title, fontsize=9)
    for ax in axes.flat[n:]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    for ax in axes[:, 0]:
        ax.set_ylabel("y [px]")
    if n < axes.size:                          # a free panel: the legend goes there
        axes.flat[n].legend(handles, labels, loc="center", frameon=False)
        fig.tight_layout()
    else:
        fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False)
        fig.tight_layout(rect=(0, 0.5 / height, 1, 1))
    return fig


def plot_sweep(summary: pd.DataFrame, metrics: Sequence[str],
               labels: Mapping[str, str] | None = None) -> Figure:
    """Metrics against the dead time: median and range over the seeds, one line per scheme.

    Parameters
    ----------
    summary : pandas.DataFrame
        Index ``(delay, scheme)``; for each metric ``m`` the columns ``(m, "median")``,
        ``(m, "min")`` and ``(m, "max")`` (a ``groupby(...).agg(["median", "min", "max"])``).
    metrics : sequence of str
        Metrics to draw, one panel each.
    labels : dict, optional
        Axis label of each metric.

    Returns
    -------
    matplotlib.figure.Figure
    """
    labels = labels or {}
    fig, axes = plt.subplots(1, len(metrics), figsize=(2.6 * len(metrics), 2.8), squeeze=False)
    delays = sorted(summary.index.get_level_values(0).unique())
    schemes = list(dict.fromkeys(summary.index.get_level_values(1)))
    for ax, m in zip(axes[0], metrics, strict=True):
        for i, s in enumerate(schemes):
            rows = summary.xs(s, level=1).reindex(delays)
            med = rows[(m, "median")].to_numpy(dtype=float)
            low = med - rows[(m, "min")].to_numpy(dtype=float)
            high = rows[(m, "max")].to_numpy(dtype=float) - med
            offset = (i - (len(schemes) - 1) / 2) * 0.35
            ax.errorbar(np.asarray(delays) + offset, med, yerr=[low, high], marker="o",
                        capsize=3, **feed_style(s))
        ax.set_xticks(delays)
        ax.set_xlabel("dead time d [samples]")
        ax.set_ylabel(labels.get(m, m))
    axes[0, 0].legend(loc="upper left")
    fig.tight_layout()
    return fig


def plot_swap(panels: Mapping[str, np.ndarray],
              goals: Sequence[Sequence[float]] | np.ndarray | Mapping[str, ArrayLike],
              field_px: tuple[float, float], robot_px: tuple[float, float],
              view_px: tuple[float, float, float, float] | None = None, every: int = 40,
              ncols: int = 3, t: ArrayLike | None = None,
              stamps: Sequence[float] | None = None) -> Figure:
    """Several robots swapping places: the trajectories of each field, to scale.

    Parameters
    ----------
    panels : dict
        Panel title -> array ``(K, r, 3)`` of the actual poses of the ``r`` robots.
    goals : array_like or dict
        Shape ``(r, 2)`` [px], the same for every panel, or panel title -> ``(r, 2)``.
    field_px, robot_px : tuple
        Field size and robot footprint [px].
    view_px : tuple, optional
        ``(x0, x1, y0, y1)`` shown; default the whole field.
    every : int
        Without ``t``: draw the robots every ``every`` samples.
    ncols : int
        Panels per row.
    t : array_like, optional
        Sample times [s], shape ``(K,)``: the footprints are then drawn at the
        ``stamps`` and each carries its time.
    stamps : sequence of float, optional
        Times of the footprints [s] (with ``t``); default every whole second of the run.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(panels)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    x0, x1, y0, y1 = view_px or (0, field_px[0], 0, field_px[1])
    if t is not None:
        t = np.asarray(t, dtype=float)
        stamps = np.arange(0.0, t[-1] + 1e-9, 1.0) if stamps is None else np.asarray(stamps)
        if stamps.size and not (t[0] - 1e-9 <= stamps.min() and stamps.max() <= t[-1] + 1e-9):
            raise ValueError(f"stamps must lie within the run, {t[0]:g} to {t[-1]:g} s; got "
                             f"{stamps.min():g} to {stamps.max():g} s.")
        samples = np.abs(t[:, None] - stamps[None]).argmin(axis=0)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.6 * nrows * (y1 - y0)
                                                    / (x1 - x0) + 0.5 * nrows), squeeze=False)
    for ax, (title, poses) in zip(axes.flat, panels.items(), strict=False):
        draw_field(ax, field_px, field_px)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y1, y0)
        marks = np.asarray(goals[title] if hasattr(goals, "keys") else goals)
        drawn = range(0, len(poses), every) if t is None else samples
        for r in range(poses.shape[1]):
            colour = f"C{r + 4}"
            ax.plot(poses[:, r, 0], poses[:, r, 1], color=colour, linewidth=1.1)
            ax.plot(*marks[r], "x", color=colour, markersize=7)
            for k in drawn:
                draw_robot(ax, poses[k, r], robot_px, edgecolor=colour, linewidth=0.6,
                           alpha=0.5)
                if t is not None:
                    ax.annotate(f"{round(float(t[k]), 1):g}", poses[k, r, :2], fontsize=7,
                                color=colour, ha="center", va="center", fontweight="bold",
                                in_layout=False)         # inside the axes: no layout cost
        ax.set_title(title, fontsize=9)
    for ax in axes.flat[n:]:
        ax.axis("off")
    if t is not None:
        fig.text(0.99, 0.005, "numbers: time of the footprint [s]", ha="right", va="bottom",
                 fontsize=7)
    fig.tight_layout(rect=(0, 0.03 if t is not None else 0, 1, 1))
    return fig
