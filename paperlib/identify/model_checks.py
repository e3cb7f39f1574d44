"""Checks of fitted models against a record: one-step residuals, their whiteness in
three numbers, the k-step-ahead prediction error against the horizon, and the tables that
compare several models (validation scores, Ljung-Box whiteness on estimation and unseen data)."""

import numpy as np
import pandas as pd

from ..datasets.schema import check_whole_numbers
from ..model import OUTPUTS, RobotModel
from .validation import fit_metrics, ljung_box, normalised_autocorrelation, validate

__all__ = ["prediction_error_vs_horizon", "validation_residuals", "validation_scores",
           "whiteness_summary", "whiteness_table"]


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
        from scipy import signal  # on first use: importing scipy.signal costs seconds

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


def validation_scores(models, data, horizon=10):
    """One-step, k-step and free-run fit of several models on one record.

    Parameters
    ----------
    models : mapping of str to RobotModel
    data : pandas.DataFrame
        A record the fits never saw (data schema).
    horizon : int
        Steps of the k-step prediction [samples].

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


def whiteness_table(models, validation, lags=20):
    """Ljung-Box whiteness tests of several models, on the estimation and an unseen record.

    For each model: its own residuals on the estimation record (for ELS and
    PEM the innovations left by their noise model ``C``; the degrees of
    freedom lose the ``q`` noise parameters), its raw one-step errors on
    ``validation``, and, for a model with a noise model, those errors
    filtered by ``1 / C(q)`` (:func:`validation_residuals`).

    Parameters
    ----------
    models : mapping of str to RobotModel
    validation : pandas.DataFrame
    lags : int
        Lags of the test.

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
