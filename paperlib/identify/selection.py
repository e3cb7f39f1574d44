"""Choosing the structure: the delay, the order and the input lags, by criteria and validation.

Information criteria of one line fitted on ``N`` rows with ``p`` estimated
parameters and residual variance ``s^2 = RSS / N`` (Ljung, *System
Identification*, 2nd ed., section 16.4)::

    AIC = N ln s^2 + 2 p
    BIC = N ln s^2 + p ln N
    FPE = s^2 (N + p) / (N - p)

The three lines of eq. (4) are fitted separately, so a model's AIC and BIC
are the sums over the lines; its FPE is reported as the sum of
``ln FPE`` over the lines (so that lines in px and in rad weigh alike).
The residuals of every candidate are compared on the same rows (those that
every candidate can predict), so the criteria are comparable.

:func:`delay_scan` compares delays with the structure of eq. (4);
:func:`structure_scan` compares other ARX structures line by line with
:func:`fit_arx_line` (its own least squares, since eq. (4) is fixed at
two output lags and one input lag).
"""

import numpy as np
import pandas as pd

from ..datasets.schema import check_delay, validate_data
from ..model import OUTPUTS, _input_factor
from .common import check_count
from .iv import fit_iv
from .least_squares import fit_els, fit_ls
from .pem import fit_pem

__all__ = ["ESTIMATORS", "arx_line_predict", "delay_scan", "fit_arx_line", "information_criteria",
           "structure_scan"]

#: Estimators :func:`delay_scan` can use, with the noise parameters each adds per line.
ESTIMATORS = {"ls": (fit_ls, 0), "els": (fit_els, 2), "iv": (fit_iv, 0), "pem": (fit_pem, 2)}


def information_criteria(residual, n_params):
    """AIC, BIC and FPE of one residual series (NaN rows dropped).

    Parameters
    ----------
    residual : array_like
        Residuals of one line on the rows compared.
    n_params : int
        Estimated parameters of the line.

    Returns
    -------
    dict
        ``aic``, ``bic``, ``fpe`` (units of the residual squared), ``n``, ``sigma``.
    """
    e = np.asarray(residual, dtype=float)
    e = e[np.isfinite(e)]
    n = len(e)
    if n <= n_params:
        raise ValueError(f"{n} residuals cannot judge {n_params} parameters; use more data.")
    s2 = float(e @ e) / n
    if s2 <= 0:
        raise ValueError("the residuals are all zero (noiseless data): information criteria "
                         "are undefined; every exact structure fits perfectly.")
    return {"aic": n * np.log(s2) + 2 * n_params, "bic": n * np.log(s2) + n_params * np.log(n),
            "fpe": s2 * (n + n_params) / (n - n_params), "n": n, "sigma": float(np.sqrt(s2))}


def _summed(per_line):
    """Model criteria from per-line ones: AIC, BIC summed, FPE as the sum of ln FPE."""
    return {"aic": sum(c["aic"] for c in per_line), "bic": sum(c["bic"] for c in per_line),
            "fpe": sum(np.log(c["fpe"]) for c in per_line)}


def _kstep_rmse(model, validation, horizon):
    pred = model.predict(validation, horizon)
    out = {}
    for c in OUTPUTS:
        err = (validation[c] - pred[c]).to_numpy()
        out[f"val_rmse_{c}"] = float(np.sqrt(np.nanmean(err ** 2)))
    return out


def delay_scan(data, delays, method="ls", validation=None, horizon=10):
    """Fit eq. (4) for each candidate delay and compare them by AIC, BIC, FPE and validation.

    Parameters
    ----------
    data : pandas.DataFrame
        The estimation record (data schema).
    delays : iterable of int
        Candidate delays ``d`` [samples], each >= 1.
    method : {"ls", "els", "iv", "pem"}
        The estimator (:data:`ESTIMATORS`).
    validation : pandas.DataFrame, optional
        A record the fit never saw; adds the ``horizon``-step prediction RMSE
        per line on it.
    horizon : int
        Steps ahead of the validation prediction.

    Returns
    -------
    pandas.DataFrame
        Index ``delay``; columns ``aic``, ``bic``, ``fpe`` (summed over the
        three lines, see the module docstring), ``bic_x``, ``bic_y``,
        ``bic_theta`` and, with ``validation``, ``val_rmse_x``,
        ``val_rmse_y`` [px], ``val_rmse_theta`` [rad]. The delay with the
        smallest ``bic`` is the suggested one (``attrs["suggested"]``).
    """
    if method not in ESTIMATORS:
        raise ValueError(f"method must be one of {list(ESTIMATORS)}, got {method!r}.")
    clean = validate_data(data)
    delays = [check_count(d, "every delay", 1) for d in delays]
    if not delays:
        raise ValueError("delays is empty; give at least one candidate delay [samples].")
    for d in delays:
        check_delay(d, len(clean))
    horizon = check_count(horizon, "horizon", 1)
    fit, q = ESTIMATORS[method]
    first = max(2, max(delays))               # rows every candidate has residuals for
    rows = []
    for d in delays:
        model = fit(clean, delay=d)
        per_line = [information_criteria(model.residuals[c].to_numpy()[first:], 4 + q)
                    for c in OUTPUTS]
        row = {"delay": d, **_summed(per_line),
               **{f"bic_{c}": crit["bic"] for c, crit in zip(OUTPUTS, per_line, strict=True)}}
        if validation is not None:
            row.update(_kstep_rmse(model, validation, horizon))
        rows.append(row)
    table = pd.DataFrame(rows).set_index("delay")
    table.attrs["suggested"] = int(table["bic"].idxmin())
    table.attrs["method"] = method
    return table


# ------------------------------------------------------------------ general ARX lines
def _factor(clean, line):
    """``f_k`` of eq. (4) on every sample: ``cos(theta_{k-1})``, ``sin(theta_{k-1})`` or 1."""
    f = np.ones(len(clean))
    if line != "theta":
        f[1:] = _input_factor(line, clean["theta"].to_numpy()[:-1])
    return f


def _arx_columns(clean, line, na, nb, delay):
    """Regressors of ``y_k = sum a_i y_{k-i} + sum_j (b1j u1_{k-d-j} + b2j u2_{k-d-j}) f_k``."""
    y = clean[line].to_numpy()
    n = len(y)
    f = _factor(clean, line)
    first = max(na, delay + nb - 1)
    k = np.arange(first, n)
    cols = [y[k - i] for i in range(1, na + 1)]
    names = [f"a{i}" for i in range(1, na + 1)]
    for j in range(nb):
        for u in ("u1", "u2"):
            cols.append(clean[u].to_numpy()[k - delay - j] * f[k])
            names.append(f"b{u[1]}_{j}" if nb > 1 else f"b{u[1]}")
    return np.column_stack(cols), y[k], k, names


def fit_arx_line(data, line, na=2, nb=1, delay=8):
    """Least squares of one ARX line with ``na`` output lags and ``nb`` lags of each input.

    ``line_k = a1 line_{k-1} + ... + a_na line_{k-na} + sum_{j<nb} (b1_j u1_{k-d-j} +
    b2_j u2_{k-d-j}) f_k`` with ``f`` as in eq. (4) (``cos(theta_{k-1})``,
    ``sin(theta_{k-1})`` or 1). ``na=2, nb=1`` is the line of eq. (4).

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema.
    line : {"x", "y", "theta"}
    na, nb : int
        Output lags (>= 1) and lags of each input (>= 1).
    delay : int
        Input delay ``d`` [samples].

    Returns
    -------
    coefficients : pandas.Series
        ``a1..a_na``, then ``b1, b2`` (or ``b1_0, b2_0, b1_1, ...`` when ``nb > 1``).
    residuals : numpy.ndarray, shape (N,)
        Equation errors, NaN where the regressors are not available.
    """
    if line not in OUTPUTS:
        raise ValueError(f"line must be one of {list(OUTPUTS)}, got {line!r}.")
    na, nb = check_count(na, "na", 1), check_count(nb, "nb", 1)
    clean = validate_data(data)
    delay = check_delay(delay, len(clean))
    phi, target, k, names = _arx_columns(clean, line, na, nb, delay)
    if len(target) <= phi.shape[1] + 1:
        raise ValueError(f"{len(target)} rows cannot fit {phi.shape[1]} parameters; use more data.")
    scale = np.linalg.norm(phi, axis=0)
    if np.any(scale == 0):
        raise ValueError(f"a regressor of the {line} line is identically zero: the inputs do "
                         "not excite the model; excite both inputs independently (e.g. PRBS).")
    sol, _, rank, _ = np.linalg.lstsq(phi / scale, target, rcond=None)
    if rank < phi.shape[1]:
        raise ValueError(f"the regressors of the {line} line are rank-deficient (rank {rank} of "
                         f"{phi.shape[1]}): excite both inputs independently (e.g. PRBS).")
    beta = sol / scale
    residuals = np.full(len(clean), np.nan)
    residuals[k] = target - phi @ beta
    return pd.Series(beta, index=names, name=line), residuals


def arx_line_predict(coefficients, data, line, na, nb, delay, horizon):
    """``horizon``-step prediction of one ARX line of :func:`fit_arx_line`, over a record.

    The outputs are predicted recursively from the measurements up to
    ``n - horizon``; the heading inside ``f`` (x and y lines) is the measured one.

    Returns
    -------
    numpy.ndarray, shape (N,)
        The prediction of sample ``n`` (NaN where there is not enough history).
    """
    clean = validate_data(data)
    horizon = check_count(horizon, "horizon", 1)
    y = clean[line].to_numpy()
    n = len(y)
    f = _factor(clean, line)
    beta = np.asarray(coefficients, dtype=float)
    a, b = beta[:na], beta[na:].reshape(nb, 2)
    u = clean[["u1", "u2"]].to_numpy()
    first = max(na, delay + nb - 1) + horizon
    rows = np.arange(first, n)
    origin = rows - horizon
    # history[:, i] is the output i samples before the one being predicted
    history = np.column_stack([y[origin - i] for i in range(na)])
    for j in range(1, horizon + 1):
        m = origin + j
        new = history @ a
        for lag in range(nb):
            new = new + (u[m - delay - lag] @ b[lag]) * f[m]
        history = np.column_stack([new, history[:, :-1]]) if na > 1 else new[:, None]
    out = np.full(n, np.nan)
    out[rows] = history[:, 0]
    return out


def structure_scan(data, orders=(1, 2, 3), input_lags=(1, 2), delay=8, validation=None,
                   horizon=10):
    """Compare ARX structures line by line: output order ``na`` and input lags ``nb``.

    Parameters
    ----------
    data : pandas.DataFrame
        The estimation record.
    orders : iterable of int
        Candidate ``na``.
    input_lags : iterable of int
        Candidate ``nb`` (1 is eq. (4); 2 adds ``u_{k-d-1}``).
    delay : int
        Input delay ``d`` [samples].
    validation : pandas.DataFrame, optional
        Adds the ``horizon``-step prediction RMSE on this record (``val_rmse``).
    horizon : int

    Returns
    -------
    pandas.DataFrame
        Index ``(line, na, nb)``; columns ``n_params``, ``aic``, ``bic``,
        ``fpe`` (of the line, on common rows) and ``val_rmse``.
    """
    orders = [check_count(v, "every order", 1) for v in orders]
    input_lags = [check_count(v, "every input lag count", 1) for v in input_lags]
    if not orders or not input_lags:
        raise ValueError("orders and input_lags need at least one candidate each.")
    first = max(max(orders), delay + max(input_lags) - 1)
    rows = []
    for line in OUTPUTS:
        for na in orders:
            for nb in input_lags:
                beta, resid = fit_arx_line(data, line, na, nb, delay)
                crit = information_criteria(resid[first:], len(beta))
                row = {"line": line, "na": na, "nb": nb, "n_params": len(beta),
                       "aic": crit["aic"], "bic": crit["bic"], "fpe": crit["fpe"]}
                if validation is not None:
                    pred = arx_line_predict(beta, validation, line, na, nb, delay, horizon)
                    err = validation[line].to_numpy() - pred
                    row["val_rmse"] = float(np.sqrt(np.nanmean(err ** 2)))
                rows.append(row)
    return pd.DataFrame(rows).set_index(["line", "na", "nb"])

