"""Figures of section 3: the step response and its dead time (Fig. 4), PRBS against a step,
the sampling-time rule, the PRBS data (Fig. 5), ELS convergence, residual tests and the
closed- against open-loop study of section 3.1 (the free-run comparison and the three
considerations are in :mod:`paperlib.figures.validation`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from .. import paper
from ..model import OUTPUTS
from .common import AXIS_LABELS
from .records import plot_record_panels

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from numpy.typing import ArrayLike

    from ..identify import ResidualCorrelations, SamplingTimeCheck
    from ..signals import InputSpectrum

__all__ = ["fig4", "fig5", "plot_dead_time_zoom", "plot_els_convergence", "plot_open_closed_loop",
           "plot_prbs_vs_step_spectra", "plot_residual_tests", "plot_sampling_time"]



def _mark_dead_time(ax: Axes, step_time: float, dead_time: float, text: bool = True) -> None:
    onset = step_time + dead_time
    ax.axvspan(step_time, onset, color="C3", alpha=0.12, linewidth=0)
    ax.axvline(step_time, color="0.4", linewidth=0.8, linestyle=":")
    ax.axvline(onset, color="C3", linewidth=0.9, linestyle="--")
    if text:
        ax.annotate(f"dead time {1000 * dead_time:.0f} ms", xy=(onset, 0.5),
                    xycoords=("data", "axes fraction"), xytext=(6, 0),
                    textcoords="offset points", color="C3", fontsize=8, va="center")


def fig4(data: pd.DataFrame, dead_time: float, t_max: float = 2.5) -> Figure:
    """Fig. 4: the step response on three stacked panels, the dead time marked.

    Parameters
    ----------
    data : pandas.DataFrame
        The step record (``t`` [s], ``u1, u2``, ``x, y`` [px], ``theta`` [rad]).
    dead_time : float
        Estimated dead time [s], drawn as a shaded band from the step to the onset.
    t_max : float
        Last time shown [s] (the paper: 2.5 s).

    Returns
    -------
    matplotlib.figure.Figure
        Axes: inputs, position, heading (shared time axis).
    """
    fig = plot_record_panels(data, t_max=t_max, title="Step response (Fig. 4)")
    u = data[["u1", "u2"]].to_numpy()
    changed = np.flatnonzero(np.any(u != u[0], axis=1))
    if len(changed) == 0:
        raise ValueError("data contain no step in u1 or u2; pass a step-response record.")
    step_time = float(data["t"].iloc[changed[0]])
    for i, ax in enumerate(fig.axes):
        _mark_dead_time(ax, step_time, dead_time, text=(i == 1))
    fig.axes[0].set_ylim(-1, 1.6 * max(1.0, float(np.abs(u).max())))
    return fig


def plot_dead_time_zoom(data: pd.DataFrame, dead_time: float, column: str = "x",
                        pre_samples: int | None = None, band_sigmas: float = 4.0,
                        t_max: float = 0.6) -> Figure:
    """How to read the dead time by hand: the first second of one output, its noise band.

    Parameters
    ----------
    data : pandas.DataFrame
        The step record.
    dead_time : float
        Estimated dead time [s].
    column : str
        Output shown (``x``, ``y`` or ``theta``).
    pre_samples : int, optional
        Samples before the step used for the baseline (default: all of them).
    band_sigmas : float
        Half-width of the band in pre-step standard deviations.
    t_max : float
        Last time shown [s].

    Returns
    -------
    matplotlib.figure.Figure
    """
    u = data[["u1", "u2"]].to_numpy()
    changed = np.flatnonzero(np.any(u != u[0], axis=1))
    if len(changed) == 0:
        raise ValueError("data contain no step in u1 or u2; pass a step-response record.")
    start = int(changed[0])
    pre = data[column].iloc[:start] if pre_samples is None else \
        data[column].iloc[start - pre_samples:start]
    base, s = float(pre.mean()), float(pre.std(ddof=1))
    shown = data[data["t"] <= t_max]
    dev = shown[column] - base
    fig, ax = plt.subplots(figsize=(6.5, 2.8))
    ax.axhspan(-band_sigmas * s, band_sigmas * s, color="0.85",
               label=f"pre-step mean ± {band_sigmas:g} std")
    ax.plot(shown["t"], dev, "o-", markersize=3, label=f"{column} - pre-step mean")
    _mark_dead_time(ax, float(data["t"].iloc[start]), dead_time)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"deviation of {AXIS_LABELS.get(column, column)}")
    ax.legend(loc="lower left")
    ax.set_xlim(0, t_max)
    return fig


def plot_prbs_vs_step_spectra(prbs_spectrum: InputSpectrum,
                              step_spectrum: InputSpectrum) -> Figure:
    """Why PRBS: the two signals, their autocorrelations and their power spectra.

    Parameters
    ----------
    prbs_spectrum, step_spectrum : paperlib.signals.InputSpectrum
        From :func:`paperlib.signals.input_spectrum` of each input.

    Returns
    -------
    matplotlib.figure.Figure
        Three axes: signals (the whole records), normalised autocorrelation of the
        mean-removed signals, and one-sided power spectral density
        (periodogram, dB re the largest value).
    """
    fig, axes = plt.subplots(1, 3, figsize=(9.5, 2.8))
    for s, name, style in ((prbs_spectrum, "PRBS", "-"), (step_spectrum, "step", "--")):
        axes[0].step(s.t, s.u, where="post", linestyle=style, linewidth=0.8, label=name)
        axes[1].plot(s.lag, s.autocorrelation, style, label=name)
        axes[2].plot(s.frequency, s.power_db, style, linewidth=0.8, label=name)
    axes[0].set(xlabel="t [s]", ylabel="input [command]", title="signals")
    axes[1].set(xlabel="lag [s]", ylabel="autocorrelation", title="autocorrelation")
    axes[2].set(xlabel="frequency [Hz]", ylabel="power [dB]", title="power spectrum",
                ylim=(-60, 5), xscale="log")
    axes[1].legend()
    fig.tight_layout()
    return fig


def plot_prbs_spectrum(frequency: ArrayLike, measured: ArrayLike, theory: ArrayLike,
                       f_3db: float, f_null: float) -> Figure:
    """The power spectrum of a bit-held PRBS: estimate, formula, -3 dB point and first null.

    Parameters
    ----------
    frequency : array_like
        Frequencies [Hz].
    measured, theory : array_like
        Power spectral density on ``frequency``, each relative to its value at
        the lowest frequency (so 1 = 0 dB).
    f_3db, f_null : float
        Half-power frequency and first null [Hz], marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    f = np.asarray(frequency, dtype=float)
    fig, ax = plt.subplots(figsize=(6.0, 2.8))
    ax.plot(f, 10 * np.log10(np.maximum(measured, 1e-12)), color="C0", linewidth=1.0,
            label="estimate (Welch)")
    ax.plot(f, 10 * np.log10(np.maximum(theory, 1e-12)), "--", color="C1", label="formula")
    ax.axhline(-3, color="0.5", linestyle=":", linewidth=0.8)
    ax.axvline(f_3db, color="C2", linewidth=0.9, label=f"-3 dB at {f_3db:.1f} Hz")
    ax.axvline(f_null, color="C3", linewidth=0.9, label=f"first null at {f_null:.1f} Hz")
    ax.set(xlabel="frequency [Hz]", ylabel="power [dB re low frequency]", ylim=(-30, 3),
           xlim=(0, f.max()), title="PRBS with each bit held 3 samples")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return fig


def plot_sampling_time(checks: Mapping[str, SamplingTimeCheck], T: float = paper.DT) -> Figure:
    """The sampling-time rule of ref. [10]: autocorrelations, their first minima and the band.

    Parameters
    ----------
    checks : mapping of str to paperlib.identify.SamplingTimeCheck
        Signal name -> :class:`paperlib.identify.SamplingTimeCheck`.
    T : float
        Sampling time to place in the bands [s].

    Returns
    -------
    matplotlib.figure.Figure
        One axes per signal (lags in ms) and a last one with the admissible
        bands ``tau_m/20 .. tau_m/10`` [ms] and ``T``.
    """
    if not checks:
        raise ValueError("checks is empty; pass {name: sampling_time_check(...)}.")
    n = len(checks)
    fig, axes = plt.subplots(1, n + 1, figsize=(3.2 * (n + 1), 2.8))
    for ax, (name, c) in zip(axes, checks.items(), strict=False):
        lag_ms = 1000 * c.lags
        keep = lag_ms <= max(4 * 1000 * c.tau_m, 100)
        ax.plot(lag_ms[keep], c.r_linear[keep], label="linear")
        ax.plot(lag_ms[keep], c.r_squared[keep], "--", label="squared")
        for tau, style in ((c.tau_linear, "C0"), (c.tau_squared, "C1")):
            if np.isfinite(tau):
                k = int(round(tau / (c.lags[1] - c.lags[0])))
                value = c.r_linear[k] if style == "C0" else c.r_squared[k]
                ax.plot(1000 * tau, value, "o", color=style)
        ax.axvline(1000 * c.tau_m, color="0.3", linestyle=":", linewidth=0.9)
        ax.set(title=f"{name}: tau_m = {1000 * c.tau_m:.0f} ms", xlabel="lag [ms]",
               ylabel="autocorrelation")
        ax.legend(loc="upper right")
    band = axes[-1]
    names = list(checks)
    for i, name in enumerate(names):
        c = checks[name]
        band.plot([1000 * c.T_min, 1000 * c.T_max], [i, i], linewidth=6, color="C2",
                  solid_capstyle="butt")
    band.axvline(1000 * T, color="C3", linestyle="--", label=f"T = {1000 * T:.0f} ms")
    band.set_yticks(range(len(names)), names)
    band.set_ylim(-0.7, len(names) - 0.3)
    band.set(xlabel="sampling time [ms]", title="tau_m/20 .. tau_m/10")
    band.legend(loc="lower right")
    fig.tight_layout()
    return fig


def fig5(data: pd.DataFrame, t_max: float = 30.0) -> Figure:
    """Fig. 5: part of the PRBS data used for estimation (inputs, x and y, unwrapped theta).

    Parameters
    ----------
    data : pandas.DataFrame
        The PRBS record.
    t_max : float
        Last time shown [s] (the paper: 30 s).

    Returns
    -------
    matplotlib.figure.Figure
    """
    amp = float(np.abs(data[["u1", "u2"]].to_numpy()).max())
    return plot_record_panels(data, t_max=t_max, title="PRBS identification data (Fig. 5)",
                         inputs_ylim=(-1.3 * amp, 1.3 * amp))


def plot_els_convergence(history: pd.DataFrame, paper_coefficients: pd.DataFrame | None = None,
                         coefficients: Sequence[str] = ("a1", "b1", "b2"),
                         margins: pd.DataFrame | None = None) -> Figure:
    """ELS iteration by iteration: each coefficient of each line against the iteration.

    Parameters
    ----------
    history : pandas.DataFrame
        ``RobotModel.history`` from :func:`paperlib.identify.fit_els`
        (columns ``iteration, line, coefficient, value``; iteration 0 is LS).
    paper_coefficients : pandas.DataFrame, optional
        Eq. (5) (:data:`paperlib.paper.COEFFICIENTS`), drawn dashed.
    coefficients : sequence of str
        Rows of the grid.
    margins : pandas.DataFrame, optional
        The convergence margin ``min Re(1/C) - 1/2`` per iteration and line
        (:func:`paperlib.identify.spr_margin_history`), drawn as a last row
        with the zero line: below it the convergence condition fails.

    Returns
    -------
    matplotlib.figure.Figure
        A grid: one row per coefficient (and one for the margins), one
        column per line.
    """
    rows_total = len(coefficients) + (margins is not None)
    fig, axes = plt.subplots(rows_total, 3, figsize=(8.5, 1.9 * rows_total),
                             sharex=True, squeeze=False)
    for i, name in enumerate(coefficients):
        for j, line in enumerate(OUTPUTS):
            ax = axes[i, j]
            rows = history[(history["line"] == line) & (history["coefficient"] == name)]
            ax.plot(rows["iteration"], rows["value"], "o-", markersize=3, label="ELS")
            if paper_coefficients is not None:
                ax.axhline(paper_coefficients.loc[name, line], color="C3", linestyle="--",
                           linewidth=0.9, label="eq. (5)")
            if i == 0:
                ax.set_title(f"{line} line")
            if j == 0:
                ax.set_ylabel(name)
            if i == rows_total - 1:
                ax.set_xlabel("iteration (0 = LS)")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if margins is not None:
        for j, line in enumerate(OUTPUTS):
            ax = axes[-1, j]
            ax.axhline(0.0, color="0.3", linewidth=0.8)
            ax.plot(margins.index, margins[line], "s-", color="C2", markersize=3,
                    label=f"last {margins[line].iloc[-1]:+.4f}")
            later = margins[line].iloc[1:] if len(margins) > 1 else margins[line]
            low, high = min(float(later.min()), 0.0), max(float(later.max()), 0.0)
            pad = 0.25 * max(high - low, 1e-3)
            ax.set_ylim(low - pad, high + pad)      # the first iteration may lie far below
            if float(margins[line].iloc[0]) < low - pad:
                ax.annotate(f"iteration {margins.index[0]}: {margins[line].iloc[0]:.2f}",
                            xy=(0.02, 0.04), xycoords="axes fraction", fontsize=7)
            ax.set_xlabel("iteration (0 = LS)")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.legend(loc="best", fontsize=7)
        axes[-1, 0].set_ylabel("min Re(1/C) - 1/2")
    axes[0, 0].legend(loc="lower right")
    fig.tight_layout()
    return fig


def plot_residual_tests(corr: ResidualCorrelations, title: str | None = None) -> Figure:
    """Residual autocorrelation and residual-input cross-correlation with the 95 % band.

    Parameters
    ----------
    corr : paperlib.identify.ResidualCorrelations
        Residuals ``x, y, theta``, inputs ``u1, u2``.
    title : str, optional
        Title above the grid.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows by three columns: top the autocorrelations (lags >= 1), bottom
        the cross-correlations with ``u1`` and ``u2`` (positive lags: the
        input leads).
    """
    residuals = list(corr.auto.columns)
    fig, axes = plt.subplots(2, len(residuals), figsize=(9.0, 4.4), squeeze=False)
    for j, name in enumerate(residuals):
        ax = axes[0, j]
        lags = corr.auto.index.to_numpy()[1:]
        ax.vlines(lags, 0, corr.auto[name].to_numpy()[1:], color="C0")
        ax.set_title(f"{name}: autocorrelation")
        ax = axes[1, j]
        for k, (_, uname) in enumerate(c for c in corr.cross.columns if c[0] == name):
            values = corr.cross[(name, uname)]
            ax.plot(values.index, values.to_numpy(), "o-" if k == 0 else "s--", markersize=2.5,
                    linewidth=0.8, label=uname)
        ax.set_title(f"{name}: cross-correlation")
        ax.set_xlabel("lag [samples]")
        ax.legend(loc="upper left")
    for ax in axes.ravel():
        ax.axhspan(-corr.band, corr.band, color="C2", alpha=0.2, linewidth=0)
        ax.axhline(0, color="0.3", linewidth=0.6)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_open_closed_loop(table: pd.DataFrame) -> Figure:
    """Consideration 1: the turn-rate gain error of each seed, closed against open loop.

    Parameters
    ----------
    table : pandas.DataFrame
        Output of :func:`paperlib.studies.open_closed_loop_study`.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per method; bars of ``100 * gain_error`` [%] per seed.
    """
    methods = list(dict.fromkeys(table["method"]))
    fig, axes = plt.subplots(1, len(methods), figsize=(3.4 * len(methods), 2.6), sharey=True,
                             squeeze=False)
    for ax, method in zip(axes[0], methods, strict=True):
        part = table[table["method"] == method]
        pivot = part.pivot_table(index="seed", columns="record", values="gain_error")
        x = np.arange(len(pivot))
        for k, record in enumerate(("open", "closed")):
            ax.bar(x + (k - 0.5) * 0.38, 100 * pivot[record], width=0.38, label=record)
        ax.axhline(0, color="0.3", linewidth=0.6)
        ax.set_xticks(x, [f"seed {s}" for s in pivot.index])
        ax.set_title(method.upper())
    axes[0, 0].set_ylabel("turn-gain error [%]")
    axes[0, 0].legend()
    fig.tight_layout()
    return fig
