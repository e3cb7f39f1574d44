"""Figures of notebook 08: the predictor's block diagram (Fig. 8), the predicted
trajectory (Fig. 9) and the prediction error against the horizon."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
from matplotlib.patches import Circle, FancyBboxPatch

from .. import paper
from .records import plot_field_view

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["fig8", "fig9", "plot_prediction_error"]


def _box(ax, xy, text, width=1.9, height=0.8, color="0.95"):
    """A rounded box centred at ``xy`` with ``text``; returns its (left, right, bottom, top)."""
    x, y = xy
    ax.add_patch(FancyBboxPatch((x - width / 2, y - height / 2), width, height,
                                boxstyle="round,pad=0.05", facecolor=color, edgecolor="0.2",
                                linewidth=1.2))
    ax.text(x, y, text, ha="center", va="center", fontsize=9)
    return x - width / 2, x + width / 2, y - height / 2, y + height / 2


def _arrow(ax, points, text=None, text_at=None, ha="center", va="bottom"):
    """A poly-line through ``points`` ending in an arrow head, with an optional label."""
    for (x0, y0), (x1, y1) in zip(points[:-2], points[1:-1], strict=True):
        ax.plot([x0, x1], [y0, y1], color="0.2", linewidth=1.1)
    ax.annotate("", xy=points[-1], xytext=points[-2],
                arrowprops=dict(arrowstyle="-|>", color="0.2", linewidth=1.1,
                                shrinkA=0, shrinkB=0))
    if text:
        ax.text(*(text_at or points[0]), text, ha=ha, va=va, fontsize=8)


def fig8(delay: int = paper.DELAY) -> Figure:
    """Fig. 8: dead-time compensation by prediction, as a block diagram.

    The controller acts on the predictor's ``x(k+d), y(k+d), theta(k+d)``
    instead of the delayed measurement; the predictor (the recursion of
    section 5, :meth:`paperlib.model.RobotModel.predict`) takes the inputs
    ``u1, u2`` already sent and the latest measurement.

    Parameters
    ----------
    delay : int
        The delay ``d`` written in the labels [samples].

    Returns
    -------
    matplotlib.figure.Figure
        One axes without ticks.
    """
    fig, ax = plt.subplots(figsize=(8.6, 3.2))
    ax.set_xlim(-0.4, 14.4)
    ax.set_ylim(-0.6, 4.0)
    ax.set_aspect("equal")
    ax.axis("off")
    y_top, y_low = 2.9, 0.6
    c = _box(ax, (2.9, y_top), "controller\n(PI)", width=1.6)
    r = _box(ax, (7.2, y_top), "robot\n(via the transmitter)", width=2.8)
    v = _box(ax, (10.6, y_top), "vision\nsystem", width=1.6)
    p = _box(ax, (7.2, y_low), "predictor (section 5)\nmodel of eq. (5)", width=3.0,
             color="#e8f0fb")
    junction = (1.35, y_top)
    ax.add_patch(Circle(junction, 0.22, facecolor="white", edgecolor="0.2", linewidth=1.1))
    ax.text(junction[0] - 0.14, junction[1] + 0.24, "+", fontsize=9, ha="right")
    ax.text(junction[0] + 0.16, junction[1] - 0.26, "-", fontsize=11, ha="left", va="top")
    _arrow(ax, [(-0.3, y_top), (junction[0] - 0.22, y_top)], "set-point", (-0.3, y_top - 0.1),
           ha="left", va="top")
    _arrow(ax, [(junction[0] + 0.22, y_top), (c[0], y_top)])
    tap = c[1] + 0.45
    _arrow(ax, [(c[1], y_top), (r[0], y_top)], "u1(k), u2(k)", ((tap + r[0]) / 2, y_top + 0.1))
    _arrow(ax, [(r[1], y_top), (v[0], y_top)])
    _arrow(ax, [(v[1], y_top), (14.3, y_top)], "x(k), y(k), " + r"$\theta$(k)",
           (13.1, y_top + 0.1))
    ax.text((r[0] + v[1]) / 2, y_top + 0.62, f"dead time of the chain: d = {delay} samples",
            ha="center", va="bottom", fontsize=8, color="C3")
    ax.plot([r[0], r[0], v[1], v[1]], [y_top + 0.5, y_top + 0.6, y_top + 0.6, y_top + 0.5],
            color="C3", linewidth=0.9)
    # the inputs go down into the predictor ...
    ax.plot(tap, y_top, "o", color="0.2", markersize=3)
    _arrow(ax, [(tap, y_top), (tap, y_low + 0.2), (p[0], y_low + 0.2)], "u1, u2",
           (tap + 0.12, (y_top + y_low) / 2 + 0.2), ha="left", va="center")
    # ... and so does the measurement
    tap_m = v[1] + 0.5
    ax.plot(tap_m, y_top, "o", color="0.2", markersize=3)
    _arrow(ax, [(tap_m, y_top), (tap_m, y_low), (p[1], y_low)], "measurement",
           (tap_m + 0.12, (y_top + y_low) / 2), ha="left", va="center")
    # the prediction goes back to the controller in place of the measurement
    _arrow(ax, [(p[0], y_low - 0.2), (junction[0], y_low - 0.2), (junction[0], y_top - 0.22)],
           f"x(k+{delay}), y(k+{delay}), " + rf"$\theta$(k+{delay})",
           (junction[0] + 0.15, y_low - 0.3), ha="left", va="top")
    ax.set_title("Fig. 8: the controller acts on the prediction, not on the late measurement")
    return fig


def fig9(data: pd.DataFrame, predictions: Mapping[str, pd.DataFrame],
         field_px: tuple[float, float], robot_px: tuple[float, float],
         view_px: tuple[float, float] = (350.0, 200.0), every: int | None = None) -> Figure:
    """Fig. 9: a measured trajectory (solid) and its k-step-ahead prediction (dotted).

    One panel per prediction, side by side, on the same axes.

    Parameters
    ----------
    data : pandas.DataFrame
        The measured record: ``x``, ``y`` [px], ``theta`` [rad].
    predictions : dict of str to pandas.DataFrame
        Panel title -> prediction with columns ``x``, ``y`` [px] (NaN rows are
        gaps), e.g. from :meth:`paperlib.model.RobotModel.predict`.
    field_px : tuple of float
        Field ``(width, height)`` [px]; its walls are drawn where they fall in the view.
    robot_px : tuple of float
        Robot footprint ``(width, height)`` [px], drawn to scale along the path.
    view_px : tuple of float
        The part of the image shown, ``0..width`` and ``0..height`` [px] (the paper: 350 x 200).
    every : int, optional
        Draw the robot every ``every`` samples.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per prediction, in image coordinates (y pointing down), equal aspect.
    """
    if not predictions:
        raise ValueError("predictions is empty; pass {label: model.predict(data, horizon)}.")
    n = len(predictions)
    width = 4.6 * n
    fig, axes = plt.subplots(1, n, figsize=(width, 4.6 * view_px[1] / view_px[0] + 1.0),
                             sharey=True, squeeze=False)
    for i, (ax, (label, predicted)) in enumerate(zip(axes[0], predictions.items(), strict=True)):
        plot_field_view(data, field_px=field_px, robot_px=robot_px, every=every, ax=ax,
                   label="measured", color="k", linewidth=1.1)
        ax.plot(predicted["x"], predicted["y"], linestyle=":", linewidth=1.5, color=f"C{i}",
                label="predicted")
        ax.set_xlim(0, view_px[0])
        ax.set_ylim(view_px[1], 0)
        ax.set_title(label, fontsize=9)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2, frameon=False)
        if i:
            ax.set_ylabel("")
    fig.tight_layout()
    return fig


def plot_prediction_error(tables: Mapping[str, pd.DataFrame],
                          marks: Sequence[tuple[int, str]] = ()) -> Figure:
    """RMSE of the prediction against the horizon, one panel per output.

    Parameters
    ----------
    tables : dict of str to pandas.DataFrame
        Label -> table of :func:`paperlib.identify.prediction_error_vs_horizon`
        (index ``horizon`` [samples], columns ``x``, ``y`` [px], ``theta`` [rad]).
    marks : sequence of (int, str)
        Horizons to mark with a vertical line and a label.

    Returns
    -------
    matplotlib.figure.Figure
        Three axes: x, y [px] and theta [rad] against the horizon.
    """
    fig, axes = plt.subplots(1, 3, figsize=(9.0, 3.0), sharex=True)
    units = {"x": "RMSE of x [px]", "y": "RMSE of y [px]", "theta": r"RMSE of $\theta$ [rad]"}
    markers = ["s", "o", "^"]
    for (label, table), marker in zip(tables.items(), markers, strict=False):
        for ax, column in zip(axes, units, strict=True):
            ax.plot(table.index, table[column], marker=marker, markersize=3, label=label)
    for ax, column in zip(axes, units, strict=True):
        ax.set_ylabel(units[column])
        ax.set_xlabel("horizon [samples]")
        ax.set_ylim(0, None)
        for h, text in marks:
            ax.axvline(h, color="0.5", linewidth=0.8, linestyle="--")
            ax.text(h, 0.98, f"{text} ", transform=ax.get_xaxis_transform(), rotation=90,
                    fontsize=7, ha="right", va="top", color="0.35")
    axes[0].legend(loc="lower right")
    fig.tight_layout()
    return fig
