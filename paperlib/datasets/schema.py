"""Validation of the data schema shared by every function of the package.

A dataset is a :class:`pandas.DataFrame` with exactly the columns
``t`` [s], ``u1``, ``u2`` [command units], ``x``, ``y`` [px] and
``theta`` [rad, unwrapped], sampled uniformly in ``t``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from collections.abc import Iterable

    from numpy.typing import ArrayLike

__all__ = ["COLUMNS", "UNIFORM_RTOL", "DataError", "check_delay", "check_positive", "check_seeds",
           "check_whole_numbers", "sampling_time", "validate_data"]

#: The columns of every dataset, in order.
COLUMNS = ("t", "u1", "u2", "x", "y", "theta")
#: Relative tolerance on the spacing of ``t`` before it counts as non-uniform.
UNIFORM_RTOL = 1e-3


class DataError(ValueError):
    """A dataset that does not follow the schema; the message says how to fix it."""


def validate_data(data: pd.DataFrame, min_samples: int = 3, name: str = "data") -> pd.DataFrame:
    """Check that ``data`` follows the schema and return it as float columns.

    Parameters
    ----------
    data : pandas.DataFrame
        Columns exactly ``t, u1, u2, x, y, theta`` (any order).
    min_samples : int
        Fewest rows accepted.
    name : str
        What to call the data in error messages.

    Returns
    -------
    pandas.DataFrame
        A copy with the columns in schema order and dtype float.

    Raises
    ------
    DataError
        Missing or unexpected columns, NaN or inf values, too few rows,
        or time stamps that are not uniformly spaced.
    """
    if not isinstance(data, pd.DataFrame):
        raise DataError(f"{name} must be a pandas DataFrame with columns {list(COLUMNS)}, "
                        f"got {type(data).__name__}.")
    missing = [c for c in COLUMNS if c not in data.columns]
    extra = [c for c in data.columns if c not in COLUMNS]
    if missing or extra:
        raise DataError(
            f"{name} has the wrong columns (missing {missing}, unexpected {extra}); "
            f"rename or drop columns so that they are exactly {list(COLUMNS)}.")
    if len(data) < min_samples:
        raise DataError(f"{name} has {len(data)} samples, fewer than the {min_samples} needed; "
                        "record a longer experiment.")
    try:
        values = data[list(COLUMNS)].to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{name} has non-numeric values ({exc}); every column must be numeric.") \
            from None
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DataError(
            f"{name} has {int(bad.sum())} NaN or infinite values (first in column "
            f"'{COLUMNS[col]}', row {row}); drop or interpolate them before use.")
    t = values[:, 0]
    if len(t) >= 2:
        steps = np.diff(t)
        dt = np.median(steps)
        if dt <= 0 or np.any(np.abs(steps - dt) > UNIFORM_RTOL * dt):
            k = int(np.argmax(np.abs(steps - dt)))
            raise DataError(
                f"{name} has non-uniform time stamps (step {steps[k]:.6g} s at row {k + 1}, "
                f"median {dt:.6g} s); resample to a constant sampling time first.")
    return pd.DataFrame(values, columns=list(COLUMNS))


def sampling_time(data: pd.DataFrame) -> float:
    """Sampling time [s] of a validated dataset (the median spacing of ``t``).

    Parameters
    ----------
    data : pandas.DataFrame
        A dataset with a uniformly spaced column ``t`` [s].

    Returns
    -------
    float
        Sampling time [s].
    """
    return float(np.median(np.diff(data["t"].to_numpy(dtype=float))))


def check_delay(delay: int, n_samples: int) -> int:
    """Check an input delay [samples] against the data length and return it as int.

    Parameters
    ----------
    delay : int
        Input delay, a whole number >= 1 [samples].
    n_samples : int
        Length of the data [samples]; the delay must be shorter.

    Returns
    -------
    int
        The delay [samples].
    """
    if int(delay) != delay or delay < 1:
        raise ValueError(f"delay must be a whole number of samples >= 1, got {delay!r}.")
    if delay >= n_samples:
        raise ValueError(f"delay of {delay} samples is not smaller than the data "
                         f"({n_samples} samples); use a shorter delay or more data.")
    return int(delay)


def check_seeds(seeds: Iterable[int]) -> list[int]:
    """``seeds`` as a non-empty list of ints, or a ValueError.

    Parameters
    ----------
    seeds : iterable of int
        Random seeds.

    Returns
    -------
    list of int
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty; give at least one integer seed, e.g. range(3).")
    return seeds


def check_positive(value: float, name: str, unit: str) -> float:
    """``value`` as a positive finite float, or a ValueError naming ``name`` and its ``unit``.

    Parameters
    ----------
    value : float
        The number to check [``unit``].
    name : str
        Its name, for the error message.
    unit : str
        Its unit, for the error message (e.g. ``"s"``).

    Returns
    -------
    float
    """
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number of {unit}, got {value!r}.")
    return float(value)


def check_whole_numbers(values: ArrayLike, name: str, minimum: int) -> np.ndarray:
    """``values`` as a 1-D int array of whole numbers >= ``minimum``, or a ValueError.

    Parameters
    ----------
    values : int or array_like
        Whole numbers (e.g. delays or orders [samples]).
    name : str
        Their name, for the error message.
    minimum : int
        Smallest value accepted.

    Returns
    -------
    numpy.ndarray
        1-D int array.
    """
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of whole numbers, "
                         f"e.g. range({minimum}, 16).")
    if not np.isfinite(array).all() or (array != np.round(array)).any() or (array < minimum).any():
        raise ValueError(f"{name} must hold whole numbers >= {minimum}, got {array.tolist()}; "
                         f"give samples as integers, e.g. range({minimum}, 16).")
    return array.astype(int)

