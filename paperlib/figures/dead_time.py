"""Figures of notebook 07: root loci with and without the dead time (Figs. 6, 7),
and the stability limit against the delay."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from ..orientation.rootlocus import RootLocus

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["fig6", "fig7", "plot_critical_gain_curve", "plot_root_locus"]


def _draw_locus(ax: Axes, locus: RootLocus) -> None:
    """Unit circle, branches, open-loop poles and zeros, critical poles, into ``ax``."""
    w = np.linspace(0, 2 * np.pi, 721)
    ax.plot(np.cos(w), np.sin(w), color="0.55", linewidth=0.9, linestyle="--",
            label="unit circle")
    for i, (_, branch) in enumerate(locus.branches.groupby("branch")):
        ax.plot(branch["real"], branch["imag"], color="C0", linewidth=1.2,
                label="locus, K from 0 up" if i == 0 else None)
    poles = np.round(locus.poles, 9)
    unique, counts = np.unique(poles, return_counts=True)
    ax.plot(unique.real, unique.imag, "x", color="k", markersize=8, markeredgewidth=1.6,
            label="open-loop poles (K = 0)")
    for p, n in zip(unique, counts, strict=True):
        if n > 1:
            ax.annotate(f"{n} poles", (p.real, p.imag), xytext=(6, 8), textcoords="offset points",
                        fontsize=8)
    if locus.zeros.size:
        ax.plot(locus.zeros.real, locus.zeros.imag, "o", mfc="none", color="k", label="zeros")
    if math.isfinite(locus.critical_gain):
        on_circle = locus.crossing_poles
        ax.plot(on_circle.real, on_circle.imag, "o", color="C3", markersize=6,
                label=f"poles at the critical gain\nK = {locus.critical_gain:.4f}")
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")


def plot_root_locus(locus: RootLocus, title: str | None = None, *, lim: float = 1.1,
                    zoom: tuple[float, float, float, float] | None = None) -> Figure:
    """Root locus of ``1 + K G(z) = 0`` with the unit circle and the critical gain marked.

    Draws a :class:`paperlib.orientation.rootlocus.RootLocus` (from
    :func:`paperlib.orientation.rootlocus.locus_map`, whose branches come from
    python-control's ``root_locus_map``): open-loop poles are crosses (a
    multiple pole is labelled with its multiplicity), zeros circles, and the
    closed-loop poles on the unit circle at the critical gain filled dots.

    Parameters
    ----------
    locus : paperlib.orientation.rootlocus.RootLocus
        The locus of a discrete SISO open loop.
    title : str, optional
        Title of the z-plane panel.
    lim : float
        The view is ``-lim .. lim`` on both axes (the paper shows -1..1).
    zoom : tuple of (float, float, float, float), optional
        ``(re_min, re_max, im_min, im_max)`` of a magnified second panel,
        outlined on the first.

    Returns
    -------
    matplotlib.figure.Figure
        ``fig.axes[0]`` is the z plane (``Re z``, ``Im z``, equal aspect),
        ``fig.axes[1]`` the magnified panel when ``zoom`` is given.

    Raises
    ------
    ValueError
        ``locus`` is not a RootLocus or is continuous, or ``zoom`` is not four
        increasing limits.
    """
    if not isinstance(locus, RootLocus):
        raise ValueError(f"locus must be a paperlib.orientation.rootlocus.RootLocus, got "
                         f"{type(locus).__name__}; compute it with rootlocus.locus_map(sys).")
    if not locus.discrete:
        raise ValueError("plot_root_locus draws the unit circle of a discrete system; give the "
                         "locus of a transfer function with a sampling time, "
                         "control.tf(num, den, dt).")
    if zoom is not None:
        zoom = tuple(float(v) for v in zoom)
        if len(zoom) != 4 or not (zoom[0] < zoom[1] and zoom[2] < zoom[3]):
            raise ValueError(f"zoom must be (re_min, re_max, im_min, im_max) with min < max, "
                             f"got {zoom!r}.")
    if zoom is None:
        fig, ax = plt.subplots(figsize=(6.2, 4.0))
        axes = [ax]
    else:
        fig, axes = plt.subplots(1, 2, figsize=(7.6, 4.2),
                                 gridspec_kw={"width_ratios": [1, 0.62]})
    ticks = np.arange(-np.floor(lim * 2) / 2, lim + 1e-9, 0.5)
    for ax in axes:
        _draw_locus(ax, locus)
    main = axes[0]
    main.set_xlim(-lim, lim)
    main.set_ylim(-lim, lim)
    main.set_xticks(ticks)
    main.set_yticks(ticks)
    if zoom is None:
        main.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
    else:
        magnified = axes[1]
        magnified.set_xlim(zoom[0], zoom[1])
        magnified.set_ylim(zoom[2], zoom[3])
        magnified.set_title("magnified", fontsize=9)
        main.add_patch(Rectangle((zoom[0], zoom[2]), zoom[1] - zoom[0], zoom[3] - zoom[2],
                                 fill=False, edgecolor="C1", linewidth=1.0))
        for side in magnified.spines.values():
            side.set_visible(True)
            side.set_edgecolor("C1")
        magnified.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), fontsize=7)
    if title:
        main.set_title(title)
    fig.tight_layout()
    return fig


def fig6(locus: RootLocus, *,
         zoom: tuple[float, float, float, float] | None = (0.5, 1.06, -0.3, 0.3)) -> Figure:
    """Fig. 6: root locus of eq. (6) with the dead time.

    Parameters
    ----------
    locus : paperlib.orientation.rootlocus.RootLocus
        :func:`paperlib.orientation.rootlocus.dead_time_locus` (its ``dead_time`` and
        ``velocity_pole`` write the title).
    zoom : tuple of float, optional
        Region magnified beside the plane (see :func:`plot_root_locus`); None for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _check_theta_locus(locus, "dead_time_locus(model, extra_delay=1)")
    n, p = locus.dead_time, locus.velocity_pole
    title = rf"Fig. 6: with dead time, $z^{{-{n}}} / ((z-1)(z-{p:.3f}))$"
    return plot_root_locus(locus, title=title, zoom=zoom)


def fig7(locus: RootLocus) -> Figure:
    """Fig. 7: root locus of eq. (6) without the dead time, ``1 / ((z - 1)(z - p))``.

    Parameters
    ----------
    locus : paperlib.orientation.rootlocus.RootLocus
        :func:`paperlib.orientation.rootlocus.delay_free_locus`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _check_theta_locus(locus, "delay_free_locus(model)")
    p = locus.velocity_pole
    return plot_root_locus(locus, title=rf"Fig. 7: without dead time, $1 / ((z-1)(z-{p:.3f}))$")


def _check_theta_locus(locus: RootLocus, make: str) -> None:
    if not isinstance(locus, RootLocus) or locus.dead_time is None:
        raise ValueError(f"give the locus of eq. (6) as a RootLocus with its dead time, "
                         f"from paperlib.orientation.rootlocus.{make}; got {type(locus).__name__}.")


def plot_critical_gain_curve(table: pd.DataFrame, marks: Sequence[tuple[int, str]] = (),
                             paper_points: Sequence[tuple[float, float, str]] = ()) -> Figure:
    """The stability limit against the dead time (a table of
    :func:`paperlib.orientation.stability.critical_gain_vs_delay`).

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``dead_time`` [samples] and ``critical_gain``.
    marks : sequence of (int, str)
        Dead times to mark on the curve, with a label each.
    paper_points : sequence of (float, float, str)
        ``(dead_time, gain, label)`` of values printed in the paper, drawn as stars.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: dead time ``n`` of ``z^-n`` [samples] against the critical gain.
    """
    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    ax.plot(table["dead_time"], table["critical_gain"], "o-", color="C0", markersize=3.5,
            label="critical gain (exact)")
    by_n = table.set_index("dead_time")["critical_gain"]
    for i, (n, label) in enumerate(marks):
        k = by_n.loc[n]
        color = f"C{i + 1}"
        ax.plot([n], [k], "o", color=color, markersize=8, mfc="none", markeredgewidth=1.6)
        # labels stacked down and to the right, so that their leader lines do not cross
        ax.annotate(f"{label}: K = {k:.4f}", (n, k), xytext=(0.3 + 0.1 * i, 0.62 - 0.12 * i),
                    textcoords="axes fraction", fontsize=8, color=color, va="center",
                    arrowprops=dict(arrowstyle="-", color=color, linewidth=0.8, relpos=(0, 0.5),
                                    shrinkA=2, shrinkB=5))
    for j, (n, k, label) in enumerate(paper_points):
        ax.plot([n], [k], "*", color="k", markersize=9, label=label if j == 0 else None)
    ax.set_xlabel(r"dead time $n$ in $G(z) = K z^{-n} / ((z-1)(z-p))$ [samples]")
    ax.set_ylabel("critical gain K")
    ax.set_ylim(0, None)
    ax.legend(loc="upper right")
    return fig
