"""Section 6 of the paper on the simulated robot: orientation steps of the PI loops.

Each run is a physical simulation of :class:`paperlib.robot.VirtualRobot`.
A study of many runs steps every (loop, seed) as one robot of one
:class:`paperlib.robot.fleet.RobotFleet`, all in lockstep
(:func:`paperlib.orientation.fleet_runner.fleet_closed_loop`), which gives each run the
numbers of :func:`paperlib.orientation.runners.closed_loop` on its own robot; a study of
fewer than :data:`FLEET_MIN_RUNS` runs runs them one by one, which is then faster.
"""

import itertools
from collections.abc import Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..model import PAPER_MODEL, RobotModel
from ..orientation.fleet_runner import fleet_closed_loop
from ..orientation.metrics import band_free_metrics, command_variance, step_metrics_batch
from ..orientation.runners import closed_loop
from ..orientation.schemes import SCHEMES
from ..orientation.tuning import SIMC_INTEGRAL_FACTOR, integrating_gain, simc_integral_gain
from ..prediction import PROCESS_STD, ThetaObserver, default_horizon
from ..robot import RobotParams, VirtualRobot

__all__ = ["FLEET_MIN_RUNS", "best_settling", "robot_gain_sweep", "robot_trials"]

#: Fewest runs that :func:`robot_trials` steps as one fleet. The fleet's numpy
#: steps cost about as much for one robot as for a hundred (27 integration steps
#: of some 35 array operations per sample), a run on its own robot costs its
#: loop's whole time, so below about 16 runs (``benchmarks/bench_robot.py``)
#: one robot at a time is faster; both give the same runs.
FLEET_MIN_RUNS = 16


def robot_trials(gains: pd.DataFrame, seeds: Sequence[int], params: RobotParams | None = None,
                 setpoint: float = paper.STEP_SETPOINT_RAD,
                 duration: float = paper.STEP_DURATION_S, model: RobotModel = PAPER_MODEL,
                 disturbance: float = 0.0, disturbance_time: float | None = None, *,
                 process_std: float = PROCESS_STD
                 ) -> tuple[pd.DataFrame, dict[tuple[str, int], pd.DataFrame]]:
    """Set-point steps of several loops on the VirtualRobot, each over several camera seeds.

    Each run is :func:`paperlib.orientation.runners.closed_loop` on a fresh
    :class:`paperlib.robot.VirtualRobot` with that seed. From
    :data:`FLEET_MIN_RUNS` runs on they are simulated at once, one robot of a
    :class:`paperlib.robot.fleet.RobotFleet` per run
    (:func:`paperlib.orientation.fleet_runner.fleet_closed_loop`: the same robot motion and
    metrics bit for bit; ``u`` of a predictor loop to a rounding error).

    Parameters
    ----------
    gains : pandas.DataFrame
        One row per loop: ``scheme`` (``"none"``, ``"predictor"``, ``"smith"``
        or ``"observer"``: the predictor started from a
        :class:`paperlib.prediction.ThetaObserver`), ``kp`` [u per rad], ``ki``
        [u per rad per sample], optional ``horizon`` (ignored for ``"none"``)
        and ``label`` (default the scheme), e.g. the ``best`` rows of
        :func:`paperlib.orientation.tuning.tune_pi_simc`.
    seeds : sequence of int
        Camera-noise seeds of the robot.
    params : paperlib.robot.RobotParams, optional
        The robot (default ``DEFAULT_PARAMS``).
    setpoint, duration : float
        Heading step [rad] and run length [s].
    model : RobotModel
        The controller's model (eq. 5 by default).
    disturbance : float
        Torque step on the robot [N m] from ``disturbance_time`` [s] on.
    disturbance_time : float, optional
        Default half the duration.
    process_std : float
        Unknown push per sample of the observer's model [rad] (``"observer"``
        loops; its measurement noise is the robot's ``heading_noise_rad``);
        default :data:`paperlib.prediction.PROCESS_STD`.

    Returns
    -------
    metrics : pandas.DataFrame
        One row per loop and seed: ``label, scheme, seed, kp, ki, horizon``,
        the :func:`paperlib.orientation.metrics.step_metrics` of the robot's actual heading
        (``theta_true``; up to the disturbance when there is one) and
        ``command_variance`` [u^2], the variance of ``u`` from a third of the
        run on (:func:`paperlib.orientation.metrics.command_variance`).
    runs : dict
        ``{(label, seed): closed_loop DataFrame}``.
    """
    return _trials(gains, seeds, params, setpoint, duration, model, disturbance,
                   disturbance_time, process_std, keep_runs=True)


def _trials(gains, seeds, params, setpoint, duration, model, disturbance, disturbance_time,
            process_std, keep_runs):
    """:func:`robot_trials`; ``runs`` is None unless ``keep_runs``."""
    if not isinstance(gains, pd.DataFrame) or not {"scheme", "kp", "ki"} <= set(gains.columns):
        raise ValueError("gains must be a DataFrame with columns scheme, kp, ki (and optionally "
                         "horizon, label), e.g. pd.DataFrame([best_none, best_predictor]).")
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    if not seeds:
        raise ValueError("seeds is empty; give at least one camera seed.")
    trials = []                                  # (label, scheme, kp, ki, horizon) per trial
    for _, g in gains.iterrows():
        scheme = str(g["scheme"])
        label = str(g["label"]) if "label" in g and pd.notna(g["label"]) else scheme
        h = g.get("horizon", None)
        h = None if scheme == "none" or h is None or pd.isna(h) else int(h)
        trials += [(label, scheme, float(g["kp"]), float(g["ki"]), h, seed) for seed in seeds]
    label, scheme, kp, ki, horizon, seed = (list(v) for v in zip(*trials, strict=True))
    kw = dict(params=params, model=model, setpoint=setpoint, duration=duration,
              disturbance=disturbance, disturbance_time=disturbance_time,
              process_std=process_std)
    if len(trials) >= FLEET_MIN_RUNS:
        run = fleet_closed_loop(kp, ki, scheme, seeds=seed, **kw,
                                horizon=[np.nan if h is None else h for h in horizon])
        t = run.t
        # contiguous copies: a response's sums then run as on a closed_loop column (same bits)
        heading = [np.ascontiguousarray(run.theta_true[:, i]) for i in range(len(trials))]
        command = [np.ascontiguousarray(run.u[:, i]) for i in range(len(trials))]
        frames = [run.frame(i) for i in range(len(trials))] if keep_runs else None
    else:
        frames = [_single_run(*trial, **kw) for trial in trials]
        t = frames[0]["t"].to_numpy()
        heading = [df["theta_true"].to_numpy() for df in frames]
        command = [df["u"].to_numpy() for df in frames]
    end = np.inf
    if disturbance:
        end = duration / 2 if disturbance_time is None else float(disturbance_time)
    # every response at once: one pass of the metrics over an (n, trials) array
    y = np.column_stack(heading)
    keep = t < end
    table = pd.concat([step_metrics_batch(t, y, setpoint, end=end),
                       band_free_metrics(t[keep], y[keep], setpoint)], axis=1)
    table.insert(0, "horizon", horizon)
    for name, values in (("ki", ki), ("kp", kp), ("seed", seed), ("scheme", scheme),
                         ("label", label)):
        table.insert(0, name, values)
    table["command_variance"] = command_variance(t, np.column_stack(command),
                                                 start=duration / 3)
    runs = {(label[i], seed[i]): frames[i] for i in range(len(trials))} if keep_runs else None
    return table, runs


def _single_run(label, scheme, kp, ki, horizon, seed, *, params, model, setpoint, duration,
                disturbance, disturbance_time, process_std):
    """One trial on its own VirtualRobot (:func:`paperlib.orientation.runners.closed_loop`)."""
    robot = VirtualRobot(params, seed=seed)
    observer = None
    if scheme == "observer":
        observer = ThetaObserver(model, measurement_std=robot.params.heading_noise_rad,
                                 process_std=process_std)
    return closed_loop(robot, kp, ki, "predictor" if observer is not None else scheme,
                       horizon=horizon, model=model, setpoint=setpoint, duration=duration,
                       disturbance=disturbance, disturbance_time=disturbance_time, seed=seed,
                       observer=observer)


def robot_gain_sweep(kp_grid: ArrayLike, seeds: Sequence[int],
                     schemes: Sequence[str] = ("none", "predictor"),
                     horizons: Sequence[int | None] = (None,),
                     factors: Sequence[float] = (SIMC_INTEGRAL_FACTOR,),
                     params: RobotParams | None = None, model: RobotModel = PAPER_MODEL,
                     setpoint: float = paper.STEP_SETPOINT_RAD,
                     duration: float = paper.STEP_DURATION_S
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Set-point steps on the VirtualRobot over a grid of PI gains and predictor horizons.

    Every combination of scheme (with each horizon for the compensated
    schemes), ``Kp`` and SIMC integral factor runs on the robot for every
    seed (:func:`robot_trials`). Choosing the best row of this table uses the
    robot's own runs, which a fair tuning rule must not; that makes it a
    bound: no rule that picks from the same grid can do better on these runs.

    Parameters
    ----------
    kp_grid : array_like
        Proportional gains [u per rad], positive.
    seeds : sequence of int
        Camera-noise seeds of the robot.
    schemes : sequence of str
        Loops to sweep (``"none"``, ``"predictor"``, ``"smith"``).
    horizons : sequence of int or None
        Steps compensated by the predictor and the Smith predictor (None:
        ``Dm - 1``); a loop without compensation runs once, with horizon 0.
    factors : sequence of float
        SIMC integral factors: ``Ki = simc_integral_gain(Kp, integrating_gain(model), factor)``
        (4 is SIMC; a larger factor is a weaker integral action).
    params : paperlib.robot.RobotParams, optional
        The robot (default ``DEFAULT_PARAMS``).
    model : RobotModel
        The controller's model (eq. 5 by default).
    setpoint, duration : float
        Heading step [rad] and run length [s].

    Returns
    -------
    table : pandas.DataFrame
        One row per loop: ``scheme, horizon, factor, kp, ki``; over the seeds
        the median and the worst 5 % settling time (``settling_median``,
        ``settling_max`` [s], ``inf`` when a run has not settled by the end),
        ``rise_median`` [s], ``overshoot_max`` [%], ``iae_median`` and
        ``iae_max`` [rad s], the band-free ``itae_median`` [rad s^2] and
        ``time_to_90_median`` [s], and ``settled`` (every seed settled).
    trials : pandas.DataFrame
        The per-seed metrics of :func:`robot_trials`.
    """
    kp_grid = np.atleast_1d(np.asarray(kp_grid, dtype=float))
    if kp_grid.size == 0 or not (np.isfinite(kp_grid).all() and (kp_grid > 0).all()):
        raise ValueError("kp_grid must hold positive, finite gains [u per rad].")
    factors = [float(f) for f in np.atleast_1d(factors)]
    bad = sorted(set(schemes) - set(SCHEMES))
    if bad or not len(schemes):
        raise ValueError(f"schemes must be some of {list(SCHEMES)}, got {list(schemes)}.")
    if set(schemes) - {"none"} and not len(horizons):
        raise ValueError("horizons is empty; give at least one horizon (None for Dm - 1) for "
                         "the compensated schemes.")
    default_h = default_horizon(model.delay)
    loops = []
    for scheme in dict.fromkeys(schemes):
        hs = [0] if scheme == "none" else sorted({default_h if h is None else int(h)
                                                  for h in horizons})
        loops += [(scheme, h) for h in hs]
    gain = integrating_gain(model)
    rows = [{"scheme": sc, "horizon": h, "factor": f, "kp": kp,
             "ki": float(simc_integral_gain(kp, gain, f))}
            for (sc, h), f, kp in itertools.product(loops, factors, kp_grid)]
    gains = pd.DataFrame(rows)
    gains["label"] = gains.index.astype(str)         # one robot_trials label per loop
    trials, _ = _trials(gains, seeds, params, setpoint, duration, model, 0.0, None, PROCESS_STD,
                        keep_runs=False)
    trials["horizon"] = trials["horizon"].fillna(0).astype(int)
    by = trials.groupby("label", sort=False)
    table = gains.set_index("label").assign(
        settling_median=by["settling_time"].median(), settling_max=by["settling_time"].max(),
        rise_median=by["rise_time"].median(), overshoot_max=by["overshoot"].max(),
        iae_median=by["iae"].median(), iae_max=by["iae"].max(),
        itae_median=by["itae"].median(), time_to_90_median=by["time_to_90"].median())
    table["settled"] = np.isfinite(table["settling_max"])
    trials = trials.merge(gains[["label", "factor"]], on="label").drop(columns="label")
    return table.reset_index(drop=True), trials


def best_settling(table: pd.DataFrame, criterion: str = "settling_median") -> pd.DataFrame:
    """The loop of each scheme that settles fastest (median) on every seed.

    Parameters
    ----------
    table : pandas.DataFrame
        The ``table`` of :func:`robot_gain_sweep`.
    criterion : str
        The column to minimise among the loops that settle on every seed: the
        median 5 % settling time by default; ``"settling_max"`` (the worst
        seed), ``"iae_median"``, ``"itae_median"`` or ``"time_to_90_median"``
        restate the choice on a worst case or without the band.

    Returns
    -------
    pandas.DataFrame
        One row per scheme (in the table's order), indexed by ``scheme``: the
        row with the least ``criterion`` among those with ``settled``.

    Raises
    ------
    ValueError
        If a scheme has no row that settles on every seed.
    """
    needed = {"scheme", criterion, "settled"}
    if not isinstance(table, pd.DataFrame) or not needed <= set(table.columns):
        raise ValueError(f"table must be the table of robot_gain_sweep (columns {sorted(needed)}); "
                         "criterion must be one of its columns, e.g. 'settling_median'.")
    best = []
    for scheme, part in table.groupby("scheme", sort=False):
        ok = part[part["settled"]]
        if ok.empty:
            raise ValueError(f"no {scheme!r} loop of the sweep settles on every seed; widen "
                             "kp_grid towards smaller gains or lengthen the run.")
        best.append(ok.loc[ok[criterion].idxmin()])
    return pd.DataFrame(best).set_index("scheme")

