"""Metrics of closed-loop responses: step and disturbance metrics, IAE, steady offset,
command variance.

Every function takes the responses as arrays (one column per case) and its
thresholds as arguments (``band`` for settling, ``start`` for the window of a
steady offset), in the manner of ``control.step_info(..., SettlingTimeThreshold=...)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

__all__ = ["SETTLING_BAND", "SETTLING_BANDS", "band_entry_time", "band_free_metrics",
           "command_variance", "disturbance_metrics", "iae", "median_spread",
           "setpoint_crossings", "settling_profile", "steady_offset", "step_metrics",
           "step_metrics_batch"]

#: Default settling band of the metrics (fraction of the step); every function takes ``band``.
#: One convention for set-point steps and disturbances: the band is ``band |r - y[0]|`` about
#: the set-point ``r`` and the time it is entered for good is interpolated between samples
#: (:func:`band_entry_time`).
SETTLING_BAND = 0.05

#: A range of settling bands (fractions of the step) for :func:`settling_profile`: a
#: settling time that changes much from one band to the next hinges on its band.
SETTLING_BANDS = (0.02, 0.03, 0.05, 0.07, 0.10)


#: Elements per block of :func:`step_metrics_batch` (samples x cases).
_METRICS_BLOCK = 2 ** 18


def _column_blocks(n_rows: int, n_cols: int) -> list[slice]:
    """Slices of at most about ``_METRICS_BLOCK`` elements over the columns of an array.

    No block has one column unless the array has: numpy sums a single column
    pairwise and a block of columns row by row, and the metrics of a case must
    not depend on how many cases share its batch (a chunked sweep gives the
    bits of one batch).
    """
    width = max(2, _METRICS_BLOCK // max(1, n_rows))
    starts = list(range(0, n_cols, width))
    if len(starts) > 1 and n_cols - starts[-1] == 1:
        starts.pop()                      # the lone last column joins the block before
    return [slice(a, b) for a, b in zip(starts, [*starts[1:], n_cols], strict=True)]


def _crossing_time(t, y, level):
    """First time ``y`` (n, N) reaches ``level``, linearly interpolated; NaN if never."""
    above = y >= level
    i = np.argmax(above, axis=0)
    cols = np.arange(y.shape[1])
    reached = above[i, cols]
    i0 = np.maximum(i - 1, 0)
    y0, y1 = y[i0, cols], y[i, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where((i > 0) & (y1 != y0), (level - y0) / (y1 - y0), 0.0)
    time = np.where(i > 0, t[i0] + frac * (t[i] - t[i0]), t[i])
    return np.where(reached, time, np.nan)


def band_entry_time(t: np.ndarray, err: np.ndarray, band: float,
                    outside: np.ndarray | None = None) -> np.ndarray:
    """When each response enters the band for good, linearly interpolated between samples.

    The last sample outside the band and the next one bracket the crossing of
    ``err = band``; the time is interpolated between them, as ``control.step_info``
    does for a settling time.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s], ``(n,)``.
    err : numpy.ndarray
        Distance from the set-point as a fraction of the step, ``|y - r| / |r - y[0]|``,
        shape ``(n, N)``.
    band : float
        Half-width of the band, a fraction of the step (0.05: 5 %).
    outside : numpy.ndarray of bool, optional
        ``(n, N)``: the samples that count as outside (default ``err > band``; a caller
        leaves out samples before a disturbance or after the end used).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` [s]: ``t[0]`` for a response never outside; the caller decides what a
        response still outside at its last sample means (``inf``).
    """
    if outside is None:
        outside = err > band
    n = err.shape[0]
    cols = np.arange(err.shape[1])
    last = n - 1 - np.argmax(outside[::-1], axis=0)          # last sample outside the band
    ever = outside[last, cols]
    nxt = np.minimum(last + 1, n - 1)
    e0, e1 = err[last, cols], err[nxt, cols]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.clip((e0 - band) / (e0 - e1), 0.0, 1.0)
    return np.where(ever, t[last] + frac * (t[nxt] - t[last]), t[0])


def step_metrics_batch(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike,
                       end: ArrayLike | None = None, *,
                       band: float = SETTLING_BAND) -> pd.DataFrame:
    """Step-response metrics of many responses at once.

    Parameters
    ----------
    t : array_like
        Sample times [s], shape ``(n,)``, uniform.
    y : array_like
        Responses, shape ``(n, N)`` (one column per case) [rad].
    setpoint : float or array_like
        Final value aimed at [rad], scalar or ``(N,)``.
    end : float or array_like, optional
        Use only the samples with ``t < end`` [s] (per case), e.g. up to a
        disturbance; default all.
    band : float
        Settling band, a fraction of the step (0.05: 5 %).

    Returns
    -------
    pandas.DataFrame
        One row per case: ``rise_time`` [s] (10 % to 90 % of the step, linearly
        interpolated; NaN if 90 % is never reached), ``settling_time`` [s]
        (from t[0] until the response stays within ``band`` of the step; ``inf``
        if it is outside the band at the last sample used), ``overshoot`` [%
        of the step, 0 if none], ``iae`` [rad s] (``sum |r - y| dt``), and
        ``final_error`` [rad] at the last sample used. A response with NaN or
        inf gets NaN rise time, overshoot and final error and ``inf`` settling
        time and IAE. The step is measured from ``y[0]``.
    """
    t, y = _columns(t, y)
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise ValueError("t must increase.")
    band = _check_band(band)
    n, n_cases = y.shape
    setpoint = np.broadcast_to(np.asarray(setpoint, dtype=float), (n_cases,))
    end = np.broadcast_to(np.asarray(np.inf if end is None else end, dtype=float), (n_cases,))
    # blocks of cases keep the (n, block) temporaries in cache
    blocks = _column_blocks(n, n_cases)
    if len(blocks) > 1:
        return pd.concat([_step_metrics_block(t, y[:, b], setpoint[b], end[b], dt, band)
                          for b in blocks], ignore_index=True)
    return _step_metrics_block(t, y, setpoint, end, dt, band)


def _step_metrics_block(t, y, setpoint, end, dt, band):
    """:func:`step_metrics_batch` on one block of cases."""
    n, n_cases = y.shape
    count = np.searchsorted(t, end, side="left")                 # samples with t < end
    if (count < 2).any():
        raise ValueError("end leaves fewer than two samples for a case; give a later end.")
    cols = np.arange(n_cases)
    last_used = count - 1
    start = y[0]
    amplitude = setpoint - start
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        # every array below is (n, N): few passes over them, as this runs on 10^4 cases
        yn = (y - start) / np.where(amplitude == 0, 1.0, amplitude)
        truncated = count < n
        good = np.isfinite(yn)
        if truncated.any():
            rows = np.arange(n)[:, None] >= count[None, :]
            good[rows] = True
            yn[rows] = -np.inf                                  # never above, never counted
        finite = good.all(axis=0)
        if (finite & (amplitude == 0)).any():
            raise ValueError("the set-point equals the initial value: there is no step to "
                             "measure.")
        rise = _crossing_time(t, yn, 0.9) - _crossing_time(t, yn, 0.1)
        err = np.abs(yn - 1.0)
        outside = err > band
        if truncated.any():
            outside[rows] = False
        settling = band_entry_time(t, err, band, outside)
        settling = np.where(outside[last_used, cols], np.inf, settling)
        overshoot = np.maximum(yn.max(axis=0) - 1.0, 0.0) * 100.0
        if truncated.any():
            err[rows] = 0.0
        iae = err.sum(axis=0) * np.abs(amplitude) * dt
        final = np.abs(setpoint - y[last_used, cols])
    return pd.DataFrame({
        "rise_time": np.where(finite, rise, np.nan),
        "settling_time": np.where(finite, settling, np.inf),
        "overshoot": np.where(finite, overshoot, np.nan),
        "iae": np.where(finite, iae, np.inf),
        "final_error": np.where(finite, final, np.nan),
    })


def _step_arrays(t, y, setpoint):
    """Uniform ``t``, ``y`` (n, N) and the normalised response ``(y - y0) / (r - y0)``."""
    t, y = _columns(t, y)
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise ValueError("t must increase.")
    setpoint = np.broadcast_to(np.asarray(setpoint, dtype=float), (y.shape[1],))
    amplitude = setpoint - y[0]
    if (amplitude == 0).any():
        raise ValueError("the set-point equals the initial value: there is no step to measure.")
    return t, dt, (y - y[0]) / amplitude, np.abs(amplitude)


def settling_profile(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike,
                     bands: Sequence[float] = SETTLING_BANDS) -> pd.DataFrame:
    """Settling time of each response in each of several bands.

    One band's settling time can hinge on the band: a response that swings
    just around the band's edge enters a 5 % band late and a 7 % band early.
    The profile over a range of bands shows whether it does.

    Parameters
    ----------
    t : array_like
        Sample times [s], shape ``(n,)``, uniform.
    y : array_like
        Responses, shape ``(n,)`` or ``(n, N)`` [rad].
    setpoint : float or array_like
        Final value aimed at [rad], scalar or ``(N,)``.
    bands : sequence of float
        Settling bands, fractions of the step (default :data:`SETTLING_BANDS`).

    Returns
    -------
    pandas.DataFrame
        One row per response, one column per band (named ``"settling_2%"`` ...)
        [s], interpolated as in :func:`step_metrics_batch`; ``inf`` when the
        response is outside the band at the last sample.
    """
    bands = [_check_band(b) for b in np.atleast_1d(bands)]
    if not bands:
        raise ValueError("bands is empty; give at least one band (e.g. SETTLING_BANDS).")
    t, _, yn, _ = _step_arrays(t, y, setpoint)
    err = np.abs(yn - 1.0)
    out = {}
    for band in bands:
        outside = err > band
        entry = band_entry_time(t, err, band, outside)
        out[f"settling_{band:.0%}"] = np.where(outside[-1], np.inf, entry)
    return pd.DataFrame(out)


def band_free_metrics(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike) -> pd.DataFrame:
    """Step metrics that need no settling band: ITAE and the time to 90 %.

    Parameters
    ----------
    t : array_like
        Sample times [s], shape ``(n,)``, uniform; the step is at ``t[0]``.
    y : array_like
        Responses, shape ``(n,)`` or ``(n, N)`` [rad].
    setpoint : float or array_like
        Final value aimed at [rad], scalar or ``(N,)``.

    Returns
    -------
    pandas.DataFrame
        One row per response: ``itae`` [rad s^2], ``sum (t - t0) |r - y| dt``,
        which weighs a late error more than an early one, and ``time_to_90``
        [s], when the response first reaches 90 % of the step (interpolated;
        NaN if never).
    """
    t, dt, yn, amplitude = _step_arrays(t, y, setpoint)
    err = np.abs(yn - 1.0) * amplitude
    itae = ((t - t[0])[:, None] * err).sum(axis=0) * dt
    return pd.DataFrame({"itae": itae, "time_to_90": _crossing_time(t, yn, 0.9) - t[0]})


def step_metrics(t: ArrayLike | pd.DataFrame, y: ArrayLike | str | None = None,
                 setpoint: float | None = None, *, band: float = SETTLING_BAND) -> pd.Series:
    """Step-response metrics of one response (see :func:`step_metrics_batch`).

    Parameters
    ----------
    t : array_like or pandas.DataFrame
        Sample times [s]; or a :func:`paperlib.orientation.closed_loop` result (then ``y`` names
        the column to use, default ``"theta"``, and the set-point is its own).
    y : array_like or str
        Response [rad] (or a column name, with a DataFrame).
    setpoint : float
        Final value aimed at [rad].
    band : float
        Settling band, a fraction of the step.

    Returns
    -------
    pandas.Series
        ``rise_time, settling_time, overshoot, iae, final_error``.
    """
    if isinstance(t, pd.DataFrame):
        frame = t
        column = "theta" if y is None else y
        if column not in frame.columns:
            raise ValueError(f"the DataFrame has no column {column!r}; use 'theta' or "
                             "'theta_true'.")
        t, y, setpoint = frame["t"], frame[column], frame["setpoint"].iloc[-1]
    if y is None or setpoint is None:
        raise ValueError("give t, y and setpoint, or one closed_loop DataFrame.")
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"y must be 1-D for step_metrics; use step_metrics_batch for {y.shape}.")
    return step_metrics_batch(t, y[:, None], float(setpoint), band=band).iloc[0]


def disturbance_metrics(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike, start: ArrayLike, *,
                        band: float = SETTLING_BAND) -> pd.DataFrame:
    """How a loop rejects a disturbance that starts at ``start`` [s].

    Parameters
    ----------
    t : array_like
        Sample times [s], ``(n,)``.
    y : array_like
        Response [rad], ``(n,)`` or ``(n, N)``.
    setpoint : float or array_like
        Set-point [rad] (the disturbance should start after the loop settled).
    start : float or array_like
        Time the disturbance begins [s], scalar or one per case.
    band : float
        Recovery band, a fraction of the set-point step ``|r - y[0]|`` (0.05: 5 %), the
        settling band of :func:`step_metrics_batch`.

    Returns
    -------
    pandas.DataFrame
        One row per case: ``peak_deviation`` [rad] (largest ``|y - r|`` from
        ``start`` on), ``recovery_time`` [s] (from ``start`` until ``y`` stays
        within the band, the crossing interpolated between samples as for a settling
        time, :func:`band_entry_time`; ``inf`` if outside at the end, 0 if never
        outside) and ``iae`` [rad s] from ``start`` on.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.shape[0] != t.size or t.ndim != 1 or t.size < 2:
        raise ValueError("y must have one row per time in t (and t at least two samples).")
    n_cases = y.shape[1]
    setpoint = np.broadcast_to(np.asarray(setpoint, dtype=float), (n_cases,))
    start = np.broadcast_to(np.asarray(start, dtype=float), (n_cases,))
    if not (np.isfinite(start).all() and (start <= t[-2]).all()):
        raise ValueError(f"start must be a finite time before {t[-2]:.3f} s (at least two "
                         "samples after it); start the disturbance earlier.")
    band = _check_band(band)
    dt = float(np.median(np.diff(t)))
    peak, recovery, total = (np.empty(n_cases) for _ in range(3))
    for b in _column_blocks(t.size, n_cases):     # (n, block) temporaries, not (n, N)
        after = t[:, None] >= start[None, b] - 1e-12
        dev = np.where(after, np.abs(y[:, b] - setpoint[b]), 0.0)
        with np.errstate(invalid="ignore", over="ignore"):
            err = dev / np.maximum(np.abs(setpoint[b] - y[0, b]), 1e-12)  # fraction of step
            outside = after & (err > band)
            back = np.where(outside.any(axis=0),
                            band_entry_time(t, err, band, outside) - start[b], 0.0)
        recovery[b] = np.where(outside[-1], np.inf, back)
        peak[b], total[b] = dev.max(axis=0), dev.sum(axis=0) * dt
    return pd.DataFrame({"peak_deviation": peak, "recovery_time": recovery, "iae": total})


def _check_band(band):
    if not (np.isfinite(band) and 0 < band < 1):
        raise ValueError(f"band must be a fraction of the step in (0, 1), e.g. 0.05 for 5 %, "
                         f"got {band!r}.")
    return float(band)


def _columns(t, y):
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.size or t.size < 2:
        raise ValueError(f"t must be 1-D with one time per row of y (at least two); got t "
                         f"{t.shape}, y {y.shape}.")
    return t, y


def _window(t, start, end):
    start = -np.inf if start is None else float(start)
    end = np.inf if end is None else float(end)
    rows = (t >= start - 1e-12) & (t < end)
    if rows.sum() < 1:
        raise ValueError(f"no sample lies in [{start}, {end}) s; give a window inside the run.")
    return rows


def iae(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike, start: float | None = None,
        end: float | None = None) -> np.ndarray:
    """Integral of the absolute error, ``sum |r - y| dt`` [rad s], per column.

    Parameters
    ----------
    t : array_like
        Sample times [s], ``(n,)``, uniform.
    y : array_like
        Responses [rad], ``(n,)`` or ``(n, N)``.
    setpoint : float or array_like
        Set-point [rad], scalar or ``(N,)``.
    start, end : float, optional
        Window ``start <= t < end`` [s]; default the whole run.

    Returns
    -------
    numpy.ndarray
        ``(N,)``.
    """
    t, y = _columns(t, y)
    rows = _window(t, start, end)
    dt = float(np.median(np.diff(t)))
    return np.abs(np.asarray(setpoint, dtype=float) - y[rows]).sum(axis=0) * dt


def steady_offset(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike, start: float,
                  end: float | None = None) -> np.ndarray:
    """Mean error ``r - y`` over a late window ``start <= t < end`` [rad], per column.

    A loop that settles returns to its set-point; quantised commands or a
    constant load leave an offset this measures (signed: positive means the
    response stays below the set-point).

    Parameters
    ----------
    t, y, setpoint
        As in :func:`iae`.
    start : float
        Start of the window [s] (after the transient).
    end : float, optional
        End of the window [s]; default the end of the run.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` [rad].
    """
    t, y = _columns(t, y)
    rows = _window(t, start, end)
    return (np.asarray(setpoint, dtype=float) - y[rows]).mean(axis=0)


def command_variance(t: ArrayLike, u: ArrayLike, start: float | None = None,
                     end: float | None = None) -> np.ndarray:
    """Variance of the command over a window [u^2], per column.

    With the camera noise in the loop, what the noise does to the actuators:
    the variance of ``u`` about its mean over ``start <= t < end``.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    u : array_like
        Commands [u], ``(n,)`` or ``(n, N)``.
    start, end : float, optional
        Window [s]; default the whole run.

    Returns
    -------
    numpy.ndarray
        ``(N,)``.
    """
    t, u = _columns(t, u)
    rows = _window(t, start, end)
    return u[rows].var(axis=0)


def setpoint_crossings(t: ArrayLike, y: ArrayLike, setpoint: ArrayLike, *,
                       band: float = SETTLING_BAND, start: float | None = None,
                       end: float | None = None) -> np.ndarray:
    """How often each response swings across its set-point: a count of oscillations.

    A crossing is counted each time the error ``y - r`` goes from above
    ``+band |r - y[0]|`` to below ``-band |r - y[0]|`` or back (hysteresis: noise
    that wiggles inside the band counts nothing). The first arrival from the
    initial value is not a crossing; the first overshoot beyond the band is.

    Parameters
    ----------
    t : array_like
        Sample times [s], ``(n,)``.
    y : array_like
        Responses [rad], ``(n,)`` or ``(n, N)``.
    setpoint : float or array_like
        Set-point [rad], scalar or ``(N,)``.
    band : float
        Half-width of the hysteresis, a fraction of the step (0.05: 5 %).
    start, end : float, optional
        Window ``start <= t < end`` [s] in which crossings are counted
        (the side of the set-point is tracked from the first sample on).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` whole numbers of crossings.
    """
    t, y = _columns(t, y)
    band = _check_band(band)
    rows = _window(t, start, end)
    setpoint = np.broadcast_to(np.asarray(setpoint, dtype=float), (y.shape[1],))
    width = band * np.abs(setpoint - y[0])
    err = y - setpoint
    side = np.where(err > width, 1, np.where(err < -width, -1, 0))
    # hysteresis: carry the last side left outside the band forward over the samples inside it
    # (a forward fill along time, vectorised over the cases)
    index = np.where(side != 0, np.arange(len(t))[:, None], 0)
    np.maximum.accumulate(index, axis=0, out=index)
    held = np.take_along_axis(side, index, axis=0)
    flips = (held[1:] * held[:-1] < 0) & rows[1:, None]
    return flips.sum(axis=0)


def median_spread(table: pd.DataFrame, columns: Sequence[str], by: str | list[str], *,
                  spread: str = "iqr", worst: bool = False) -> pd.DataFrame:
    """Median of each metric over the runs of each group, with its spread.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per run (e.g. per loop and camera seed).
    columns : sequence of str
        The metrics to summarise.
    by : str or list of str
        Column(s) that name a group (e.g. ``"label"``); groups keep their order.
    spread : {"iqr", "range"}
        ``"iqr"``: the 25 % and 75 % quantiles (``q25``, ``q75``); ``"range"``:
        the smallest and largest value (``min``, ``max``). ``inf`` values
        (a run that never settles) are kept.
    worst : bool
        Add ``worst``: the run of the group farthest from zero (the largest
        value of a time, an overshoot or an IAE; the largest offset of either
        sign), so that a median never hides its worst seed.

    Returns
    -------
    pandas.DataFrame
        Indexed by the groups, with columns ``(metric, statistic)``:
        ``median`` and the two ends of the spread, and ``runs`` (the number
        of runs of the group).
    """
    columns = list(columns)
    missing = sorted((set(columns) | set(np.atleast_1d(by))) - set(table.columns))
    if missing:
        raise ValueError(f"table has no columns {missing}; give the per-run table of the "
                         "trials (e.g. experiments.trial_metrics).")
    if spread not in ("iqr", "range"):
        raise ValueError(f"spread must be 'iqr' or 'range', got {spread!r}.")
    groups = table.groupby(by, sort=False)[columns]
    if spread == "iqr":
        # pandas interpolates inf - inf to NaN: take the quantiles with inf as the largest
        # float and give inf back to a quantile that reaches into the runs that never settle
        big = np.finfo(float).max
        finite = table.replace({np.inf: big, -np.inf: -big}).groupby(by, sort=False)[columns]
        low, high = (v.mask(v.abs() > big / 2, np.sign(v) * np.inf)
                     for v in (finite.quantile(0.25), finite.quantile(0.75)))
        names = ("q25", "q75")
    else:
        low, high = groups.min(), groups.max()
        names = ("min", "max")
    stats = {"median": groups.median(), names[0]: low, names[1]: high}
    if worst:
        stats["worst"] = groups.agg(lambda v: v.iloc[np.argmax(np.abs(v.to_numpy(float)))])
        names = (*names, "worst")
    out = pd.concat(stats, axis=1)
    out = out.swaplevel(axis=1)[[(c, s) for c in columns for s in ("median", *names)]]
    out[("runs", "")] = groups.size()
    return out
