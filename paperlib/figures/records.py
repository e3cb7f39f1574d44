"""Plot primitives for recorded data: stacked time panels and the field seen from the camera."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_field_view", "plot_record_panels"]


def plot_record_panels(data: pd.DataFrame, t_max: float | None = None, title: str | None = None,
                       inputs_ylim: tuple[float, float] | None = None,
                       position_ylim: tuple[float, float] | None = None,
                       theta_ylim: tuple[float, float] | None = None) -> Figure:
    """Three stacked panels on a shared time axis, as in the paper's Figs. 4 and 5.

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema (``t`` [s], ``u1``, ``u2``, ``x``, ``y`` [px], ``theta`` [rad]).
    t_max : float, optional
        Show ``0 <= t <= t_max`` seconds only.
    title : str, optional
        Title above the top panel.
    inputs_ylim, position_ylim, theta_ylim : tuple of float, optional
        Axis limits ``(bottom, top)`` of the three panels [command units], [px], [rad].

    Returns
    -------
    matplotlib.figure.Figure
        ``fig.axes`` are the inputs, position and heading panels.
    """
    shown = data if t_max is None else data[data["t"] <= t_max]
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6.5, 5.5))
    t = shown["t"].to_numpy()
    axes[0].step(t, shown["u1"], where="post", label="u1 (right)")
    axes[0].step(t, shown["u2"], where="post", label="u2 (left)", linestyle="--")
    axes[0].set_ylabel("input [command]")
    axes[1].plot(t, shown["x"], label="x")
    axes[1].plot(t, shown["y"], label="y", linestyle="--")
    axes[1].set_ylabel("position [px]")
    axes[2].plot(t, shown["theta"], color="C2")
    axes[2].set_ylabel(r"$\theta$ [rad]")
    axes[2].set_xlabel("t [s]")
    for ax, lim in zip(axes, (inputs_ylim, position_ylim, theta_ylim), strict=True):
        if lim is not None:
            ax.set_ylim(*lim)
    for ax in axes[:2]:      # beside the panel: a PRBS fills the whole axes
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if title:
        axes[0].set_title(title)
    axes[2].set_xlim(t[0], t[-1])
    fig.align_ylabels(axes)
    return fig


def plot_field_view(data: pd.DataFrame, field_px: tuple[float, float] = (350.0, 200.0),
                    robot_px: tuple[float, float] | None = None, every: int | None = None,
                    ax: Axes | None = None, label: str = "measured",
                    **line_style: Any) -> Figure:
    """The trajectory in the image plane, drawn to scale (y pointing down, as the camera sees it).

    Parameters
    ----------
    data : pandas.DataFrame
        Columns ``x``, ``y`` [px] and ``theta`` [rad].
    field_px : tuple of float
        Width and height of the field [px].
    robot_px : tuple of float, optional
        Robot footprint ``(width, height)`` [px]; drawn as squares along the path.
    every : int, optional
        Draw the robot every ``every`` samples (default: 8 poses along the path).
    ax : matplotlib.axes.Axes, optional
        Draw into this axes (for overlays such as predictions).
    label : str
        Legend label of the path.
    **line_style
        Passed to :meth:`matplotlib.axes.Axes.plot` for the path.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        width = 6.5
        fig, ax = plt.subplots(figsize=(width, width * field_px[1] / field_px[0] + 0.6))
    else:
        fig = ax.figure
    ax.add_patch(Rectangle((0, 0), *field_px, fill=False, linewidth=1.5, color="0.3"))
    ax.plot(data["x"], data["y"], label=label, **line_style)
    if robot_px is not None:
        n = len(data)
        step = every or max(1, n // 8)
        for k in range(0, n, step):
            x, y, th = data["x"].iloc[k], data["y"].iloc[k], data["theta"].iloc[k]
            w, h = robot_px
            square = Rectangle((x - w / 2, y - h / 2), w, h, angle=np.degrees(th),
                               rotation_point="center", fill=False, color="0.5", linewidth=0.8)
            ax.add_patch(square)
    ax.set_xlim(-5, field_px[0] + 5)
    ax.set_ylim(field_px[1] + 5, -5)        # image coordinates: y grows downwards
    ax.set_aspect("equal")
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    return fig
