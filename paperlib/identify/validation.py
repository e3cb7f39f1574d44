"""Judging a fitted model by its predictions on a record: fit metrics, one-step and free-run
fit, the k-step prediction error against the horizon, and the scores of several models.

The residual tests (whiteness, Ljung-Box, residual-input correlations) are in
:mod:`paperlib.identify.residuals`.
"""

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..datasets.schema import check_whole_numbers, validate_data
from ..model import OUTPUTS, RobotModel
from .common import as_frame

__all__ = ["fit_metrics", "prediction_error_vs_horizon", "validate", "validation_scores"]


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
