"""Sweeps that answer "what if?" about the dead time and the prediction horizon.

:func:`critical_gain_vs_delay` gives the stability limit of the orientation
loop of eq. (6) for a range of delays (the curve of notebook 06);
:func:`prediction_error_vs_horizon` gives the root-mean-square error of the
recursive predictor of section 5 for a range of horizons (notebook 07).
Both return tidy pandas tables; the figures that draw them live in
:mod:`paperlib.figures`.
"""

import numpy as np
import pandas as pd

from .model import OUTPUTS
from .rootlocus import critical_gain, monic_theta_tf


def _whole_numbers(values, name, minimum):
    """``values`` as a 1-D int array of whole numbers >= ``minimum``, or a ValueError."""
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of whole numbers, "
                         f"e.g. range({minimum}, 16).")
    if not np.isfinite(array).all() or (array != np.round(array)).any() or (array < minimum).any():
        raise ValueError(f"{name} must hold whole numbers >= {minimum}, got {array.tolist()}; "
                         f"give samples as integers, e.g. range({minimum}, 16).")
    return array.astype(int)


def critical_gain_vs_delay(model, delays, extra_delay=0):
    """Stability limit of the orientation loop of eq. (6) against the delay.

    For each delay ``d`` the model's theta line is taken with input delay
    ``d`` (``model.with_changes(delay=d)``) plus ``extra_delay`` samples, and
    :func:`paperlib.rootlocus.critical_gain` is applied to the monic channel
    :func:`paperlib.rootlocus.monic_theta_tf`, i.e. to
    ``z^-n / ((z - 1)(z - p))`` with ``n = d + extra_delay - 2`` (the
    difference equation ``theta_k = a1 theta_{k-1} + a2 theta_{k-2} + b u_{k-d}``
    absorbs two samples of ``z^-d`` in its ``z^2`` denominator).

    Parameters
    ----------
    model : paperlib.model.RobotModel
        Supplies the theta line (``a1, a2`` and the gain ``K``).
    delays : sequence of int
        Input delays ``d`` of eq. (4) [samples], each >= 1.
    extra_delay : int
        Samples of dead time added to every ``d`` (the paper's eq. 6 with
        ``z^-7`` is ``d = 8`` with ``extra_delay = 1``).

    Returns
    -------
    pandas.DataFrame
        One row per delay, columns ``delay`` (d) [samples], ``dead_time``
        (n, the power of ``z^-n`` in eq. 6) [samples], ``critical_gain``
        (the locus gain of the paper's Figs. 6 and 7, dimensionless) and
        ``controller_gain`` (``critical_gain / K``: the largest proportional
        gain from the heading error to ``u`` [1/rad]).

    Raises
    ------
    ValueError
        ``delays`` holds something other than whole numbers >= 1, or
        ``extra_delay`` is not a whole number >= 0.

    Examples
    --------
    >>> from paperlib.model import PAPER_MODEL
    >>> critical_gain_vs_delay(PAPER_MODEL, [8], extra_delay=1).round(4).to_dict("records")
    [{'delay': 8, 'dead_time': 7, 'critical_gain': 0.0728, 'controller_gain': 0.0364}]
    """
    delays = _whole_numbers(delays, "delays", 1)
    if int(extra_delay) != extra_delay or extra_delay < 0:
        raise ValueError(f"extra_delay must be a whole number of samples >= 0, got "
                         f"{extra_delay!r}; use 0 for the model alone, 1 for the paper's eq. (6).")
    extra = int(extra_delay)
    gain = model.theta_gain()
    # one exact root-locus computation per delay (each a polynomial problem of its own degree)
    limits = [critical_gain(monic_theta_tf(model.with_changes(delay=int(d)), extra))
              for d in delays]
    return pd.DataFrame({"delay": delays, "dead_time": delays + extra - 2,
                         "critical_gain": limits, "controller_gain": np.divide(limits, gain)})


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
    horizons = _whole_numbers(horizons, "horizons", 1)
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
