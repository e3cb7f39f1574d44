"""The dead time read off a step response (Fig. 4), in seconds and in samples."""

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .common import check_count

__all__ = ["delay_samples", "estimate_delay"]


def delay_samples(dead_time: float, dt: float) -> int:
    """A dead time [s] as a whole number of samples of ``dt`` [s] (rounded, at least 1).

    The paper: 215 ms at 27 ms gives ``d = 8``.

    Parameters
    ----------
    dead_time : float
        The dead time [s], >= 0.
    dt : float
        The sampling time [s], > 0.

    Returns
    -------
    int
        The delay ``d`` [samples], at least 1.
    """
    if not (np.isfinite(dead_time) and dead_time >= 0):
        raise ValueError(f"dead_time must be a finite time >= 0 s, got {dead_time!r}.")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive sampling time in seconds, got {dt!r}.")
    return max(1, int(np.round(dead_time / dt)))


def _step_responses(length, poles, response):
    """Unit-step responses at m = 1..length samples after the onset, one row per pole."""
    m = np.arange(1, length + 1)
    p = poles[:, None]
    lag = (1.0 - p ** m) / (1.0 - p)          # 1 / (1 - p z^-1): 1, 1 + p, ...
    return np.cumsum(lag, axis=1) if response == "integrating" else lag


def estimate_delay(t: ArrayLike, u: ArrayLike, y: ArrayLike | pd.DataFrame,
                   threshold: float | None = None, window: int = 20,
                   response: str = "integrating", drift: bool = False) -> float:
    """Dead time [s] of a step response: from the input step to the start of the output's answer.

    Method: the step time is the first sample at which ``u`` differs from
    its first value. The output's pre-step samples give a baseline (their
    mean, or a fitted line if ``drift``) and a noise level ``s`` (their
    standard deviation). The answer is first *detected* where ``y`` leaves
    the band baseline +- ``threshold`` (default ``4 s``, at least 1e-9 of
    the largest deviation) for three samples in a row. Because an
    integrating position starts slowly, the detection comes late; the
    onset is then *fitted*: for every candidate onset ``k0`` up to the
    detection, the deviation over the window from the step to ``window``
    samples past the detection is fitted (least squares) by zero before
    ``k0`` and the step response of an integrator with a first-order lag
    after it (``response="integrating"``, the form of eq. 4 with
    ``a1 + a2 = 1``; its pole is searched on a grid 0..0.975), or of a
    first-order lag alone (``response="lag"``). The best ``k0`` is the
    first sample of the answer, so on a model with delay ``d`` the result
    is ``d dt``. It is within one sample on clean data and on simulated
    steps with moderate noise.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time stamps [s], uniformly spaced.
    u : array_like, shape (N,) or (N, m)
        The input(s) [command units]; the first change of any column is the step.
    y : array_like or pandas.DataFrame, shape (N,) or (N, c)
        The output (or several, e.g. columns ``x, y, theta``). With several
        outputs, the onset of the one that answers most clearly (largest
        deviation relative to its band) is used: a weak answer buried in
        noise gives a poorer onset; outputs that never leave their band are
        ignored.
    threshold : float, optional
        Half-width of the pre-step band, in the output's units (the same
        for every output); default ``4 s``.
    window : int
        Samples past the detection used to fit the onset.
    response : {"integrating", "lag"}
        Shape fitted at the onset.
    drift : bool
        Fit a line to the pre-step samples (an output already moving).

    Returns
    -------
    float
        Dead time [s]: ``t[onset] - t[step]``.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 3:
        raise ValueError(f"t must be a 1-D array of at least 3 time stamps, got shape {t.shape}.")
    n = len(t)
    u = np.asarray(u, dtype=float)
    u = u[:, None] if u.ndim == 1 else u
    y_arr = np.asarray(y, dtype=float)
    y_arr = y_arr[:, None] if y_arr.ndim == 1 else y_arr
    if u.ndim != 2 or u.shape[0] != n or y_arr.ndim != 2 or y_arr.shape[0] != n:
        raise ValueError(f"t, u and y must have the same number of samples ({n}); got u of "
                         f"shape {u.shape} and y of shape {y_arr.shape}.")
    for name, values in (("t", t), ("u", u), ("y", y_arr)):
        if not np.isfinite(values).all():
            raise ValueError(f"{name} contains NaN or inf; drop or interpolate those samples.")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if dt <= 0 or np.any(np.abs(steps - dt) > 1e-3 * dt):
        raise ValueError("t is not uniformly spaced; resample to a constant sampling time first.")
    if response not in ("integrating", "lag"):
        raise ValueError(f"response must be 'integrating' or 'lag', got {response!r}.")
    window = check_count(window, "window", 1)
    if threshold is not None and not (np.isfinite(threshold) and threshold > 0):
        raise ValueError(f"threshold must be a positive band half-width, got {threshold!r}.")
    changed = np.flatnonzero(np.any(u != u[0], axis=1))
    if len(changed) == 0:
        raise ValueError("u never changes: estimate_delay needs a record with a step in u.")
    start = int(changed[0])
    need = 3 if threshold is None else 1
    if start < need + (1 if drift else 0):
        raise ValueError(f"the step comes at sample {start}, leaving too few pre-step samples "
                         "to set the output's baseline and noise band; record some samples "
                         "before the step (or give threshold).")
    found = [_onset(y_arr[:, j], start, threshold, window, response, drift)
             for j in range(y_arr.shape[1])]
    found = [f for f in found if f is not None]
    if not found:
        raise ValueError("the output never leaves its pre-step band after the step; use a "
                         "larger step, a longer record, or a smaller threshold.")
    onset, _ = max(found, key=lambda f: f[1])          # the clearest answer
    return float(t[onset] - t[start])


def _onset(y, start, threshold, window, response, drift):
    """First sample of the answer of one output to a step at ``start``, and its clarity.

    Returns ``(onset, largest deviation / band)``, or None if the output never
    leaves its band.
    """
    k_pre = np.arange(start)
    pre = y[:start]
    if drift:
        slope, intercept = np.polyfit(k_pre, pre, 1)
        baseline = intercept + slope * np.arange(len(y))
        dof = max(start - 2, 1)
    else:
        baseline = np.full(len(y), pre.mean())
        dof = max(start - 1, 1)
    dev = y - baseline
    noise = np.sqrt(np.sum((pre - baseline[:start]) ** 2) / dof)
    largest = np.max(np.abs(dev[start:]))
    if largest == 0:
        return None
    band = max(4.0 * noise if threshold is None else threshold, 1e-9 * largest)
    outside = np.abs(dev[start:]) > band
    persist = min(3, len(outside))
    run = np.lib.stride_tricks.sliding_window_view(outside, persist).all(axis=1)
    if not run.any():
        return None
    detected = start + int(np.argmax(run))
    # candidate onsets: the detection and up to 2 windows before it (not before the step)
    first = max(start, detected - 2 * window)
    end = min(len(y), detected + window + 1)
    segment = dev[first:end]
    length = len(segment)
    poles = np.linspace(0.0, 0.975, 40)
    shapes = _step_responses(length, poles, response)             # (poles, length)
    candidates = np.arange(first, detected + 1)
    offsets = candidates - first
    # basis[c, p, i]: response of pole p at window sample i for onset candidates[c]
    i = np.arange(length)
    lagged = i[None, :] - offsets[:, None]                        # samples since onset - 1
    basis = np.where(lagged[:, None, :] >= 0,
                     shapes[:, np.clip(lagged, 0, None)].transpose(1, 0, 2), 0.0)
    energy = np.einsum("cpi,cpi->cp", basis, basis)
    projection = np.einsum("cpi,i->cp", basis, segment)
    # least squares gain per (candidate, pole): loss = |seg|^2 - proj^2 / energy
    loss = segment @ segment - projection ** 2 / energy
    best = np.unravel_index(np.argmin(loss), loss.shape)
    return int(candidates[best[0]]), largest / band
