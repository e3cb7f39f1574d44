"""Section 3 of the paper on the simulated robot: the sampling-time rule of ref. [10].

:func:`fast_sampled_record` runs the robot fast-sampled and noiseless,
:func:`sampling_time_study` applies the rule (Billings and Aguirre, 1995) to
its velocities, and :func:`sampling_time_records` repeats both over seeds
(a table stored in ``data/studies/``, see :mod:`paperlib.studies.stored`).
"""

from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from .. import paper
from ..datasets.records import PRBS_AMPLITUDE
from ..datasets.schema import check_positive, check_seeds
from ..identify import SamplingTimeCheck, sampling_time_check
from ..robot import RobotParams
from .records import noise_free_record, study_params

__all__ = ["fast_sampled_record", "sampling_time_records", "sampling_time_study"]


def fast_sampled_record(dt_fast: float = 0.003, duration: float = 30.0,
                        amplitude: float = PRBS_AMPLITUDE, hold_s: float = 0.081, seed: int = 1,
                        params: RobotParams | None = None) -> pd.DataFrame:
    """A fast-sampled, noiseless record of the robot under PRBS, with its velocities.

    The robot is run with a control period and camera frame period of
    ``dt_fast`` and seen by the perfect camera of
    :func:`~paperlib.studies.records.noise_free_record` (no noise, a resolution
    100 times finer, so the whole-pixel rounding does not corrupt the
    differences), without walls. The inputs are PRBS whose bits last ``hold_s`` seconds (the shipped
    identification data: 3 samples of 27 ms). They are not independent:
    :func:`paperlib.signals.prbs` gives every seed the same maximum-length
    sequence started at another point, so ``u2`` is ``u1``'s sequence
    circularly shifted by a number of bits that depends on ``seed`` (for the
    default record, 3 ms and 30 s: the 511-bit sequence advanced by 287 bits,
    7749 samples).

    Parameters
    ----------
    dt_fast : float
        Fast sampling time [s], a whole multiple of the robot's 1 ms
        integration step (3 ms: nine samples per 27 ms).
    duration : float
        Record length [s].
    amplitude : float
        PRBS level [command units] (the shipped record's
        :data:`~paperlib.datasets.records.PRBS_AMPLITUDE`).
    hold_s : float
        Duration of a PRBS bit [s] (0.081 s: the shipped record's
        :data:`~paperlib.datasets.records.PRBS_HOLD` samples of 27 ms, typed so
        that the float is exactly 0.081).
    seed : int
        Seed of ``u1``'s PRBS (``u2`` uses ``seed + 100``: the same sequence, shifted).
    params : RobotParams, optional
        Robot parameters the fast record starts from.

    Returns
    -------
    pandas.DataFrame
        Columns ``t, u1, u2, x, y, theta`` (x, y in the robot's normal pixels
        of the usual field) and ``speed`` [m/s, forward speed] and ``yaw_rate``
        [rad/s], the backward differences of the pose (NaN in row 0);
        ``attrs["collisions"]`` (0) and ``attrs["dt_fast"]`` [s].
    """
    params = study_params(params)
    dt_fast = check_positive(dt_fast, "dt_fast", "seconds")
    duration = check_positive(duration, "duration", "seconds")
    n = int(round(duration / dt_fast))
    hold = max(1, int(round(hold_s / dt_fast)))
    fast = params.with_changes(control_period=dt_fast, frame_rate=1.0 / dt_fast,
                               frame_phase=0.0)
    data = noise_free_record(fast, seed=seed, n=n, amplitude=amplitude, hold=hold, walls=False)
    theta = data["theta"].to_numpy()
    vx = np.diff(data["x"].to_numpy()) / params.px_per_m_x / dt_fast
    vy = np.diff(data["y"].to_numpy()) / params.px_per_m_y / dt_fast
    speed = vx * np.cos(theta[:-1]) + vy * np.sin(theta[:-1])
    data["speed"] = np.r_[np.nan, speed]
    data["yaw_rate"] = np.r_[np.nan, np.diff(theta) / dt_fast]
    data.attrs["dt_fast"] = dt_fast
    return data


def sampling_time_study(record: pd.DataFrame, signals: Sequence[str] = ("speed", "yaw_rate"),
                        T: float = paper.DT) -> tuple[dict[str, SamplingTimeCheck], pd.DataFrame]:
    """The sampling-time rule of ref. [10] on the velocities of a fast record.

    The rule needs a stationary output: the positions of eq. (4) integrate
    the velocities (their autocorrelation does not decay within a record),
    so it is applied to the forward speed and the yaw rate.

    Parameters
    ----------
    record : pandas.DataFrame
        Output of :func:`fast_sampled_record` (``attrs["dt_fast"]`` set).
    signals : sequence of str
        Columns to check.
    T : float
        The sampling time to judge [s] (the paper's 27 ms).

    Returns
    -------
    checks : dict
        Column name -> :class:`paperlib.identify.SamplingTimeCheck`.
    table : pandas.DataFrame
        Index the columns plus ``"all"`` (tau_m the smallest of them); columns
        ``tau_linear_ms``, ``tau_squared_ms``, ``tau_m_ms``, ``T_min_ms``,
        ``T_max_ms`` and ``accepts_T`` (``T`` inside the band).
    """
    if "dt_fast" not in record.attrs:
        raise ValueError("record has no attrs['dt_fast']; make it with fast_sampled_record().")
    dt_fast = record.attrs["dt_fast"]
    checks = {name: sampling_time_check(record[name].to_numpy()[1:], dt_fast)
              for name in signals}
    rows = {name: (c.tau_linear, c.tau_squared, c.tau_m) for name, c in checks.items()}
    tau_all = min(c.tau_m for c in checks.values())
    rows["all"] = (np.nan, np.nan, tau_all)
    table = pd.DataFrame.from_dict(rows, orient="index",
                                   columns=["tau_linear_ms", "tau_squared_ms", "tau_m_ms"]) * 1000
    table["T_min_ms"] = table["tau_m_ms"] / 20
    table["T_max_ms"] = table["tau_m_ms"] / 10
    table["accepts_T"] = (table["T_min_ms"] <= 1000 * T) & (1000 * T <= table["T_max_ms"])
    return checks, table


def sampling_time_records(seeds: Iterable[int] = range(1, 12), dt_fast: float = 0.003,
                          signals: Sequence[str] = ("speed", "yaw_rate"), T: float = paper.DT,
                          **record_args) -> pd.DataFrame:
    """The sampling-time rule on several fast records, one per seed.

    Parameters
    ----------
    seeds : iterable of int
        Seeds of :func:`fast_sampled_record` (PRBS and robot).
    dt_fast : float
        Fast sampling time [s].
    signals : sequence of str
        Columns the rule is applied to.
    T : float
        The sampling time to judge [s].
    **record_args
        Passed to :func:`fast_sampled_record` (``duration``, ``amplitude``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per seed and signal: ``seed``, ``signal``, and the columns of
        :func:`sampling_time_study`'s table (``tau_m_ms``, ``T_min_ms``,
        ``T_max_ms``, ``accepts_T``, ...).
    """
    seeds = check_seeds(seeds)
    parts = []
    for seed in seeds:
        record = fast_sampled_record(dt_fast=dt_fast, seed=seed, **record_args)
        _, table = sampling_time_study(record, signals=signals, T=T)
        table = table.loc[list(signals)].rename_axis("signal").reset_index()
        parts.append(table.assign(seed=seed))
    out = pd.concat(parts, ignore_index=True)
    return out[["seed", *[c for c in out.columns if c != "seed"]]]
