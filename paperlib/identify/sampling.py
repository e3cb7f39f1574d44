"""The sampling-time rule of Billings and Aguirre (1995), the paper's ref. [10]."""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .common import check_count
from .validation import normalised_autocorrelation

__all__ = ["SamplingTimeCheck", "sampling_time_check"]


@dataclass(frozen=True)
class SamplingTimeCheck:
    """Result of :func:`sampling_time_check` (Billings and Aguirre, 1995).

    Attributes
    ----------
    tau_linear, tau_squared : float
        Lag [s] of the first minimum of the autocorrelation of ``y - mean(y)``
        and of ``y'^2 - mean(y'^2)`` (``y' = y - mean(y)``).
    tau_m : float
        The smaller of the two [s].
    T_min, T_max : float
        The recommended range of the sampling time, ``tau_m/20 .. tau_m/10`` [s].
    lags : numpy.ndarray
        Lags [s] of the two curves.
    r_linear, r_squared : numpy.ndarray
        The two autocorrelations, normalised to 1 at lag 0.
    """

    tau_linear: float
    tau_squared: float
    tau_m: float
    T_min: float
    T_max: float
    lags: np.ndarray
    r_linear: np.ndarray
    r_squared: np.ndarray

    def accepts(self, T: float) -> bool:
        """Whether a sampling time lies in the recommended range.

        Parameters
        ----------
        T : float
            The sampling time [s].

        Returns
        -------
        bool
            True if ``T_min <= T <= T_max``.
        """
        return bool(self.T_min <= T <= self.T_max)


def _first_minimum(r):
    """Index of the first local minimum of ``r`` after lag 0 (None if none)."""
    d = np.diff(r)
    rising = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    return int(rising[0]) + 1 if len(rising) else None


def sampling_time_check(y: ArrayLike, dt_fast: float,
                        max_lag: int | None = None) -> SamplingTimeCheck:
    """The sampling-time rule of Billings and Aguirre (1995), the paper's ref. [10].

    Sample the output fast (``dt_fast``), find the first minimum of the
    autocorrelation of ``y' = y - mean(y)`` and of ``y'^2 - mean(y'^2)``;
    ``tau_m`` is the smaller of the two lags, and a good sampling time lies
    between ``tau_m/20`` and ``tau_m/10``.

    Parameters
    ----------
    y : array_like, shape (N,)
        One output, sampled every ``dt_fast``.
    dt_fast : float
        Its sampling time [s].
    max_lag : int, optional
        Longest lag searched [samples]; default ``N // 2``.

    Returns
    -------
    SamplingTimeCheck
        The two lags [s], ``tau_m`` [s] and the recommended range [s].
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or len(y) < 8:
        raise ValueError(f"y must be a 1-D record of at least 8 samples, got shape {y.shape}.")
    if not np.isfinite(y).all():
        raise ValueError("y contains NaN or inf; drop or interpolate those samples.")
    if not (np.isfinite(dt_fast) and dt_fast > 0):
        raise ValueError(f"dt_fast must be a positive sampling time in seconds, got {dt_fast!r}.")
    n = len(y)
    max_lag = n // 2 if max_lag is None else check_count(max_lag, "max_lag", 2)
    max_lag = min(max_lag, n - 1)
    linear = y - y.mean()
    squared = linear ** 2
    squared = squared - squared.mean()
    scale = np.max(np.abs(y)) if np.any(y) else 1.0
    if np.sqrt(np.mean(linear ** 2)) <= 1e-12 * scale:
        raise ValueError("y is constant: its autocorrelation is undefined; record an output "
                         "that moves (e.g. the response to a PRBS).")
    r_lin = normalised_autocorrelation(linear, max_lag)
    r_sq = (normalised_autocorrelation(squared, max_lag) if np.any(squared)
            else np.full(max_lag + 1, np.nan))
    k_lin, k_sq = _first_minimum(r_lin), _first_minimum(r_sq)
    if k_lin is None and k_sq is None:
        raise ValueError(f"neither autocorrelation has a minimum within {max_lag} lags; "
                         "record a longer experiment or pass a larger max_lag.")
    tau_lin = np.nan if k_lin is None else k_lin * dt_fast
    tau_sq = np.nan if k_sq is None else k_sq * dt_fast
    tau_m = float(np.nanmin([tau_lin, tau_sq]))
    return SamplingTimeCheck(float(tau_lin), float(tau_sq), tau_m, tau_m / 20, tau_m / 10,
                             np.arange(max_lag + 1) * dt_fast, r_lin, r_sq)
