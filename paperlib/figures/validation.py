"""Figures of validation and model structure: free runs on an unseen record, residual
whiteness, the Monte Carlo over camera noise and the three considerations of
section 3.1. Each takes computed results and computes nothing."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter

from ..model import OUTPUTS
from .common import AXIS_LABELS

if TYPE_CHECKING:
    from collections.abc import Mapping

    import pandas as pd
    from matplotlib.figure import Figure

    from ..identify import ResidualCorrelations

__all__ = ["plot_considerations", "plot_free_run_comparison", "plot_monte_carlo",
           "plot_whiteness_panels"]



def plot_free_run_comparison(data: pd.DataFrame, runs: Mapping[str, pd.DataFrame],
                             t_max: float | None = None) -> Figure:
    """Measured outputs of a record against the free runs of several models.

    Parameters
    ----------
    data : pandas.DataFrame
        The record (data schema).
    runs : mapping of str to pandas.DataFrame
        Model name -> its free run (columns ``x, y, theta`` on the index of ``data``).
    t_max : float, optional
        Last time shown [s].

    Returns
    -------
    matplotlib.figure.Figure
        Three stacked axes (x, y, theta).
    """
    keep = np.ones(len(data), bool) if t_max is None else (data["t"] <= t_max).to_numpy()
    t = data["t"].to_numpy()[keep]
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6.5, 5.0))
    for ax, c in zip(axes, OUTPUTS, strict=True):
        ax.plot(t, data[c].to_numpy()[keep], color="0.2", linewidth=1.4, label="measured")
        for k, (name, run) in enumerate(runs.items()):
            ax.plot(t, run[c].to_numpy()[keep], ("--", ":", "-.", "--")[k % 4],
                    color=f"C{k}", linewidth=1.1, label=f"{name} free run")
        ax.set_ylabel(AXIS_LABELS[c])
    axes[0].legend(loc="upper left", ncol=len(runs) + 1)
    axes[-1].set_xlabel("t [s]")
    fig.align_ylabels(axes)
    fig.tight_layout()
    return fig


def plot_whiteness_panels(correlations: Mapping[str, ResidualCorrelations]) -> Figure:
    """Residual autocorrelations with the 95 % band, one axes per line, one marker per set.

    Parameters
    ----------
    correlations : mapping of str to paperlib.identify.ResidualCorrelations
        Legend label -> correlations of residuals ``x, y, theta``.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per residual (lags 1..max); the band drawn is the widest of
        the sets (the shortest record).
    """
    fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.6), sharey=True)
    band = max(corr.band for corr in correlations.values())
    width = 0.8 / len(correlations)
    for k, (name, corr) in enumerate(correlations.items()):
        lags = corr.auto.index.to_numpy()[1:]
        for ax, c in zip(axes, OUTPUTS, strict=True):
            ax.bar(lags + (k - (len(correlations) - 1) / 2) * width, corr.auto[c].to_numpy()[1:],
                   width=width, color=f"C{k}", label=name)
    for ax, c in zip(axes, OUTPUTS, strict=True):
        ax.axhspan(-band, band, color="0.5", alpha=0.2, linewidth=0)
        ax.axhline(0, color="0.3", linewidth=0.6)
        ax.set(title=f"{c}: residual autocorrelation", xlabel="lag [samples]")
    axes[0].legend(loc="lower right")
    fig.tight_layout()
    return fig


def plot_monte_carlo(coefficients: pd.DataFrame, derived: pd.DataFrame,
                     reference_derived: Mapping[str, float], line: str = "theta",
                     coefficient: str = "a1", paper_critical: float | None = None) -> Figure:
    """Monte Carlo over camera noise: one coefficient's error and the critical gain per method.

    Parameters
    ----------
    coefficients, derived : pandas.DataFrame
        ``MonteCarlo.coefficients`` and ``MonteCarlo.derived``.
    reference_derived : dict
        The noise-free reference's derived numbers (``critical_gain``).
    line, coefficient : str
        The coefficient shown on the left.
    paper_critical : float, optional
        The critical gain of eq. (5), marked on the right.

    Returns
    -------
    matplotlib.figure.Figure
        Left: error of the coefficient against the reference, one dot per
        seed; right: the critical gain, one dot per seed.
    """
    methods = list(dict.fromkeys(derived["method"]))
    part = coefficients[(coefficients["line"] == line)
                        & (coefficients["coefficient"] == coefficient)]
    rng = np.random.default_rng(0)            # horizontal jitter of the dots only
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 2.8))
    for k, method in enumerate(methods):
        e = part.loc[part["method"] == method, "error"].to_numpy()
        g = derived.loc[derived["method"] == method, "critical_gain"].to_numpy()
        axes[0].plot(k + 0.08 * rng.standard_normal(len(e)), e, "o", color=f"C{k}",
                     markersize=3, alpha=0.7)
        axes[1].plot(k + 0.08 * rng.standard_normal(len(g)), g, "o", color=f"C{k}",
                     markersize=3, alpha=0.7)
    axes[0].axhline(0, color="0.3", linewidth=0.8)
    axes[0].set(ylabel=f"{coefficient} ({line}) - reference", title="coefficient error")
    axes[1].axhline(reference_derived["critical_gain"], color="0.3", linewidth=0.8,
                    label="noise-free reference")
    if paper_critical is not None:
        axes[1].axhline(paper_critical, color="0.5", linestyle=":", label="eq. (5)")
    axes[1].set(ylabel="critical loop gain", title="stability limit of eq. (6)")
    axes[1].legend(loc="upper right")
    for ax in axes:
        ax.set_xticks(range(len(methods)), [m.upper() for m in methods])
    fig.tight_layout()
    return fig


def plot_considerations(summary: Mapping[str, pd.DataFrame]) -> Figure:
    """The three considerations of section 3.1, one panel each.

    Parameters
    ----------
    summary : dict of str to pandas.DataFrame
        :func:`paperlib.studies.considerations_summary` of the closed-loop,
        amplitude and walls studies.

    Returns
    -------
    matplotlib.figure.Figure
        Left: turn-gain error closed against open loop, one dot per seed;
        middle: speed gain against the PRBS amplitude (noise-free fits as
        lines, camera records as mean and spread); right: the largest
        coefficient shift per colliding record against its collisions.
    """
    loop, gains, worst = summary["loop"], summary["amplitude"], summary["walls"]
    fig, axes = plt.subplots(1, 3, figsize=(10.0, 3.0))
    ax = axes[0]
    for k, method in enumerate(loop.index.unique("method")):
        wide = loop.xs(method, level="method")
        ax.plot(100 * wide["open"], 100 * wide["closed"], "os"[k % 2], color=f"C{k}",
                markersize=4, label=method.upper())
    lim = 100 * np.nanmax(np.abs(loop.to_numpy())) * 1.1
    ax.plot([-lim, lim], [-lim, lim], color="0.5", linewidth=0.8, linestyle=":")
    ax.set(xlabel="open-loop turn-gain error [%]", ylabel="closed-loop error [%]",
           title="1. closed against open loop")
    ax.legend()
    ax = axes[1]
    a = np.sort(gains.index.unique("amplitude"))
    k = 0
    for method in gains.index.unique("method"):
        g = gains.xs(method, level="method").loc[a]
        if method.startswith("noise-free"):
            style = {"noise-free": "-", "noise-free-pem": "--", "noise-free-els": "-."}.get(
                method, ":")
            ax.plot(a, g["mean"], style, color="0.2" if method == "noise-free" else "0.5",
                    label=method)
        else:
            ax.errorbar(a, g["mean"], yerr=g["std"], fmt="o", color=f"C{k}",
                        capsize=3, markersize=4, label=method.upper())
            k += 1
    ax.set(xscale="log", xlabel="PRBS amplitude [units]", ylabel="x speed gain",
           title="2. amplitude")
    ax.set_xticks(a, [f"{v:g}" for v in a])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.legend(fontsize=7)
    ax = axes[2]
    for k, method in enumerate(dict.fromkeys(worst["method"])):
        part = worst[worst["method"] == method]
        ax.plot(part["collisions"], part["shift"], "os"[k % 2], color=f"C{k}", markersize=4,
                label=method.upper())
    ax.set(xscale="log", xlabel="wall collisions in the record",
           ylabel="largest |shift| [std. errors]", title="3. walls (colliding records)")
    ax.legend()
    fig.tight_layout()
    return fig
