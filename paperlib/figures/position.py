"""Figures of notebook 10: paths in the field drawn to scale, metrics against the dead time,
several robots swapping places. They draw computed results and compute nothing."""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon, Rectangle

__all__ = ["SCHEME_STYLE", "draw_robot", "plot_paths", "plot_swap", "plot_sweep"]

#: Colour and label of each feed of the position controller.
SCHEME_STYLE = {"camera": dict(color="C3", label="camera (no compensation)"),
                "eq5": dict(color="C0", label="eq. (5) predictor"),
                "observer": dict(color="C2", label="observer predictor")}


def draw_robot(ax, pose, robot_px, **style):
    """A robot's square footprint at ``pose`` (``x, y`` [px], ``theta``) with a heading tick.

    Returns the polygon and the tick line so an animation can move them.
    """
    corners = _corners(pose, robot_px)
    square = Polygon(corners, closed=True, **({"fill": False} | style))
    ax.add_patch(square)
    tip = _tip(pose, robot_px)
    (tick,) = ax.plot([pose[0], tip[0]], [pose[1], tip[1]], color=style.get("edgecolor",
                      style.get("color", "k")), linewidth=1.0, linestyle=style.get("linestyle",
                                                                                      "-"))
    return square, tick


def _corners(pose, robot_px):
    x, y, th = pose
    w, h = robot_px
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * 0.5
    c, s = np.cos(th), np.sin(th)
    # the footprint is square in metres: scale the rotated square by the camera's px per m
    dx = local[:, 0] * c - local[:, 1] * s
    dy = local[:, 0] * s + local[:, 1] * c
    return np.column_stack([x + dx * w, y + dy * h])


def _tip(pose, robot_px):
    x, y, th = pose
    return x + 0.75 * robot_px[0] * np.cos(th), y + 0.75 * robot_px[1] * np.sin(th)


def _field(ax, field_px, view_px):
    ax.add_patch(Rectangle((0, 0), *field_px, fill=False, linewidth=1.5, color="0.3"))
    ax.set_xlim(0, view_px[0])
    ax.set_ylim(view_px[1], 0)                 # image coordinates: y grows downwards
    ax.set_aspect("equal")
    ax.set_xlabel("x [px]")


def plot_paths(panels, waypoints, start, field_px, robot_px, view_px=(350.0, 200.0),
               every=40, ncols=3):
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
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(panels)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    width = 4.2 * ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, nrows * 4.2 * view_px[1] / view_px[0]
                                                    + 0.9 * nrows), squeeze=False)
    points = np.vstack([np.asarray(start)[:2], waypoints])
    for ax, (title, runs) in zip(axes.flat, panels.items(), strict=False):
        _field(ax, field_px, view_px)
        ax.plot(points[:, 0], points[:, 1], color="0.6", linestyle="--", linewidth=1.0,
                label="path")
        ax.plot(*np.asarray(waypoints).T, "x", color="k", markersize=6)
        for scheme, poses in runs.items():
            style = SCHEME_STYLE[scheme]
            ax.plot(poses[:, 0], poses[:, 1], color=style["color"], linewidth=1.2,
                    label=style["label"])
            for k in range(0, len(poses), every):
                draw_robot(ax, poses[k], robot_px, edgecolor=style["color"], linewidth=0.6,
                           alpha=0.6)
        ax.set_title(title, fontsize=9)
    for ax in axes.flat[n:]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False)
    axes[0, 0].set_ylabel("y [px]")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_sweep(summary, metrics, labels=None):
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
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.4 * len(metrics), 3.0), squeeze=False)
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
                        capsize=3, **SCHEME_STYLE[s])
        ax.set_xticks(delays)
        ax.set_xlabel("dead time d [samples]")
        ax.set_ylabel(labels.get(m, m))
    axes[0, 0].legend(loc="upper left")
    fig.tight_layout()
    return fig


def plot_swap(panels, goals, field_px, robot_px, view_px=None, every=40, ncols=3):
    """Several robots swapping places: the trajectories of each field, to scale.

    Parameters
    ----------
    panels : dict
        Panel title -> array ``(K, r, 3)`` of the actual poses of the ``r`` robots.
    goals : array_like
        Shape ``(r, 2)`` [px].
    field_px, robot_px : tuple
        Field size and robot footprint [px].
    view_px : tuple, optional
        ``(x0, x1, y0, y1)`` shown; default the whole field.
    every : int
        Draw the robots every ``every`` samples.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(panels)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    x0, x1, y0, y1 = view_px or (0, field_px[0], 0, field_px[1])
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.6 * nrows * (y1 - y0)
                                                    / (x1 - x0) + 0.5 * nrows), squeeze=False)
    for ax, (title, poses) in zip(axes.flat, panels.items(), strict=False):
        _field(ax, field_px, field_px)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y1, y0)
        for r in range(poses.shape[1]):
            colour = f"C{r + 4}"
            ax.plot(poses[:, r, 0], poses[:, r, 1], color=colour, linewidth=1.1)
            ax.plot(*goals[r], "x", color=colour, markersize=7)
            for k in range(0, len(poses), every):
                draw_robot(ax, poses[k, r], robot_px, edgecolor=colour, linewidth=0.6,
                           alpha=0.5)
        ax.set_title(title, fontsize=9)
    for ax in axes.flat[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig
