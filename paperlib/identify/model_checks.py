"""Checks of a fitted model against a record: one-step residuals, their whiteness in
three numbers, and the k-step-ahead prediction error against the horizon."""

import numpy as np
import pandas as pd
from scipy import signal

from ..checks import check_whole_numbers
from ..model import OUTPUTS, RobotModel

__all__ = ["prediction_error_vs_horizon", "validation_residuals", "whiteness_summary"]


def validation_residuals(model, data, whiten=False):
    """One-step-ahead errors of a model on a record (its equation errors there).

    Parameters
    ----------
    model : RobotModel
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
        Columns ``x, y, theta`` on the index of ``data``; NaN where the
        one-step prediction needs more history.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    if whiten and model.noise is None:
        raise ValueError("whiten=True needs a model with a noise model (fit_els); "
                         "use whiten=False for an LS model.")
    predicted = model.predict(data, 1)
    errors = data[list(OUTPUTS)].astype(float) - predicted[list(OUTPUTS)]
    if whiten:
        ok = errors.notna().all(axis=1).to_numpy()
        for line in OUTPUTS:
            c = model.noise[line].to_numpy(dtype=float)
            values = errors[line].to_numpy().copy()
            values[ok] = signal.lfilter([1.0], np.r_[1.0, c], values[ok])
            errors[line] = values
    return errors


def whiteness_summary(corr):
    """The residual tests of :func:`paperlib.identify.residual_correlations` in three numbers.

    Parameters
    ----------
    corr : paperlib.identify.ResidualCorrelations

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



def prediction_error_vs_horizon(model, data, horizons):
    """Root-mean-square error of the k-step-ahead prediction against the horizon.

    Each horizon ``h`` is predicted by :meth:`paperlib.model.RobotModel.predict`
    (the recursion of section 5) and compared with the measurement. All
    horizons are scored on the *same* samples, those for which the longest
    horizon has its full history, so the rows of the table are comparable.

    Parameters
    ----------
    model : paperlib.model.RobotModel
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

