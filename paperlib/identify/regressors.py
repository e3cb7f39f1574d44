"""The one regressor builder of the ARX lines of eq. (4), and the velocity basis.

:func:`arx_regressors` builds the regressors of any single-output ARX line
(``na`` lagged outputs, ``nb`` lags of each input, times a factor ``f_k``);
:func:`line_regressors` applies it to a line of eq. (4) in a dataset
(``f_k`` from :func:`input_factors`). Every estimator (LS, ELS, IV, PEM) and
the structure scans build their regressors with it.

The estimators solve in the *velocity basis*: the nearly equal lagged
positions ``y[k-1], y[k-2]`` (hundreds of pixels) become ``y[k-1]`` and the
velocity ``y[k-1] - y[k-2]``, and the target ``y[k]`` becomes
``y[k] - y[k-1]`` (:func:`velocity_regressors`). The residual and the
fitted model are the same; the column-scaled regressors go from a condition
number of about 1e3-1e4 to about 2. :func:`velocity_map`,
:func:`from_velocity` and :func:`to_velocity` map the coefficients between
the two bases.
"""

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..datasets.schema import check_delay, validate_data
from ..model import OUTPUTS, input_factor
from .common import NA

__all__ = ["arx_regressors", "from_velocity", "input_factors", "line_regressors", "to_velocity",
           "velocity_map", "velocity_regressors"]


def arx_regressors(y: ArrayLike, inputs: ArrayLike, delay: int, factor: ArrayLike | None = None,
                   na: int = NA, nb: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Regressor matrix of one single-output ARX line (eq. 4 when ``na = 2, nb = 1``).

    Row ``k`` (for ``k = max(na, d + nb - 1) .. N-1``) holds::

        y[k-1], ..., y[k-na], u1[k-d] f[k], u2[k-d] f[k], ...,
        u1[k-d-1] f[k], u2[k-d-1] f[k], ..., u1[k-d-nb+1] f[k], ...

    and the target is ``y[k]``.

    Parameters
    ----------
    y : array_like, shape (N,)
        The output of the line (px or rad).
    inputs : array_like, shape (N, m) or sequence of m arrays of length N
        The inputs [command units].
    delay : int
        Input delay ``d`` [samples], ``1 <= d < N``.
    factor : array_like, shape (N,), optional
        ``factor[k]`` multiplies the inputs of the equation for sample ``k``
        (``cos(theta[k-1])`` for the x line, ``sin(theta[k-1])`` for y,
        dimensionless); default 1 (a linear ARX line, theta).
    na : int
        Number of lagged outputs, at least 1.
    nb : int
        Number of lags of each input, at least 1 (1: only ``u[k-d]``).

    Returns
    -------
    phi : numpy.ndarray, shape (N - max(na, d + nb - 1), na + nb m)
        The regressors, Fortran-ordered (columns contiguous).
    target : numpy.ndarray, shape (N - max(na, d + nb - 1),)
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
    if int(nb) != nb or nb < 1:
        raise ValueError(f"nb must be a whole number of input lags >= 1, got {nb!r}.")
    na, nb = int(na), int(nb)
    delay = check_delay(delay, n)
    first = max(na, delay + nb - 1)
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
    phi = np.empty((n - first, na + nb * m), order="F")
    for j in range(1, na + 1):
        phi[:, j - 1] = y[first - j:n - j]
    for lag in range(nb):
        start = first - delay - lag
        for i in range(m):
            np.multiply(u[start:n - delay - lag, i], f, out=phi[:, na + lag * m + i])
    return phi, y[first:].copy(), np.arange(first, n)


def input_factors(data: pd.DataFrame, line: str) -> np.ndarray:
    """The factor ``f_k`` of the inputs of one line of eq. (4) on every sample of a record.

    Parameters
    ----------
    data : pandas.DataFrame
        A validated record (data schema; ``theta`` [rad]).
    line : {"x", "y", "theta"}
        The line.

    Returns
    -------
    numpy.ndarray, shape (N,)
        ``cos(theta[k-1])`` (x), ``sin(theta[k-1])`` (y) or 1 (theta),
        dimensionless; for x and y, sample 0 (no ``theta[-1]``) is NaN.
    """
    f = np.ones(len(data))
    if line != "theta":
        f[0] = np.nan                        # never used: rows start at k >= 1
        f[1:] = input_factor(line, data["theta"].to_numpy()[:-1])
    return f


def line_regressors(data: pd.DataFrame, line: str, delay: int = paper.DELAY, na: int = NA,
                    nb: int = 1, *,
                    validated: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Regressors of one line of eq. (4) from a dataset (see :func:`arx_regressors`).

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    line : {"x", "y", "theta"}
        Which equation.
    delay : int
        Input delay ``d`` [samples] (the paper: 8).
    na : int
        Lagged outputs (eq. 4: 2).
    nb : int
        Lags of each input (eq. 4: 1).
    validated : bool
        ``data`` has already been through
        :func:`paperlib.datasets.schema.validate_data` and ``delay`` through
        ``check_delay`` (the estimators check once for the three lines).

    Returns
    -------
    phi, target, rows
        Columns ``line[k-1], ..., line[k-na], u1[k-d] f[k], u2[k-d] f[k], ...``
        with ``f = cos(theta[k-1])``, ``sin(theta[k-1])`` or 1
        (:func:`input_factors`); ``target`` [px or rad] and ``rows`` as in
        :func:`arx_regressors`.
    """
    if line not in OUTPUTS:
        raise ValueError(f"line must be one of {list(OUTPUTS)}, got {line!r}.")
    if not validated:
        data = validate_data(data, min_samples=1)
        delay = check_delay(delay, len(data))
    factor = None if line == "theta" else input_factors(data, line)
    inputs = data[["u1", "u2"]].to_numpy()
    return arx_regressors(data[line].to_numpy(), inputs, delay, factor=factor, na=na, nb=nb)


def velocity_regressors(phi: np.ndarray, target: np.ndarray | None = None, na: int = NA,
                        out: np.ndarray | None = None
                        ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """The regressors (and target) of a line in the velocity basis.

    Columns ``y[k-1], y[k-1] - y[k-2], ..., y[k-na+1] - y[k-na]``, then the
    input columns unchanged; target ``y[k] - y[k-1]``.

    Parameters
    ----------
    phi : numpy.ndarray, shape (n, p)
        Regressors from :func:`arx_regressors` (or instruments laid out alike),
        the ``na`` lagged outputs first.
    target : numpy.ndarray, shape (n,), optional
        ``y[k]`` [px or rad]; when given, its velocity form is returned too.
    na : int
        Lagged outputs in ``phi``.
    out : numpy.ndarray, shape (n, p) or (n, p + 1), optional
        Written in place (e.g. the first columns of a larger Fortran-ordered
        work array), column ``p`` receiving the target; default a new
        C-ordered array.

    Returns
    -------
    basis : numpy.ndarray, shape (n, p)
        The regressors in the velocity basis.
    target : numpy.ndarray, shape (n,)
        ``y[k] - y[k-1]``; only when ``target`` is given.
    """
    p = phi.shape[1]
    if out is None:
        basis = phi.copy()
    else:
        basis = out[:, :p]
        basis[:, 0] = phi[:, 0]
        basis[:, na:] = phi[:, na:]
    for i in range(1, na):
        np.subtract(phi[:, i - 1], phi[:, i], out=basis[:, i])
    if target is None:
        return basis
    if out is not None and out.shape[1] > p:
        velocity = out[:, p]
        np.subtract(target, phi[:, 0], out=velocity)
    else:
        velocity = target - phi[:, 0]
    return basis, velocity


def velocity_map(p: int, na: int = NA) -> np.ndarray:
    """The matrix ``M = d beta / d gamma`` from velocity-basis to original coefficients.

    The model ``y[k] - y[k-1] = gamma^T psi_k`` in the velocity basis ``psi``
    (:func:`velocity_regressors`) is ``y[k] = beta^T phi_k`` with
    ``beta = M (gamma + e_1)``; ``M`` is also the map of the covariances,
    ``cov(beta) = M cov(gamma) M^T``.

    Parameters
    ----------
    p : int
        Regressors per line (``na`` outputs plus the inputs).
    na : int
        Lagged outputs.

    Returns
    -------
    numpy.ndarray, shape (p, p)
        For ``na = 2``: ``[[1, 1, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]``.
    """
    m = np.eye(p)
    m[0, :na] = 1.0
    for j in range(na):
        m[1:j + 1, j] = -1.0
    # m maps beta to gamma + e_1 (y[k-j] = y[k-1] - sum_{i<j} dy[k-i]); M is its inverse
    return np.linalg.inv(m)


def from_velocity(gamma: ArrayLike, na: int = NA, offset_first: bool = True) -> np.ndarray:
    """Coefficients ``a1..a_na, b..`` of the original regressors from the velocity basis.

    Parameters
    ----------
    gamma : array_like, shape (p,)
        Coefficients of ``y[k] - y[k-1]`` on the velocity basis (dimensionless).
    na : int
        Lagged outputs.
    offset_first : bool
        Add the 1 of the differenced target before the change of basis,
        ``M (gamma + e_1)`` (least squares), or after it, ``M gamma + e_1``
        (PEM, IV). The two agree up to rounding; both are kept so that each
        estimator gives bit-for-bit the numbers it always gave.

    Returns
    -------
    numpy.ndarray, shape (p,)
        ``beta`` (see :func:`velocity_map`).
    """
    g = np.array(gamma, dtype=float)
    unit = np.zeros(len(g))
    unit[0] = 1.0
    if offset_first:
        g[0] += 1.0                      # the target was y[k] - y[k-1]
        return velocity_map(len(g), na) @ g
    return velocity_map(len(g), na) @ g + unit


def to_velocity(beta: ArrayLike, na: int = NA) -> np.ndarray:
    """Coefficients on the velocity basis from ``a1..a_na, b..`` (inverse of :func:`from_velocity`).

    Parameters
    ----------
    beta : array_like, shape (p,)
        Coefficients of ``y[k]`` on the original regressors (dimensionless).
    na : int
        Lagged outputs.

    Returns
    -------
    numpy.ndarray, shape (p,)
        ``gamma = M^-1 beta - e_1``; for ``na = 2``: ``a1 + a2 - 1, -a2, b1, b2``.
    """
    beta = np.asarray(beta, dtype=float)
    p = len(beta)
    m = np.eye(p)
    m[0, :na] = 1.0
    for j in range(na):
        m[1:j + 1, j] = -1.0
    gamma = m @ beta
    gamma[0] -= 1.0
    return gamma
