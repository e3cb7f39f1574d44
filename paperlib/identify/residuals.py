"""Judging a fitted model by its residuals: whiteness, independence of the inputs, Ljung-Box.

The residuals are a fit's own (``model.residuals``) or its one-step errors on
another record (:func:`validation_residuals`); the scores of predictions are
in :mod:`paperlib.identify.validation`.
"""

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import lazy
from ..model import OUTPUTS, RobotModel
from .common import as_frame, check_count

__all__ = ["ResidualCorrelations", "ljung_box", "normalised_autocorrelation",
           "residual_correlations", "validation_residuals", "whiteness_summary",
           "whiteness_table"]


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
                    lags: int = 20) -> pd.DataFrame:
    """Ljung-Box whiteness tests of several models, on the estimation and an unseen record.

    For each model: its own residuals on the estimation record (for ELS and
    PEM the innovations left by their noise model ``C``; the degrees of
    freedom lose the ``q`` noise parameters), its raw one-step errors on
    ``validation``, and, for a model with a noise model, those errors
    filtered by ``1 / C(q)`` (:func:`validation_residuals`).

    Parameters
    ----------
    models : mapping of str to RobotModel
        The models to compare, by name.
    validation : pandas.DataFrame
        A record the fits never saw (data schema).
    lags : int
        Lags of the test [samples].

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
        sets.append(("estimation", name, model.residuals, q))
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
