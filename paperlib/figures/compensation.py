"""Figures of notebooks 09 and 10: orientation control with and without dead-time compensation
(Fig. 10), and the predictor against the Smith predictor."""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import matplotlib.ticker as mticker
import numpy as np
import pandas as pd

from .. import paper
from ..orientation.metrics import SETTLING_BAND
from .common import SCHEME_STYLE, scheme_style

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from matplotlib.figure import Figure
    from numpy.typing import ArrayLike

__all__ = ["FIG10_WORDS", "fig10", "fig10_margins", "plot_response_panels", "plot_settling_vs_gain",
           "plot_settling_vs_noise"]


def _style(scheme: str) -> tuple[str, str, str]:
    """Marker, colour and legend text of a scheme (:data:`.common.SCHEME_STYLE`)."""
    style = scheme_style(scheme)
    return style["marker"], style["color"], style["legend"]


def fig10(runs: Mapping[str, pd.DataFrame], column: str = "theta",
          t_max: float = paper.STEP_DURATION_S,
          zoom: float | None = 2.0, ylim: tuple[float, float] = (-0.2, 1.2),
          title: str | None = None) -> Figure:
    """Fig. 10: heading steps of the PI loops, with a zoom on the first seconds.

    Parameters
    ----------
    runs : mapping
        ``{scheme: DataFrame}`` of :func:`paperlib.orientation.runners.closed_loop` results
        (columns ``t`` [s], ``setpoint`` and ``column`` [rad]); schemes
        ``"none"``, ``"predictor"``, ``"smith"``.
    column : str
        What to draw: ``"theta"`` (the camera's measurement, as in the paper)
        or ``"theta_true"``.
    t_max : float
        Right end of the full panel [s] (default the paper's 15 s step,
        :data:`paperlib.paper.STEP_DURATION_S`).
    zoom : float or None
        Length of the zoomed panel [s]; None for the full panel only.
    ylim : tuple of float
        Heading axis [rad] (paper: -0.2 .. 1.2).
    title : str, optional
        Title above the panels.

    Returns
    -------
    matplotlib.figure.Figure
        One axes (full run) or two (full run, zoom).
    """
    if not runs:
        raise ValueError("runs is empty; give {scheme: closed_loop DataFrame}.")
    ncols = 1 if zoom is None else 2
    fig, axes = plt.subplots(1, ncols, figsize=(4.2 * ncols, 3.3), squeeze=False)
    axes = axes[0]
    for ax, t_end, every in zip(axes, (t_max, zoom), (20, 3), strict=False):
        first = next(iter(runs.values()))
        ax.plot(first["t"], first["setpoint"], "k--", lw=0.8, label="set-point")
        for scheme, df in runs.items():
            marker, colour, legend = _style(scheme)
            ax.plot(df["t"], df[column], marker=marker, color=colour, ms=3.5, lw=0.9,
                    markevery=every, label=legend)
        ax.set_xlim(0, t_end)
        ax.set_ylim(*ylim)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(r"$\theta$ [rad]")
    axes[0].legend(loc="lower right")
    if zoom is not None:
        axes[1].set_title(f"first {zoom:g} s", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


#: What the paper says of its Fig. 10 (section 6), the description a drawing is set beside.
FIG10_WORDS = ("paper, Fig. 10: without compensation \"a long time to intercept the set-point\"; "
               "with the predictor faster, \"in spite of more oscillations\"")


def fig10_margins(runs: Mapping[float, Mapping[str, Sequence[pd.DataFrame]]],
                  t_max: float = paper.STEP_DURATION_S,
                  ylim: tuple[float, float] = (-0.2, 1.2)) -> Figure:
    """Fig. 10 by the paper's procedure at several gain margins, on the paper's axes.

    One panel per gain margin: the camera's measured heading of the first
    run of each loop, drawn as the paper draws it (triangles without
    compensation, circles with the predictor), and the band between the 25 %
    and 75 % quantiles of the robot's actual heading over all the runs.
    Above the panels, the paper's description of its figure.

    Parameters
    ----------
    runs : mapping
        ``{gain_margin: {scheme: [closed_loop DataFrame, one per camera seed]}}``
        (columns ``t`` [s], ``setpoint``, ``theta`` and ``theta_true`` [rad]).
    t_max : float
        Right end of the time axis [s] (default the paper's 15 s,
        :data:`paperlib.paper.STEP_DURATION_S`).
    ylim : tuple of float
        Heading axis [rad]; the paper's is -0.2 .. 1.2 (a peak above it is
        marked by its value at the top edge).

    Returns
    -------
    matplotlib.figure.Figure
        One axes per gain margin.
    """
    if not runs or not all(runs.values()):
        raise ValueError("runs is empty; give {gain_margin: {scheme: [closed_loop DataFrames]}}.")
    fig, axes = plt.subplots(1, len(runs), figsize=(2.6 * len(runs), 3.0), squeeze=False,
                             sharey=True)
    for ax, (margin, loops) in zip(axes[0], runs.items(), strict=True):
        first = next(iter(loops.values()))[0]
        ax.plot(first["t"], first["setpoint"], "k--", lw=0.8, label="set-point")
        for j, (scheme, frames) in enumerate(loops.items()):
            if not len(frames):
                raise ValueError(f"no run of {scheme!r} at gain margin {margin:g}.")
            marker, colour, legend = _style(scheme)
            t = frames[0]["t"].to_numpy(float)
            true = np.column_stack([df["theta_true"].to_numpy(float) for df in frames])
            low, high = np.quantile(true, [0.25, 0.75], axis=1)
            ax.fill_between(t, low, high, color=colour, alpha=0.35, lw=0)
            ax.plot(t, frames[0]["theta"], marker=marker, color=colour, ms=3.0, lw=0.8,
                    markevery=20, label=legend)
            peak = float(np.median(true.max(axis=0)))
            if peak > ylim[1]:                     # the peak the paper's axis cuts off
                ax.text(0.97, 0.47 - 0.08 * j, f"median peak {peak:.2f} rad", fontsize=7,
                        color=colour, ha="right", transform=ax.transAxes)
        ax.set_xlim(0, t_max)
        ax.set_ylim(*ylim)
        ax.set_title(f"gain margin {margin:g} on Figs. 6 and 7", fontsize=9)
        ax.set_xlabel("t [s]")
    axes[0][0].set_ylabel(r"$\theta$ [rad]")
    axes[0][0].legend(loc="lower right", fontsize=7)
    fig.suptitle(FIG10_WORDS, fontsize=8)
    fig.tight_layout()
    return fig


def plot_response_panels(panels: Mapping[str, Mapping[str, tuple[ArrayLike, ArrayLike]]],
                         setpoint: float | None = None, xlim: tuple[float, float] | None = None,
                         ylim: tuple[float, float] | None = None,
                         marks: Mapping[str, float] | None = None,
                         ylabel: str | None = None) -> Figure:
    """Side-by-side panels of responses: one panel per experiment, one curve per loop.

    Parameters
    ----------
    panels : mapping
        ``{panel title: {curve label: (t, y)}}`` with ``t`` [s] and ``y`` [rad];
        a curve label that is a scheme name gets that scheme's marker and colour.
    setpoint : float, optional
        Drawn as a dashed line [rad].
    xlim, ylim : tuple of float, optional
        Axis limits [s], [rad].
    marks : mapping, optional
        ``{panel title: time}``: a vertical dotted line (e.g. the start of a
        disturbance) [s].
    ylabel : str, optional
        Default ``theta [rad]``.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(panels)`` axes sharing the heading axis.
    """
    if not panels:
        raise ValueError("panels is empty; give {title: {label: (t, y)}}.")
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.1), sharey=True, squeeze=False)
    for ax, (title, curves) in zip(axes[0], panels.items(), strict=True):
        if setpoint is not None:
            ax.axhline(setpoint, color="k", ls="--", lw=0.8)
        for i, (label, (t, y)) in enumerate(curves.items()):
            if label in SCHEME_STYLE:
                marker, colour, legend = _style(label)
                ax.plot(t, y, marker=marker, color=colour, ms=3, lw=0.9,
                        markevery=max(len(t) // 25, 1), label=legend)
            else:
                ax.plot(t, y, color=f"C{i}", lw=1.0, label=label)
        if marks and title in marks:
            ax.axvline(marks[title], color="0.4", ls=":", lw=1.0)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("t [s]")
        ax.locator_params(axis="x", nbins=5)
        if xlim is not None:
            ax.set_xlim(*xlim)
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.legend(loc="best")
    axes[0, 0].set_ylabel(ylabel or r"$\theta$ [rad]")
    fig.tight_layout()
    return fig


def plot_settling_vs_noise(table: pd.DataFrame, band: float = SETTLING_BAND) -> Figure:
    """Median 5 % settling time on the robot against the camera's heading noise, with the range.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``heading_noise_rad`` [rad], ``scheme`` and ``median``,
        ``min``, ``max`` of the settling time over the seeds [s] (``inf``
        for a run that never settles: drawn at the top of the axis).
    band : float
        Settling band, for the axis label only (default
        :data:`paperlib.orientation.metrics.SETTLING_BAND`, 5 %).

    Returns
    -------
    matplotlib.figure.Figure
        One axes; the bars span the seeds' range.
    """
    needed = {"heading_noise_rad", "scheme", "median", "min", "max"}
    if not needed <= set(table.columns):
        raise ValueError(f"table needs the columns {sorted(needed)}.")
    fig, ax = plt.subplots(figsize=(4.4, 3.2))
    finite = table[["median", "min", "max"]].to_numpy(float)
    top = np.nanmax(np.where(np.isfinite(finite), finite, np.nan)) * 1.2
    schemes = list(dict.fromkeys(table["scheme"]))
    width = 0.0008 * max(len(schemes) - 1, 1)
    for i, scheme in enumerate(schemes):
        part = table[table["scheme"] == scheme].sort_values("heading_noise_rad")
        marker, colour, legend = _style(scheme)
        x = part["heading_noise_rad"].to_numpy(float) + (i - (len(schemes) - 1) / 2) * width
        med, lo, hi = (np.minimum(part[c].to_numpy(float), top) for c in ("median", "min", "max"))
        ax.errorbar(x, med, yerr=[med - lo, hi - med], marker=marker, color=colour, ms=5,
                    lw=1.0, capsize=3, label=legend)
    ax.set_ylim(0.0, top * 1.05)
    ax.set_xlabel("camera heading noise [rad]")
    ax.set_ylabel(f"{band:.0%} settling time on the robot [s]")
    ax.legend(loc="upper left")
    fig.tight_layout()
    return fig


def plot_settling_vs_gain(table: pd.DataFrame, ratio: float = 2.0, y_max: float = 2.0) -> Figure:
    """Median 5 % settling time on the robot against ``Kp``, one curve per loop and horizon.

    Parameters
    ----------
    table : pandas.DataFrame
        The ``table`` of :func:`paperlib.studies.robot_gain_sweep` (columns
        ``scheme, horizon, factor, kp, settling_median, settled``).
    ratio : float
        Draws the best median of the uncompensated loop divided by ``ratio``
        (the "``ratio`` times as fast" line).
    y_max : float
        Top of the axis [s]; slower or unsettled medians are drawn there.

    Returns
    -------
    matplotlib.figure.Figure
        One axes, ``Kp`` on a log scale; filled markers settled on every seed,
        hollow ones did not.
    """
    needed = {"scheme", "horizon", "factor", "kp", "settling_median", "settled"}
    if not isinstance(table, pd.DataFrame) or not needed <= set(table.columns):
        raise ValueError(f"table must be the table of robot_gain_sweep (columns {sorted(needed)}).")
    if not (np.isfinite(ratio) and ratio > 0):
        raise ValueError(f"ratio must be a positive number, got {ratio!r}.")
    fig, ax = plt.subplots(figsize=(5.6, 3.4))
    styles = itertools.cycle(["-", "--", ":", "-."])   # any number of curves
    for (scheme, h, factor), part in table.groupby(["scheme", "horizon", "factor"], sort=False):
        marker, colour, legend = _style(scheme)
        part = part.sort_values("kp")
        med = np.minimum(part["settling_median"].to_numpy(float), y_max)
        label = legend + (f", h = {h}" if scheme != "none" else "")
        if table["factor"].nunique() > 1:
            label += f", factor {factor:g}"
        ax.plot(part["kp"], med, ls=next(styles) if scheme != "none" else "-", color=colour,
                lw=1.0, label=label)
        ok = part["settled"].to_numpy(bool)
        for settled, fill in ((ok, colour), (~ok, "none")):
            if settled.any():
                ax.plot(part["kp"][settled], med[settled], marker, color=colour, ms=4, ls="none",
                        mfc=fill)
    none = table[(table["scheme"] == "none") & table["settled"]]
    if not none.empty:
        best = float(none["settling_median"].min())
        ax.axhline(best, color="0.3", lw=0.8, ls="--")
        ax.axhline(best / ratio, color="0.3", lw=0.8, ls=":")
        ax.annotate(f"best without compensation ({best:.2f} s)", (0.02, best),
                    xycoords=("axes fraction", "data"), va="bottom", fontsize=8)
        ax.annotate(f"{ratio:g} times as fast ({best / ratio:.2f} s)", (0.02, best / ratio),
                    xycoords=("axes fraction", "data"), va="bottom", fontsize=8)
    ax.set_xscale("log")
    nice = np.outer(10.0 ** np.arange(-4, 1), [1, 1.5, 2, 3, 5]).ravel()
    lo, hi = table["kp"].min(), table["kp"].max()
    ax.set_xticks(nice[(nice >= lo / 1.05) & (nice <= hi * 1.05)])
    ax.xaxis.set_major_formatter(mticker.FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(mticker.NullFormatter())
    ax.set_ylim(0.0, y_max * 1.02)
    ax.set_xlabel(r"$K_p$ [u per rad]")
    ax.set_ylabel("median 5 % settling on the robot [s]")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig
