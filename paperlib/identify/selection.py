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

from collections.abc import Callable, Iterable
from functools import partial

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..datasets.schema import check_delay, validate_data
from ..model import COEFFICIENT_NAMES, OUTPUTS, RobotModel
from .common import NA, check_count
from .iv import fit_iv
from .least_squares import fit_els, fit_ls
from .pem import fit_pem
from .regressors import input_factors, line_regressors

__all__ = ["ESTIMATORS", "arx_line_predict", "delay_scan", "fit_arx_line",
           "information_criteria",
           "noise_parameters", "structure_scan"]

#: The estimators of eq. (4) by name, the one table the scans and the studies use
#: (``"oe"``: PEM with the output-error model).
ESTIMATORS: dict[str, Callable[..., RobotModel]] = {
    "ls": fit_ls, "els": fit_els, "iv": fit_iv, "pem": fit_pem,
    "oe": partial(fit_pem, noise="oe")}


def noise_parameters(model: RobotModel) -> int:
    """Noise-model coefficients a fit adds to each line (``c1..cq``; 0 for LS, IV, OE).

    Parameters
    ----------
    model : RobotModel
        A fitted model.

    Returns
    -------
    int
        The number of rows of ``model.noise`` (0 when the fit has no noise model).
    """
    return 0 if model.noise is None else int(len(model.noise))


def information_criteria(residual: ArrayLike, n_params: int) -> dict[str, float]:
    """AIC, BIC and FPE of one residual series (NaN rows dropped).

    Parameters
    ----------
    residual : array_like
        Residuals of one line on the rows compared (px or rad).
    n_params : int
        Estimated parameters of the line.

    Returns
    -------
    dict
        ``aic``, ``bic`` (dimensionless), ``fpe`` (units of the residual
        squared), ``n`` (rows) and ``sigma`` (units of the residual).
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


def _summed(per_line: list[dict[str, float]]) -> dict[str, float]:
    """Model criteria from per-line ones: AIC, BIC summed, FPE as the sum of ln FPE."""
    return {"aic": sum(c["aic"] for c in per_line), "bic": sum(c["bic"] for c in per_line),
            "fpe": sum(np.log(c["fpe"]) for c in per_line)}


def _kstep_rmse(model: RobotModel, validation: pd.DataFrame, horizon: int) -> dict[str, float]:
    pred = model.predict(validation, horizon)
    out = {}
    for c in OUTPUTS:
        err = (validation[c] - pred[c]).to_numpy()
        out[f"val_rmse_{c}"] = float(np.sqrt(np.nanmean(err ** 2)))
    return out


def delay_scan(data: pd.DataFrame, delays: Iterable[int], method: str = "ls",
               validation: pd.DataFrame | None = None,
               horizon: int = paper.PREDICTION_HORIZON) -> pd.DataFrame:
    """Fit eq. (4) for each candidate delay and compare them by AIC, BIC, FPE and validation.

    Parameters
    ----------
    data : pandas.DataFrame
        The estimation record (data schema).
    delays : iterable of int
        Candidate delays ``d`` [samples], each >= 1.
    method : {"ls", "els", "iv", "pem", "oe"}
        The estimator (:data:`ESTIMATORS`).
    validation : pandas.DataFrame, optional
        A record the fit never saw; adds the ``horizon``-step prediction RMSE
        per line on it.
    horizon : int
        Steps ahead of the validation prediction [samples] (the paper: 10).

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
    fit = ESTIMATORS[method]
    first = max(NA, max(delays))              # rows every candidate has residuals for
    rows = []
    for d in delays:
        model = fit(clean, delay=d)
        n_params = len(COEFFICIENT_NAMES) + noise_parameters(model)
        per_line = [information_criteria(model.residuals[c].to_numpy()[first:], n_params)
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
def _arx_names(na: int, nb: int) -> list[str]:
    """Coefficient names of an ARX line: ``a1..a_na``, then ``b1, b2`` or ``b1_0, b2_0, ...``."""
    names = [f"a{i}" for i in range(1, na + 1)]
    for j in range(nb):
        names += [f"b{i}_{j}" if nb > 1 else f"b{i}" for i in (1, 2)]
    return names


def fit_arx_line(data: pd.DataFrame, line: str, na: int = NA, nb: int = 1,
                 delay: int = paper.DELAY) -> tuple[pd.Series, np.ndarray]:
    """Least squares of one ARX line with ``na`` output lags and ``nb`` lags of each input.

    ``line_k = a1 line_{k-1} + ... + a_na line_{k-na} + sum_{j<nb} (b1_j u1_{k-d-j} +
    b2_j u2_{k-d-j}) f_k`` with ``f`` as in eq. (4) (``cos(theta_{k-1})``,
    ``sin(theta_{k-1})`` or 1). ``na=2, nb=1`` is the line of eq. (4).

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema.
    line : {"x", "y", "theta"}
        The line.
    na, nb : int
        Output lags (>= 1) and lags of each input (>= 1).
    delay : int
        Input delay ``d`` [samples] (the paper: 8).

    Returns
    -------
    coefficients : pandas.Series
        ``a1..a_na``, then ``b1, b2`` (or ``b1_0, b2_0, b1_1, ...`` when ``nb > 1``).
    residuals : numpy.ndarray, shape (N,)
        Equation errors (px or rad), NaN where the regressors are not available.
    """
    if line not in OUTPUTS:
        raise ValueError(f"line must be one of {list(OUTPUTS)}, got {line!r}.")
    na, nb = check_count(na, "na", 1), check_count(nb, "nb", 1)
    clean = validate_data(data)
    delay = check_delay(delay, len(clean))
    phi, target, k = line_regressors(clean, line, delay, na=na, nb=nb, validated=True)
    phi = np.ascontiguousarray(phi)               # row-major: the sums below run as they did
    names = _arx_names(na, nb)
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


def arx_line_predict(coefficients: ArrayLike, data: pd.DataFrame, line: str, na: int, nb: int,
                     delay: int, horizon: int) -> np.ndarray:
    """``horizon``-step prediction of one ARX line of :func:`fit_arx_line`, over a record.

    The outputs are predicted recursively from the measurements up to
    ``n - horizon``; the heading inside ``f`` (x and y lines) is the measured one.

    Parameters
    ----------
    coefficients : array_like
        ``a1..a_na``, then the input coefficients, as :func:`fit_arx_line` returns them.
    data : pandas.DataFrame
        The record (data schema).
    line : {"x", "y", "theta"}
        The line.
    na, nb : int
        Output lags and lags of each input of the fitted structure.
    delay : int
        Input delay ``d`` [samples].
    horizon : int
        Steps ahead [samples], >= 1.

    Returns
    -------
    numpy.ndarray, shape (N,)
        The prediction of sample ``n`` (px or rad; NaN where there is not enough history).
    """
    clean = validate_data(data)
    horizon = check_count(horizon, "horizon", 1)
    y = clean[line].to_numpy()
    n = len(y)
    f = input_factors(clean, line)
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


def structure_scan(data: pd.DataFrame, orders: Iterable[int] = (1, 2, 3),
                   input_lags: Iterable[int] = (1, 2), delay: int = paper.DELAY,
                   validation: pd.DataFrame | None = None,
                   horizon: int = paper.PREDICTION_HORIZON) -> pd.DataFrame:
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
        Input delay ``d`` [samples] (the paper: 8).
    validation : pandas.DataFrame, optional
        Adds the ``horizon``-step prediction RMSE on this record (``val_rmse``,
        px or rad).
    horizon : int
        Steps ahead of the validation prediction [samples] (the paper: 10).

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

