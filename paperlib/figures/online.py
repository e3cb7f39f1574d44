"""Figures of notebook 13 (beyond the paper): recursive estimates and the adaptive loop."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

from .common import SCHEME_STYLE

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..orientation.fleet_runner import FleetLoops

__all__ = ["EXTRA_COLOURS", "plot_adaptive_loops", "plot_gain_tracking"]

#: Colours of a second, third ... loop of one scheme in :func:`plot_adaptive_loops`
#: (the first takes :data:`~paperlib.figures.common.SCHEME_STYLE`'s).
EXTRA_COLOURS = ("C5", "C6", "C8", "C9", "C7")


def _truth_lines(ax, truth: Mapping[str, float] | None) -> None:
    for (name, value), style in zip((truth or {}).items(), ("--", ":"), strict=False):
        ax.axhline(value, color="k", ls=style, lw=0.8, label=f"offline fit, {name}")


def plot_gain_tracking(paths: Mapping[float, pd.Series], change_time: float,
                       truth: Mapping[str, float] | None = None) -> Figure:
    """The channel gain estimated by RLS on a record, one line per forgetting factor.

    Parameters
    ----------
    paths : mapping of float to pandas.Series
        ``lambda`` -> estimate after each sample, indexed by time [s]
        (:func:`paperlib.studies.gain_path`).
    change_time : float
        When the robot changed [s] (a vertical line).
    truth : mapping of str to float, optional
        Reference values [rad per u] drawn as horizontal lines (e.g. ``{"before": ..,
        "after": ..}`` from offline fits).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    for lam, path in paths.items():
        memory = "no forgetting" if lam == 1 else f"memory {1 / (1 - lam):.0f} samples"
        ax.plot(path.index, path.to_numpy(), lw=0.9, label=f"lambda = {lam:g} ({memory})")
    _truth_lines(ax, truth)
    ax.axvline(change_time, color="0.5", lw=0.8)
    ax.set(xlabel="t [s]", ylabel="channel gain g [rad per u]",
           title=f"RLS on a PRBS record; the robot changes at {change_time:g} s")
    values = np.concatenate([p.to_numpy() for p in paths.values()])
    low, high = np.nanpercentile(values, [1, 99])
    ax.set_ylim(low - 0.2 * (high - low), high + 0.2 * (high - low))
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def plot_adaptive_loops(runs: Mapping[str, FleetLoops], change_time: float | None = None,
                        truth: Mapping[str, float] | None = None,
                        variance: bool = False,
                        heading_limits: tuple[float, float] | None = None) -> Figure:
    """Heading steps of the loops and the adaptive trials' gain estimate, over the seeds.

    Parameters
    ----------
    runs : mapping of str to FleetLoops
        Label -> the trials of one loop over the seeds (e.g. ``FleetLoops.select``
        of one run's trials).
    change_time : float, optional
        When the robot changed [s] (a vertical line).
    truth : mapping of str to float, optional
        Reference gains [rad per u] (horizontal lines on the estimate panel).
    variance : bool
        Add a panel with the estimate's variance ``P_k`` (log scale): median and
        largest over the seeds.
    heading_limits : tuple of float, optional
        Limits of the heading axis [rad]; a heading beyond them is cut (the title
        says how far the largest goes).

    Returns
    -------
    matplotlib.figure.Figure
        Top: the actual heading of the first trial of each label and the
        set-point; then the median and 25-75 % band of the gain estimate of the
        adaptive labels; then (``variance``) ``P_k``.
    """
    rows = 3 if variance else 2
    fig, axes = plt.subplots(rows, 1, figsize=(10.0, 2.6 * rows), sharex=True)
    first = next(iter(runs.values()))
    axes[0].plot(first.t, np.broadcast_to(first.setpoint, first.t.shape), color="k", lw=0.8,
                 label="set-point")
    seen: dict[str, int] = {}
    spare = iter(EXTRA_COLOURS)
    for label, loops in runs.items():
        scheme = str(loops.cases["scheme"].iloc[0])
        again = seen.get(scheme, 0)
        seen[scheme] = again + 1
        # the first loop of a scheme in its own style, a second one of it apart
        colour = SCHEME_STYLE.get(scheme, {}).get("color") if not again else next(spare)
        style = "-" if not again else "--"
        axes[0].plot(loops.t, loops.theta_true[:, 0], color=colour, ls=style, lw=0.9,
                     label=f"{label} (seed {int(loops.cases['seed'].iloc[0])})")
        if loops.gain_estimate is None or np.isnan(loops.gain_estimate).all():
            continue
        g = loops.gain_estimate
        q25, q50, q75 = np.nanpercentile(g, [25, 50, 75], axis=1)
        axes[1].fill_between(loops.t, q25, q75, color=colour, alpha=0.2, lw=0,
                             label=f"{label}, 25-75 %")
        axes[1].plot(loops.t, q50, color=colour, ls=style, lw=1.0, label=f"{label}, median")
        if variance:
            p = loops.gain_variance
            axes[2].semilogy(loops.t, np.nanmedian(p, axis=1), color=colour, ls=style,
                             label=f"{label}, median")
            axes[2].semilogy(loops.t, np.nanmax(p, axis=1), color=colour, ls=style, lw=0.6,
                             alpha=0.6, label=f"{label}, largest")
    _truth_lines(axes[1], truth)
    axes[0].set(ylabel="heading [rad]")
    if heading_limits is not None:
        axes[0].set_ylim(*heading_limits)
        reach = [np.abs(loops.theta_true[:, 0]).max() for loops in runs.values()]
        if max(reach) > max(np.abs(heading_limits)):
            axes[0].set_title(f"heading axis cut at {heading_limits}; the largest reaches "
                              f"{max(reach):.1f} rad", fontsize=8)
    axes[1].set(ylabel="gain estimate\n[rad per u]")
    if variance:
        axes[2].set(ylabel="P_k [(rad/u)^2]")
    axes[-1].set(xlabel="t [s]")
    for ax in axes:
        if change_time is not None:
            ax.axvline(change_time, color="0.5", lw=0.8)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig
