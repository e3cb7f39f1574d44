"""Regressor matrices of the eq. (4) lines (one single-output ARX builder)."""

import numpy as np

from ..datasets.schema import check_delay, validate_data
from ..model import OUTPUTS
from .common import NA

__all__ = ["arx_regressors", "line_regressors"]


def arx_regressors(y, inputs, delay, factor=None, na=NA):
    """Regressor matrix of one single-output ARX line (eq. 4 when ``na = 2``).

    Row ``k`` (for ``k = max(na, delay) .. N-1``) holds::

        y[k-1], ..., y[k-na], u1[k-d] f[k], u2[k-d] f[k], ...

    and the target is ``y[k]``.

    Parameters
    ----------
    y : array_like, shape (N,)
        The output of the line.
    inputs : array_like, shape (N, m) or sequence of m arrays of length N
        The inputs [command units].
    delay : int
        Input delay ``d`` [samples], ``1 <= d < N``.
    factor : array_like, shape (N,), optional
        ``factor[k]`` multiplies the inputs of the equation for sample ``k``
        (``cos(theta[k-1])`` for the x line, ``sin(theta[k-1])`` for y);
        default 1 (a linear ARX line, theta).
    na : int
        Number of lagged outputs, at least 1.

    Returns
    -------
    phi : numpy.ndarray, shape (N - max(na, d), na + m)
        The regressors, Fortran-ordered (columns contiguous).
    target : numpy.ndarray, shape (N - max(na, d),)
        ``y[k]`` for the same rows.
    rows : numpy.ndarray of int
        The sample index ``k`` of each row.
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"y must be 1-D (one output line), got shape {y.shape}.")
    n = len(y)
    u = np.asarray(inputs, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    elif u.ndim == 2 and u.shape[0] != n and u.shape[1] == n:
        u = u.T                             # a sequence of input arrays
    if u.ndim != 2 or u.shape[0] != n:
        raise ValueError(f"inputs must have one row per sample of y ({n}), got shape {u.shape}; "
                         "pass an (N, m) array or a list of m arrays of length N.")
    if int(na) != na or na < 1:
        raise ValueError(f"na must be a whole number of lagged outputs >= 1, got {na!r}.")
    na = int(na)
    delay = check_delay(delay, n)
    first = max(na, delay)
    if first >= n:
        raise ValueError(f"{n} samples leave no row after the first {first}; use more data.")
    if factor is None:
        f = 1.0
    else:
        f = np.asarray(factor, dtype=float)
        if f.shape != (n,):
            raise ValueError(f"factor must have shape ({n},), got {f.shape}.")
        f = f[first:]
    m = u.shape[1]
    phi = np.empty((n - first, na + m), order="F")
    for j in range(1, na + 1):
        phi[:, j - 1] = y[first - j:n - j]
    for i in range(m):
        np.multiply(u[first - delay:n - delay, i], f, out=phi[:, na + i])
    return phi, y[first:].copy(), np.arange(first, n)


def line_regressors(data, line, delay=8):
    """Regressors of one line of eq. (4) from a dataset (see :func:`arx_regressors`).

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    line : {"x", "y", "theta"}
        Which equation.
    delay : int
        Input delay ``d`` [samples].

    Returns
    -------
    phi, target, rows
        Columns ``line[k-1], line[k-2], u1[k-d] f[k], u2[k-d] f[k]`` with
        ``f = cos(theta[k-1])``, ``sin(theta[k-1])`` or 1.
    """
    if line not in OUTPUTS:
        raise ValueError(f"line must be one of {list(OUTPUTS)}, got {line!r}.")
    clean = validate_data(data, min_samples=1)
    delay = check_delay(delay, len(clean))
    return _line_regressors(clean, line, delay)


def _line_regressors(clean, line, delay):
    theta = clean["theta"].to_numpy()
    factor = None
    if line != "theta":
        function = np.cos if line == "x" else np.sin
        factor = np.empty(len(theta))
        factor[0] = np.nan                   # never used: rows start at k >= 2
        function(theta[:-1], out=factor[1:])
    inputs = clean[["u1", "u2"]].to_numpy()
    return arx_regressors(clean[line].to_numpy(), inputs, delay, factor=factor, na=NA)

