"""Shared pieces of the estimators: constants, input checks, data preparation, filters.

Everything here is public so that the estimator modules (``least_squares``,
``iv``, ``pem``, ``selection``) and the validation modules share one
implementation; none of it is part of the :mod:`paperlib.identify` face
except :data:`NA` and :data:`INPUT_FACTOR`.
"""


import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..datasets.schema import DataError, check_delay, sampling_time, validate_data

#: Lagged outputs in every line of eq. (4).
NA = 2
#: How the inputs of each line are multiplied (eq. 4).
INPUT_FACTOR = {"x": "cos(theta[k-1])", "y": "sin(theta[k-1])", "theta": "1"}
#: The advice appended to every "the inputs do not excite the model" error.
EXCITE = ("excite both inputs independently, e.g. with paperlib.signals.prbs(n, amplitude, "
          "seed=...) using a different seed for u1 and u2")

__all__ = ["EXCITE", "INPUT_FACTOR", "NA", "as_frame", "check_count", "column_names",
           "prepare_fit"]


def check_count(value: float, name: str, minimum: int) -> int:
    """A count checked to be a whole number of at least ``minimum``.

    Parameters
    ----------
    value : int or float
        The count (e.g. iterations, lags [samples], a model order).
    name : str
        Its name in the error message.
    minimum : int
        Smallest accepted value.

    Returns
    -------
    int
        ``value`` as an int.

    Raises
    ------
    ValueError
        ``value`` is a bool, not a whole number, or smaller than ``minimum``.
    """
    if isinstance(value, bool) or int(value) != value or value < minimum:
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}.")
    return int(value)


def column_names(line: str, na: int = NA, q: int = 0) -> list[str]:
    """Names of the regressors of one line: lagged outputs, inputs, lagged residuals.

    Parameters
    ----------
    line : {"x", "y", "theta"}
        The line of eq. (4).
    na : int
        Lagged outputs.
    q : int
        Lagged residuals (the moving-average noise terms of ELS).

    Returns
    -------
    list of str
        E.g. ``["x[k-1]", "x[k-2]", "u1[k-d]*cos(theta[k-1])", ..., "e[k-1]"]``.
    """
    f = INPUT_FACTOR[line]
    inputs = [f"u{i}[k-d]" + ("" if f == "1" else f"*{f}") for i in (1, 2)]
    return [f"{line}[k-{j}]" for j in range(1, na + 1)] + inputs + \
        [f"e[k-{j}]" for j in range(1, q + 1)]


def prepare_fit(data: pd.DataFrame, delay: int,
                n_params: int) -> tuple[pd.DataFrame, int, float]:
    """Validate a record for an estimator of eq. (4) with ``n_params`` parameters per line.

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    delay : int
        Input delay ``d`` [samples].
    n_params : int
        Parameters estimated per line.

    Returns
    -------
    clean : pandas.DataFrame
        ``data`` validated (float columns).
    delay : int
        The checked delay [samples].
    dt : float
        The sampling time of the record [s].

    Raises
    ------
    DataError
        Bad data, or fewer samples than ``max(NA, delay) + n_params + 1``.
    ValueError
        A delay that is not a whole number in ``1 .. N-1``.
    """
    clean = validate_data(data, min_samples=1)
    delay = check_delay(delay, len(clean))
    needed = max(NA, delay) + n_params + 1
    if len(clean) < needed:
        raise DataError(
            f"data has {len(clean)} samples, fewer than the {needed} the model needs "
            f"(max(2, delay={delay}) samples of history plus {n_params} parameters plus one "
            "for the noise variance); record a longer experiment.")
    return clean, delay, sampling_time(clean)


def as_frame(values: pd.DataFrame | ArrayLike, name: str) -> pd.DataFrame:
    """``values`` as a DataFrame: a DataFrame unchanged, an array as integer-named columns.

    Parameters
    ----------
    values : pandas.DataFrame or array_like, shape (N,) or (N, c)
        Residuals, inputs or outputs (any units).
    name : str
        Its name in the error message.

    Returns
    -------
    pandas.DataFrame
        Shape (N, c) (one column for a 1-D array).
    """
    if isinstance(values, pd.DataFrame):
        return values
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 1-D or 2-D, got shape {arr.shape}.")
    return pd.DataFrame(arr)
