"""Beyond the paper: the robot changes mid-run and the model follows (notebook 13).

- :func:`gain_path` reads the theta line's channel gain ``g = b1 w1 + b2 w2`` off the
  trajectory of a recursive fit (:func:`paperlib.identify.fit_rls`);
- :func:`tracking_table` measures how fast each forgetting factor follows a
  change, and how much its estimate wanders when nothing changes;
- :func:`step_metrics` cuts the closed loops of a set-point staircase
  (:func:`paperlib.orientation.fleet_closed_loop`) into their steps and measures each
  step response (rise, overshoot, IAE, settling).
"""

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..identify.recursive import RecursiveFit
from ..orientation.fleet_runner import FleetLoops
from ..orientation.metrics import SETTLING_BAND, step_metrics_batch

__all__ = ["TRACK_FRACTION", "gain_path", "step_metrics", "tracking_table"]

#: A change counts as tracked when the estimate has covered this fraction of the way
#: from the old value to the new one (as a rise time counts 90 % of a step).
TRACK_FRACTION = 0.9


def gain_path(fit: RecursiveFit, weights: tuple[float, float]) -> pd.Series:
    """The channel gain of the theta line after each sample of a recursive fit.

    Parameters
    ----------
    fit : paperlib.identify.RecursiveFit
        From :func:`~paperlib.identify.fit_rls` or :func:`~paperlib.identify.fit_rels`.
    weights : tuple of float
        ``(w1, w2)`` [command units per u] (e.g. ``PAPER_MODEL.theta_input_weights()``).

    Returns
    -------
    pandas.Series
        ``b1 w1 + b2 w2`` of the theta line [rad per u], indexed by time [s].
    """
    w1, w2 = weights
    theta = fit.trajectory["theta"]
    return (theta["b1"] * w1 + theta["b2"] * w2).rename("gain")


def tracking_table(paths: Mapping[float, pd.Series], change_time: float, before: float,
                   after: float, window: float = 20.0,
                   fraction: float = TRACK_FRACTION) -> pd.DataFrame:
    """How fast each forgetting factor follows a change, and how much it wanders.

    Parameters
    ----------
    paths : mapping of float to pandas.Series
        Forgetting factor ``lambda`` -> estimate after each sample, indexed by time [s]
        (:func:`gain_path`).
    change_time : float
        When the robot changed [s].
    before, after : float
        The value before and after the change (e.g. from offline fits of records of
        the robot before and after it).
    window : float
        Length of the windows [s] that measure the spread: the last ``window``
        seconds before the change and before the end.
    fraction : float
        Part of the way from ``before`` to ``after`` that counts as tracked.

    Returns
    -------
    pandas.DataFrame
        Index ``forgetting``; ``memory_samples`` ``1 / (1 - lambda)`` (inf for 1),
        ``memory_s`` [s], ``expected_track_s`` = ``ln(1 - fraction) / ln(lambda)``
        samples [s] (the exponential weights of a noise-free estimate),
        ``track_s`` [s] (first time after the change the estimate has covered
        ``fraction`` of the way, inf if never in the record), ``spread_before``
        and ``spread_end`` (standard deviations in the two windows, the estimate's
        unit), ``mean_end`` (its mean in the last window).
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction!r}.")
    rows = {}
    for lam, path in paths.items():
        t = path.index.to_numpy(dtype=float)
        values = path.to_numpy(dtype=float)
        if not t[0] < change_time < t[-1]:
            raise ValueError(f"change_time {change_time} s is outside the record "
                             f"({t[0]:.2f} .. {t[-1]:.2f} s).")
        dt = float(np.median(np.diff(t)))
        goal = before + fraction * (after - before)
        post = t >= change_time
        reached = (values[post] - goal) * np.sign(after - before) >= 0
        track = t[post][np.argmax(reached)] - change_time if reached.any() else np.inf
        pre = (t >= change_time - window) & (t < change_time)
        end = t > t[-1] - window
        memory = np.inf if lam == 1 else 1.0 / (1.0 - lam)
        rows[lam] = {"memory_samples": memory, "memory_s": memory * dt,
                     "expected_track_s": (np.inf if lam == 1 else
                                          np.log(1.0 - fraction) / np.log(lam) * dt),
                     "track_s": track, "spread_before": values[pre].std(),
                     "spread_end": values[end].std(), "mean_end": values[end].mean()}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("forgetting")


def step_metrics(runs: FleetLoops, step_times: Sequence[float], labels: ArrayLike,
                 band: float = SETTLING_BAND) -> pd.DataFrame:
    """The step responses of set-point staircases, one row per trial and step.

    Each step runs from its time to the next one (or the end); its response is
    the actual heading taken relative to the step, ``(theta - r_before) /
    (r_after - r_before)``, so every step is measured as a unit step
    (:func:`paperlib.orientation.step_metrics_batch`).

    Parameters
    ----------
    runs : paperlib.orientation.fleet_runner.FleetLoops
        Trials with a set-point profile (``runs.setpoint`` of shape ``(n,)``).
    step_times : sequence of float
        Times of the set-point steps [s].
    labels : array_like of str
        A label per trial (e.g. the loop's name).
    band : float
        Settling band, a fraction of the step.

    Returns
    -------
    pandas.DataFrame
        ``label``, ``seed``, ``trial``, ``step_time`` [s], ``step`` [rad], and
        ``rise_time``, ``settling_time`` [s], ``overshoot`` [% of the step],
        ``iae`` [rad s, of the unit step] and ``final_error`` [fraction of the step].
    """
    reference = np.broadcast_to(runs.setpoint, runs.t.shape)
    labels = np.asarray(labels)
    if labels.shape != (len(runs),):
        raise ValueError(f"labels must give one label per trial ({len(runs)}), got shape "
                         f"{labels.shape}.")
    t = runs.t
    edges = [*map(float, step_times), np.inf]
    tables = []
    for start, stop in zip(edges[:-1], edges[1:], strict=True):
        inside = (t >= start - 1e-9) & (t < stop - 1e-9)
        k0 = int(np.argmax(inside))
        if not inside.any() or k0 == 0:
            raise ValueError(f"step time {start} s is not inside the run (after its first "
                             f"sample, before {t[-1]:.2f} s).")
        low, high = reference[k0 - 1], reference[k0]
        if high == low:
            raise ValueError(f"the set-point does not step at {start} s.")
        y = (runs.theta_true[inside] - low) / (high - low)
        metrics = step_metrics_batch(t[inside] - t[k0], y, 1.0, band=band)
        metrics.insert(0, "step", high - low)
        metrics.insert(0, "step_time", start)
        metrics.insert(0, "trial", np.arange(len(runs)))
        metrics.insert(0, "seed", runs.cases["seed"].to_numpy())
        metrics.insert(0, "label", labels)
        tables.append(metrics)
    return pd.concat(tables, ignore_index=True)
