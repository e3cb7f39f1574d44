"""Judging a fitted model, in one place: by its predictions on a record (fit metrics,
one-step, k-step and free-run fit, the prediction error against the horizon, the
scores of several models) and by its residuals (whiteness, independence of the inputs,
Ljung-Box).

The residuals are a fit's own (``model.residuals``) or its one-step errors on
another record (:func:`validation_residuals`).
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import lazy, paper
from ..datasets.schema import check_whole_numbers, validate_data
from ..model import OUTPUTS, RobotModel
from .common import as_frame, check_count

__all__ = ["ResidualCorrelations", "fit_metrics", "ljung_box", "normalised_autocorrelation",
           "prediction_error_vs_horizon", "residual_correlations", "validate",
           "validation_residuals", "validation_scores", "whiteness_summary", "whiteness_table"]


def fit_metrics(measured: pd.DataFrame | ArrayLike,
                predicted: pd.DataFrame | ArrayLike) -> pd.DataFrame:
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
    measured, predicted = as_frame(measured, "measured"), as_frame(predicted, "predicted")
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


def validate(model: RobotModel, data: pd.DataFrame) -> pd.DataFrame:
    """One-step-ahead and free-run fit of a model on a record.

    The one-step prediction is ``model.predict(data, 1)``; the free run is
    ``model.simulate`` from the recorded inputs, started at the measured
    first sample (so the record should start with the robot at rest).

    Parameters
    ----------
    model : RobotModel
        The fitted model.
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


def prediction_error_vs_horizon(model: RobotModel, data: pd.DataFrame,
                                horizons: Sequence[int] | np.ndarray) -> pd.DataFrame:
    """Root-mean-square error of the k-step-ahead prediction against the horizon.

    Each horizon ``h`` is predicted by :meth:`paperlib.model.RobotModel.predict`
    (the recursion of section 5) and compared with the measurement. All
    horizons are scored on the *same* samples, those for which the longest
    horizon has its full history, so the rows of the table are comparable.

    Parameters
    ----------
    model : paperlib.model.RobotModel
        The fitted model.
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta`` (``t`` [s], positions [px],
        heading [rad]), sampled at ``model.dt``.
    horizons : sequence of int
        Steps ahead, each >= 1.

    Returns
    -------
    pandas.DataFrame
        Index ``horizon`` [samples]; columns ``x``, ``y`` [px] and
        ``theta`` [rad]: the RMSE of each output. ``attrs["samples"]`` is the
        number of samples scored.

    Raises
    ------
    ValueError
        ``horizons`` holds something other than whole numbers >= 1, or the
        record is too short for the longest horizon (raised by ``predict``,
        or here when no sample is left to score).
    """
    horizons = check_whole_numbers(horizons, "horizons", 1)
    first = int(horizons.max()) + max(1, model.delay - 1)   # first row valid for every horizon
    if len(data) <= first:
        raise ValueError(f"data has {len(data)} samples but the longest horizon needs more than "
                         f"{first}; give a longer record or shorter horizons.")
    measured = data[list(OUTPUTS)].to_numpy()[first:]
    rows = []
    # each predict call is vectorised over the record; the horizons are few
    for h in horizons:
        predicted = model.predict(data, int(h))[list(OUTPUTS)].to_numpy()[first:]
        rows.append(np.sqrt(np.mean((predicted - measured) ** 2, axis=0)))
    table = pd.DataFrame(rows, columns=list(OUTPUTS), index=pd.Index(horizons, name="horizon"))
    table.attrs["samples"] = len(measured)
    return table


def validation_scores(models: Mapping[str, RobotModel], data: pd.DataFrame,
                      horizon: int = paper.PREDICTION_HORIZON) -> pd.DataFrame:
    """One-step, k-step and free-run fit of several models on one record.

    Parameters
    ----------
    models : mapping of str to RobotModel
        The models to compare, by name.
    data : pandas.DataFrame
        A record the fits never saw (data schema).
    horizon : int
        Steps of the k-step prediction [samples] (the paper: 10).

    Returns
    -------
    pandas.DataFrame
        Index: the model names; columns ``(score, line)`` with scores
        ``one_step``, ``<horizon>_step`` and ``free_run`` (fit [%], see
        :func:`paperlib.identify.fit_metrics`).
    """
    if not models:
        raise ValueError("models is empty; give at least one name -> RobotModel.")
    rows = {}
    for name, model in models.items():
        v = validate(model, data)
        k = fit_metrics(data, model.predict(data, horizon))["fit_percent"]
        rows[name] = {("one_step", c): v.loc[c, "one_step_fit_percent"] for c in OUTPUTS}
        rows[name].update({(f"{horizon}_step", c): k.loc[c] for c in OUTPUTS})
        rows[name].update({("free_run", c): v.loc[c, "free_run_fit_percent"] for c in OUTPUTS})
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.columns = pd.MultiIndex.from_tuples(table.columns, names=["score", "line"])
    return table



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
        The 95 % band ``1.96 / sqrt(N)`` of a white, independent residual
        (dimensionless, like the correlations).
    n : int
        Samples used.
    """

    auto: pd.DataFrame
    cross: pd.DataFrame
    band: float
    n: int

    def outside_band(self) -> tuple[pd.Series, pd.Series]:
        """Fraction of lags (lag 0 of ``auto`` excluded) outside the band, per column.

        Returns
        -------
        auto, cross : pandas.Series
            The shares (0..1) for each residual and each (residual, input) pair.
        """
        auto = (self.auto.iloc[1:].abs() > self.band).mean()
        cross = (self.cross.abs() > self.band).mean()
        return auto, cross


def residual_correlations(residuals: pd.DataFrame | ArrayLike, u: pd.DataFrame | ArrayLike,
                          max_lag: int = 20) -> ResidualCorrelations:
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
        The correlations (dimensionless) and their band.
    """
    e = as_frame(residuals, "residuals")
    v = as_frame(u, "u")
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
    signal = lazy.scipy_signal()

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


def ljung_box(residuals: pd.DataFrame | ArrayLike, lags: int = 20,
              fitted: int = 0) -> pd.DataFrame:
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
    e = as_frame(residuals, "residuals")
    lags = check_count(lags, "lags", 1)
    fitted = check_count(fitted, "fitted", 0)
    if fitted >= lags:
        raise ValueError(f"fitted ({fitted}) must be smaller than lags ({lags}).")
    chi2 = lazy.scipy_stats().chi2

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


def normalised_autocorrelation(x: ArrayLike, max_lag: int) -> np.ndarray:
    """Biased autocorrelation of a zero-mean signal at lags 0..max_lag, 1 at lag 0 (FFT).

    Parameters
    ----------
    x : array_like, shape (N,)
        The signal, mean already removed (any units).
    max_lag : int
        Largest lag [samples].

    Returns
    -------
    numpy.ndarray, shape (max_lag + 1,)
        ``r[k] / r[0]`` (dimensionless).

    Raises
    ------
    ValueError
        A constant (all-zero) signal, whose autocorrelation is undefined.
    """
    signal = lazy.scipy_signal()

    x = np.asarray(x, dtype=float)
    full = signal.correlate(x, x, mode="full", method="fft")
    middle = len(x) - 1
    r = full[middle:middle + max_lag + 1]
    if r[0] <= 0:
        raise ValueError("the signal is constant (zero after removing the mean); its "
                         "autocorrelation is undefined.")
    return r / r[0]


def validation_residuals(model: RobotModel, data: pd.DataFrame,
                         whiten: bool = False) -> pd.DataFrame:
    """One-step-ahead errors of a model on a record (its equation errors there).

    Parameters
    ----------
    model : RobotModel
        The fitted model.
    data : pandas.DataFrame
        The data schema, sampled at ``model.dt``.
    whiten : bool
        Filter each line's error by the inverse of its fitted moving-average
        noise model, ``1 / (1 + c1 q^-1 + ... + cq q^-q)`` (``model.noise``,
        from :func:`paperlib.identify.fit_els`): the result estimates the white
        innovations that the ELS noise model claims to leave.

    Returns
    -------
    pandas.DataFrame
        Columns ``x, y, theta`` on the index of ``data`` [px, px, rad]; NaN
        where the one-step prediction needs more history.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    if whiten and model.noise is None:
        raise ValueError("whiten=True needs a model with a noise model (fit_els); "
                         "use whiten=False for an LS model.")
    predicted = model.predict(data, 1)
    errors = data[list(OUTPUTS)].astype(float) - predicted[list(OUTPUTS)]
    if whiten:
        signal = lazy.scipy_signal()

        ok = errors.notna().all(axis=1).to_numpy()
        for line in OUTPUTS:
            c = model.noise[line].to_numpy(dtype=float)
            values = errors[line].to_numpy().copy()
            values[ok] = signal.lfilter([1.0], np.r_[1.0, c], values[ok])
            errors[line] = values
    return errors


def whiteness_summary(corr: ResidualCorrelations) -> pd.DataFrame:
    """The residual tests of :func:`paperlib.identify.residual_correlations` in three numbers.

    Parameters
    ----------
    corr : paperlib.identify.ResidualCorrelations
        The output of :func:`residual_correlations`.

    Returns
    -------
    pandas.DataFrame
        Index the residuals; columns ``auto_lag1`` (autocorrelation at lag 1),
        ``auto_outside`` (share of lags 1..max outside the 95 % band) and
        ``cross_outside`` (share of the cross-correlations with every input at
        lags 1..max, the input leading, outside the band). A white residual
        independent of the inputs has about 0.05 in both shares. Negative
        lags are left out: with closed-loop data the input reacts to past
        residuals there, whatever the model.
    """
    auto = corr.auto.iloc[1:]
    cross = corr.cross.loc[1:]
    out = pd.DataFrame({"auto_lag1": corr.auto.iloc[1],
                        "auto_outside": (auto.abs() > corr.band).mean()})
    share = (cross.abs() > corr.band).mean()
    out["cross_outside"] = share.groupby(level=0).mean()
    out.index.name = "residual"
    return out


def whiteness_table(models: Mapping[str, RobotModel], validation: pd.DataFrame,
                    lags: int = 20, estimation: pd.DataFrame | None = None) -> pd.DataFrame:
    """Ljung-Box whiteness tests of several models, on the estimation and an unseen record.

    For each model: its residuals on the estimation record (for ELS and
    PEM the innovations left by their noise model ``C``; the degrees of
    freedom lose the ``q`` noise parameters), its raw one-step errors on
    ``validation``, and, for a model with a noise model, those errors
    filtered by ``1 / C(q)`` (:func:`validation_residuals`).

    Without ``estimation`` the estimation row is ``model.residuals``: for ELS
    that is the residual of its last regression, whose noise regressors are the
    previous iteration's residuals, not the model's own prediction errors. Give
    the estimation record to test every model on its own one-step errors there,
    filtered by its final ``1 / C(q)`` (``validation_residuals(model,
    estimation, whiten=True)``; for PEM, LS and IV the same as ``model.residuals``).

    Parameters
    ----------
    models : mapping of str to RobotModel
        The models to compare, by name.
    validation : pandas.DataFrame
        A record the fits never saw (data schema).
    lags : int
        Lags of the test [samples].
    estimation : pandas.DataFrame, optional
        The record the models were fitted on (data schema); see above.

    Returns
    -------
    pandas.DataFrame
        Index ``(record, model)`` with records ``estimation``, ``validation
        raw`` and ``validation 1/C``; columns ``(quantity, line)`` with
        quantities ``r1`` (lag-1 autocorrelation), ``Q`` (the statistic),
        ``dof`` and ``p`` (p-value; below 0.05: not white).
    """
    if not models:
        raise ValueError("models is empty; give at least one name -> RobotModel.")
    sets = []
    for name, model in models.items():
        q = 0 if model.noise is None else len(model.noise)
        own = (model.residuals if estimation is None else
               validation_residuals(model, estimation, whiten=model.noise is not None))
        sets.append(("estimation", name, own, q))
        sets.append(("validation raw", name, validation_residuals(model, validation), 0))
        if model.noise is not None:
            sets.append(("validation 1/C", name,
                         validation_residuals(model, validation, whiten=True), 0))
    rows = {}
    for record, name, residuals, q in sets:
        test = ljung_box(residuals[list(OUTPUTS)], lags=lags, fitted=q)
        row = {}
        for c in OUTPUTS:
            e = residuals[c].to_numpy(dtype=float)
            e = e[np.isfinite(e)]
            row[("r1", c)] = normalised_autocorrelation(e - e.mean(), 1)[1]
            row[("Q", c)] = test.loc[c, "statistic"]
            row[("dof", c)] = test.loc[c, "dof"]
            row[("p", c)] = test.loc[c, "p_value"]
        rows[(record, name)] = row
    order = {"estimation": 0, "validation raw": 1, "validation 1/C": 2}
    keys = sorted(rows, key=lambda key: order[key[0]])        # stable: models keep their order
    table = pd.DataFrame.from_dict({key: rows[key] for key in keys}, orient="index")
    table.index.names = ["record", "model"]
    table.columns = pd.MultiIndex.from_tuples(table.columns, names=["quantity", "line"])
    return table
