"""Judging a fitted model: fit on a record, residual whiteness and independence."""

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..datasets.schema import validate_data
from ..model import OUTPUTS, RobotModel
from .common import check_count

__all__ = ["ResidualCorrelations", "fit_metrics", "ljung_box", "normalised_autocorrelation",
           "residual_correlations", "validate"]


def _as_frame(values, name):
    if isinstance(values, pd.DataFrame):
        return values
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 1-D or 2-D, got shape {arr.shape}.")
    return pd.DataFrame(arr)


def fit_metrics(measured, predicted):
    """RMSE and normalised fit [%] of a prediction, per output.

    ``fit = 100 (1 - ||y - yhat|| / ||y - mean(y)||)``: 100 % is perfect,
    0 % is no better than the mean. Rows where either is NaN (no
    prediction yet) are left out.

    Parameters
    ----------
    measured, predicted : pandas.DataFrame or array_like
        Same shape; with DataFrames, the columns of ``predicted`` found in
        ``measured`` (e.g. ``x, y, theta``) are compared, rows by index.

    Returns
    -------
    pandas.DataFrame
        Index: the outputs; columns ``rmse`` (units of the output) and ``fit_percent``.
    """
    measured, predicted = _as_frame(measured, "measured"), _as_frame(predicted, "predicted")
    if isinstance(measured.columns, pd.RangeIndex) != isinstance(predicted.columns,
                                                                 pd.RangeIndex):
        raise ValueError("measured and predicted must both be arrays or both DataFrames.")
    columns = [c for c in predicted.columns if c in measured.columns and c != "t"]
    if not columns:
        raise ValueError("measured and predicted share no output column; name them alike "
                         "(e.g. x, y, theta).")
    if len(measured) != len(predicted):
        raise ValueError(f"measured has {len(measured)} rows, predicted {len(predicted)}; "
                         "compare records of the same length.")
    out = {}
    for c in columns:
        y = measured[c].to_numpy(dtype=float)
        yhat = predicted[c].to_numpy(dtype=float)
        ok = np.isfinite(y) & np.isfinite(yhat)
        if ok.sum() < 2:
            raise ValueError(f"output {c!r} has fewer than 2 rows with both a measurement "
                             "and a prediction.")
        err = y[ok] - yhat[ok]
        spread = np.linalg.norm(y[ok] - y[ok].mean())
        fit = 100.0 * (1.0 - np.linalg.norm(err) / spread) if spread > 0 else np.nan
        out[c] = (float(np.sqrt(np.mean(err ** 2))), float(fit))
    return pd.DataFrame.from_dict(out, orient="index", columns=["rmse", "fit_percent"])


def validate(model, data):
    """One-step-ahead and free-run fit of a model on a record.

    The one-step prediction is ``model.predict(data, 1)``; the free run is
    ``model.simulate`` from the recorded inputs, started at the measured
    first sample (so the record should start with the robot at rest).

    Parameters
    ----------
    model : RobotModel
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``, sampled at ``model.dt``.

    Returns
    -------
    pandas.DataFrame
        Index ``x, y, theta``; columns ``one_step_rmse``,
        ``one_step_fit_percent``, ``free_run_rmse``, ``free_run_fit_percent``
        (RMSE in px or rad).
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    one_step = model.predict(data, 1)
    clean = validate_data(data)
    first = clean.iloc[0]
    free = model.simulate(clean["u1"], clean["u2"],
                          initial={c: first[c] for c in OUTPUTS})
    free.index = data.index
    measured = data[list(OUTPUTS)]
    a = fit_metrics(measured, one_step[list(OUTPUTS)]).add_prefix("one_step_")
    b = fit_metrics(measured, free[list(OUTPUTS)]).add_prefix("free_run_")
    return pd.concat([a, b], axis=1).loc[list(OUTPUTS)]


@dataclass(frozen=True)
class ResidualCorrelations:
    """Result of :func:`residual_correlations`.

    Attributes
    ----------
    auto : pandas.DataFrame
        Index ``lag`` 0..max_lag [samples]; one column per residual.
    cross : pandas.DataFrame
        Index ``lag`` -max_lag..max_lag; columns ``(residual, input)``;
        ``cross.loc[tau] = corr(e[k], u[k - tau])`` (positive lags: the
        input leads).
    band : float
        The 95 % band ``1.96 / sqrt(N)`` of a white, independent residual.
    n : int
        Samples used.
    """

    auto: pd.DataFrame
    cross: pd.DataFrame
    band: float
    n: int

    def outside_band(self):
        """Fraction of lags (lag 0 of ``auto`` excluded) outside the band, per column."""
        auto = (self.auto.iloc[1:].abs() > self.band).mean()
        cross = (self.cross.abs() > self.band).mean()
        return auto, cross


def residual_correlations(residuals, u, max_lag=20):
    """Residual autocorrelation and residual-input cross-correlation with 95 % bands.

    A good model leaves residuals that are white (autocorrelation inside
    +-1.96/sqrt(N) at every lag but 0) and independent of the inputs
    (cross-correlation inside the band at every lag). Rows where a
    residual is NaN (the first rows of a fit) are dropped.

    Parameters
    ----------
    residuals : pandas.DataFrame or array_like, shape (N,) or (N, c)
        E.g. ``model.residuals`` (columns ``x, y, theta``).
    u : pandas.DataFrame or array_like, shape (N,) or (N, m)
        The inputs, e.g. ``data[["u1", "u2"]]``, row-aligned with ``residuals``.
    max_lag : int
        Largest lag [samples].

    Returns
    -------
    ResidualCorrelations
    """
    e = _as_frame(residuals, "residuals")
    v = _as_frame(u, "u")
    if len(e) != len(v):
        raise ValueError(f"residuals have {len(e)} rows and u {len(v)}; pass row-aligned data.")
    max_lag = check_count(max_lag, "max_lag", 1)
    e_val, v_val = e.to_numpy(dtype=float), v.to_numpy(dtype=float)
    ok = np.isfinite(e_val).all(axis=1) & np.isfinite(v_val).all(axis=1)
    e_val, v_val = e_val[ok], v_val[ok]
    n = len(e_val)
    if n <= max_lag + 1:
        raise ValueError(f"{n} usable rows are not more than max_lag + 1 = {max_lag + 1}; "
                         "use a smaller max_lag or more data.")
    e_val = e_val - e_val.mean(axis=0)
    v_val = v_val - v_val.mean(axis=0)
    e_norm = np.sqrt(np.sum(e_val ** 2, axis=0))
    v_norm = np.sqrt(np.sum(v_val ** 2, axis=0))
    if np.any(e_norm == 0) or np.any(v_norm == 0):
        raise ValueError("a residual or input column is constant; correlations are undefined.")
    from scipy import signal  # on first use: importing scipy.signal costs seconds

    middle = n - 1
    auto = {}
    for i, name in enumerate(e.columns):
        full = signal.correlate(e_val[:, i], e_val[:, i], mode="full", method="fft")
        auto[name] = full[middle:middle + max_lag + 1] / e_norm[i] ** 2
    cross = {}
    lags = np.arange(-max_lag, max_lag + 1)
    for i, ename in enumerate(e.columns):
        for j, uname in enumerate(v.columns):
            # correlate(a, b)[middle + tau] = sum_k a[k + tau] b[k] = sum_k e[k] u[k - tau]
            full = signal.correlate(e_val[:, i], v_val[:, j], mode="full", method="fft")
            cross[(ename, uname)] = full[middle + lags] / (e_norm[i] * v_norm[j])
    auto_df = pd.DataFrame(auto, index=pd.Index(np.arange(max_lag + 1), name="lag"))
    cross_df = pd.DataFrame(cross, index=pd.Index(lags, name="lag"))
    cross_df.columns = pd.MultiIndex.from_tuples(cross_df.columns, names=["residual", "input"])
    return ResidualCorrelations(auto_df, cross_df, 1.96 / np.sqrt(n), n)


def ljung_box(residuals, lags=20, fitted=0):
    """The Ljung-Box portmanteau test of whiteness, per residual column.

    ``Q = N (N + 2) sum_{k=1}^{h} r_k^2 / (N - k)`` with ``r_k`` the
    normalised autocorrelation at lag ``k`` and ``h = lags``; under the
    hypothesis of white residuals ``Q`` follows a chi-squared distribution
    with ``h - fitted`` degrees of freedom (:data:`scipy.stats.chi2`).
    Rows with NaN (the first rows of a fit) are dropped per column.

    Parameters
    ----------
    residuals : pandas.DataFrame or array_like, shape (N,) or (N, c)
        E.g. ``model.residuals`` (columns ``x, y, theta``).
    lags : int
        Number of lags ``h`` summed, >= 1.
    fitted : int
        Noise-model parameters estimated from the same residuals (``q`` of
        an ARMA noise model), subtracted from the degrees of freedom.

    Returns
    -------
    pandas.DataFrame
        Index: the residual columns; columns ``statistic``, ``dof``,
        ``p_value`` (small: not white; 0.05 is the usual threshold) and ``n``.
    """
    e = _as_frame(residuals, "residuals")
    lags = check_count(lags, "lags", 1)
    fitted = check_count(fitted, "fitted", 0)
    if fitted >= lags:
        raise ValueError(f"fitted ({fitted}) must be smaller than lags ({lags}).")
    from scipy.stats import chi2  # on first use: importing scipy.stats costs a second

    rows = {}
    for name in e.columns:
        x = e[name].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        n = len(x)
        if n <= lags + 1:
            raise ValueError(f"residual {name!r} has {n} usable rows, not more than "
                             f"lags + 1 = {lags + 1}; use fewer lags or more data.")
        r = normalised_autocorrelation(x - x.mean(), lags)
        k = np.arange(1, lags + 1)
        q = float(n * (n + 2) * np.sum(r[1:] ** 2 / (n - k)))
        dof = lags - fitted
        rows[name] = (q, dof, float(chi2.sf(q, dof)), n)
    table = pd.DataFrame.from_dict(rows, orient="index",
                                   columns=["statistic", "dof", "p_value", "n"])
    return table.astype({"dof": int, "n": int})


def normalised_autocorrelation(x, max_lag):
    """Biased autocorrelation of a zero-mean signal at lags 0..max_lag, 1 at lag 0 (FFT).

    Raises ValueError for a constant (all-zero) signal, whose autocorrelation
    is undefined.
    """
    from scipy import signal  # on first use: importing scipy.signal costs seconds

    x = np.asarray(x, dtype=float)
    full = signal.correlate(x, x, mode="full", method="fft")
    middle = len(x) - 1
    r = full[middle:middle + max_lag + 1]
    if r[0] <= 0:
        raise ValueError("the signal is constant (zero after removing the mean); its "
                         "autocorrelation is undefined.")
    return r / r[0]
