"""Closed orientation loops: the runners and their results.

:func:`closed_loop` runs the control law of :mod:`paperlib.orientation.controller` on
a :class:`~paperlib.orientation.plants.ModelPlant` or on the
:class:`paperlib.robot.VirtualRobot`, one sample at a time;
:func:`simulate_cases` runs a table of cases (:mod:`paperlib.orientation.cases`) on one
:class:`~paperlib.orientation.plants.ThetaPlant` of ``N`` cases and returns a
:class:`LoopBatch` whose ``metrics`` table has one row per case and whose
:meth:`LoopBatch.to_pandas` gives the recorded trajectories. The plants live
in :mod:`paperlib.orientation.plants`; many loops on the robot at
once run on a fleet (:func:`paperlib.orientation.fleet_runner.fleet_closed_loop`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from .. import paper
from ..batches import MEMORY_BUDGET, available_memory, check_workers, chunk_sizes, run_chunks
from ..batches import progress as progress_bar
from ..model import PAPER_MODEL, RobotModel
from ..prediction import default_horizon
from .cases import controller_for_cases, validate_cases
from .controller import make_controller
from .metrics import SETTLING_BAND, disturbance_metrics, step_metrics_batch
from .plants import ModelPlant, ThetaPlant
from .stability import characteristic_polynomial, schur_stable

__all__ = ["BYTES_PER_CASE", "BYTES_PER_CASE_SAMPLE", "LoopBatch", "RECORD_ARRAYS",
           "SECONDS_PER_CASE_SAMPLE", "closed_loop", "first_sample_at", "sample_count",
           "simulate_cases"]

#: Working memory of one case of a :func:`simulate_cases` chunk [bytes]: per sample
#: (the heading kept for the metrics and the metrics' temporaries) and per case (the
#: controller's input history, the plant's, the noise keys and the metrics' rows).
BYTES_PER_CASE_SAMPLE = 12
BYTES_PER_CASE = 2048

#: Arrays of ``(samples, cases)`` floats that ``record=True`` keeps.
RECORD_ARRAYS = 4

#: Time of one case-sample of :func:`simulate_cases` on one core [s], for the choice
#: of workers and of a progress bar (about 85 us per 15 s case on the project's machine).
SECONDS_PER_CASE_SAMPLE = 0.15e-6


def sample_count(duration: float, dt: float) -> int:
    """Samples of a run of ``duration`` at period ``dt``: ``round(duration / dt)``, at least two.

    Parameters
    ----------
    duration : float
        Length of the run [s], finite and positive.
    dt : float
        Sample period [s].

    Returns
    -------
    int
        The number of samples (556 for 15 s at 27 ms).

    Raises
    ------
    ValueError
        ``duration`` is not a positive time, or is shorter than two samples.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive time in seconds, got {duration!r}.")
    n = int(round(duration / dt))
    if n < 2:
        raise ValueError(f"duration {duration} s is shorter than two samples of {dt} s.")
    return n


def closed_loop(plant: Any, kp: float, ki: float, scheme: str = "none", *,
                horizon: int | None = None, model: RobotModel | None = None,
                weights: tuple[float, float] | None = None,
                setpoint: float = paper.STEP_SETPOINT_RAD,
                duration: float = paper.STEP_DURATION_S, disturbance: float = 0.0,
                disturbance_time: float | None = None, output_step: float = 0.0,
                output_step_time: float | None = None,
                command_limits: tuple[float, float] | None = (paper.COMMAND_MIN,
                                                               paper.COMMAND_MAX),
                initial: Mapping[str, float] | None = None, seed: int | None = None,
                observer: Any = None) -> pd.DataFrame:
    """Run the orientation loop on a plant: a set-point step and optional disturbances.

    Parameters
    ----------
    plant : ModelPlant or paperlib.robot.VirtualRobot
        Anything with ``reset(initial, seed) -> Series[x, y, theta]``,
        ``step(u1, u2, torque=...) -> Series`` and ``dt`` [s].
    kp, ki : float
        PI gains [u per rad] and [u per rad per sample].
    scheme : str
        ``"none"``, ``"predictor"`` (Fig. 8) or ``"smith"``.
    horizon : int, optional
        Steps compensated; default ``Dm - 1`` (see :mod:`paperlib.orientation.controller`).
    model : RobotModel, optional
        The controller's model (predictor, Smith predictor, input weights);
        default the plant's model for a :class:`ModelPlant`, else ``PAPER_MODEL``.
    weights : tuple of float, optional
        ``(w1, w2)``; default ``model.theta_input_weights()``.
    setpoint : float
        Heading set-point from sample 0 on [rad].
    duration : float
        Length of the run [s]; ``round(duration / dt)`` samples (556 for 15 s).
    disturbance : float
        Step of the disturbance torque from ``disturbance_time`` on, passed to
        ``plant.step(..., torque=...)``: in ``u`` units for a
        :class:`ModelPlant` (equivalent to that much extra ``u`` acting at
        once), in N m for the VirtualRobot.
    disturbance_time : float, optional
        Start of the disturbance [s]; default half the duration.
    output_step : float
        Instant jump of the heading [rad] at ``output_step_time`` (ModelPlant only).
    output_step_time : float, optional
        Time of the jump [s]; default half the duration.
    command_limits : tuple or None
        Command range of the anti-windup; None for an unsaturated PI.
    initial : mapping, optional
        Initial pose passed to ``plant.reset``.
    seed : int, optional
        Noise seed passed to ``plant.reset`` (the plant's own when omitted).
    observer : paperlib.prediction.ThetaObserver, optional
        With ``scheme="predictor"``: the prediction starts from the observer's
        filtered state instead of the raw measurements (the PI acts on
        ``observer.predict(horizon)``); ``attrs["scheme"]`` is ``"observer"``.

    Returns
    -------
    pandas.DataFrame
        Columns ``t, setpoint, theta`` (measured), ``theta_fed`` (what the PI
        saw), ``u, u1, u2`` (commands sent at sample k), ``disturbance``, ``x, y``
        (measured) and ``theta_true`` (the plant's actual heading at sample k,
        from ``plant.true_pose()``, NaN if the plant has none; on the robot it
        leads the measurement by the camera latency). ``attrs`` hold the gains
        and the scheme.

    Notes
    -----
    Which disturbance shows the difference between the two compensators:
    an input-side push (``disturbance``) changes the measured *velocity*;
    the model-based predictor restarts from the measurement every sample and
    extrapolates that velocity over the horizon, while the Smith predictor
    adds to the measurement only the model's response to the recent inputs,
    so it acts on the push one dead time later. On eq. (5) with ``Kp = 0.1``,
    ``Ki = 0.004``, a 0.01 u step at 5 s peaks at 0.38 rad with the predictor
    and 0.42 rad with the Smith predictor (IAE 2.7 against 3.2 rad s). Neither
    rejects a *constant* load on this integrating plant: the model, unaware of
    the load, predicts a turn the robot does not make, leaving an offset of
    about 26 delta rad (predictor) and 32 delta rad (Smith) for ``D = 8``,
    ``h = 7``, where the plain PI returns to the set-point. An output jump
    (``output_step``) changes no velocity, and the two respond alike (the
    predictor with a one-sample spike).
    """
    if model is None:
        model = plant.model if isinstance(plant, ModelPlant) else PAPER_MODEL
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    for name in ("reset", "step"):
        if not callable(getattr(plant, name, None)):
            raise ValueError(f"plant has no {name}() method; give a ModelPlant or a "
                             "VirtualRobot.")
    if output_step and not isinstance(plant, ModelPlant):
        raise ValueError("output_step needs a ModelPlant; the robot takes only a torque "
                         "(use disturbance).")
    if not np.isfinite([kp, ki, setpoint, disturbance, output_step]).all():
        raise ValueError("kp, ki, setpoint and the disturbances must be finite.")
    weights = model.theta_input_weights() if weights is None else tuple(weights)
    dt = float(plant.dt)
    n = sample_count(duration, dt)
    t = np.arange(n) * dt
    k_dist = first_sample_at(disturbance_time, duration, dt)
    k_jump = first_sample_at(output_step_time, duration, dt)
    if observer is not None and scheme != "predictor":
        raise ValueError("an observer replaces the predictor's raw start: use it with "
                         "scheme='predictor'.")
    controller = make_controller(model, kp, ki, "none" if observer is not None else scheme,
                                 horizon=horizon, weights=weights, command_limits=command_limits)
    obs_horizon = None
    if observer is not None:
        obs_horizon = default_horizon(model.delay) if horizon is None else int(horizon)
        observer.reset()
    rec = np.empty((n, 9))
    measurement = tuple(plant.reset(initial=initial, seed=seed)[list(_POSE)])
    with np.errstate(over="ignore", invalid="ignore"):     # an unstable loop may diverge
        _run(plant, controller, rec, measurement, n, setpoint, weights, disturbance, k_dist,
             output_step, k_jump, observer, obs_horizon)
    df = pd.DataFrame(rec, columns=["theta", "theta_fed", "u", "u1", "u2", "disturbance",
                                    "x", "y", "theta_true"])
    df.insert(0, "setpoint", float(setpoint))
    df.insert(0, "t", t)
    df.attrs.update(kp=float(kp), ki=float(ki),
                    scheme="observer" if observer is not None else scheme,
                    horizon=int(controller.horizon[0]) if observer is None else obs_horizon,
                    delay=int(controller.delay[0]))
    return df


_POSE = ("x", "y", "theta")


def _plant_calls(plant):
    """``(step, true_theta)`` of a plant as functions of plain floats.

    ``step(u1, u2, torque) -> (x, y, theta)``; ``true_theta() -> float`` (NaN
    when the plant has no ``true_pose``). Uses the robot's Series-free
    ``step_values`` and ``true_values`` when it has them.
    """
    if callable(getattr(plant, "step_values", None)):
        step = plant.step_values
    else:
        def step(u1, u2, torque, **extra):
            """``plant.step`` with its Series turned into a tuple.

            Parameters
            ----------
            u1, u2 : float
                Commands [command units].
            torque : float
                Input-side disturbance [u].
            **extra
                Further keywords of ``plant.step`` (e.g. ``heading_jump`` [rad]).

            Returns
            -------
            x, y, theta : float
                The measurement at the next sample: ``x, y`` [px], ``theta`` [rad].
            """
            return tuple(plant.step(u1, u2, torque=torque, **extra)[list(_POSE)])
    if callable(getattr(plant, "true_values", None)):
        def true_theta():
            """The plant's true heading now, from ``true_values``.

            Returns
            -------
            float
                ``theta`` [rad].
            """
            return plant.true_values()[2]
    elif callable(getattr(plant, "true_pose", None)):
        def true_theta():
            """The plant's true heading now, from ``true_pose``.

            Returns
            -------
            float
                ``theta`` [rad].
            """
            return float(plant.true_pose()["theta"])
    else:
        def true_theta():
            """No true heading available.

            Returns
            -------
            float
                Always NaN.
            """
            return np.nan
    return step, true_theta


def _run(plant, controller, rec, measurement, n, setpoint, weights, disturbance, k_dist,
         output_step, k_jump, observer=None, obs_horizon=None):
    """The sample loop of :func:`closed_loop` (fills ``rec`` in place)."""
    w1, w2 = weights
    step, true_theta = _plant_calls(plant)
    for k in range(n):
        x, y, theta = measurement
        if observer is None:
            u, fed = controller.update(setpoint, theta)
        else:
            observer.update(theta)
            u, fed = controller.update(setpoint, observer.predict(obs_horizon))
            observer.push(float(u[0]))
        u = float(u[0])
        torque = disturbance if k >= k_dist else 0.0
        rec[k] = (theta, float(fed[0]), u, w1 * u, w2 * u, torque, x, y, true_theta())
        if k == n - 1:
            break
        if output_step:
            jump = output_step if k + 1 == k_jump else 0.0
            measurement = step(w1 * u, w2 * u, torque, heading_jump=jump)
        else:
            measurement = step(w1 * u, w2 * u, torque)


def first_sample_at(time: float | None, duration: float, dt: float) -> int:
    """Index of the first sample at or after ``time``: when a disturbance starts.

    Parameters
    ----------
    time : float or None
        Time of the event [s], >= 0; None for half the run.
    duration : float
        Length of the run [s] (for the default).
    dt : float
        Sample period [s].

    Returns
    -------
    int
        ``ceil(time / dt)`` (with a 1e-9 tolerance for a time on a sample).
    """
    time = duration / 2 if time is None else time
    if not (np.isfinite(time) and time >= 0):
        raise ValueError(f"disturbance and output-step times must be >= 0 s, got {time!r}.")
    return int(math.ceil(time / dt - 1e-9))


@dataclass(frozen=True)
class LoopBatch:
    """The result of :func:`simulate_cases`.

    Unpacks as ``metrics, trajectories`` (``metrics, traj = simulate_cases(...)``).

    Attributes
    ----------
    metrics : pandas.DataFrame
        One row per case: the cases and their metrics (see :func:`simulate_cases`).
    t : numpy.ndarray
        Sample times [s], ``(n,)``.
    theta_true : numpy.ndarray or None
        The plant's heading [rad], ``(n, N)``; recorded with ``record=True``,
        else None (the metrics alone, computed chunk by chunk).
    theta, theta_fed, u : numpy.ndarray or None
        Measured heading [rad], what the PI was fed [rad] and the control
        signal [u], ``(n, N)``; recorded with ``record=True``, else None.
    """

    metrics: pd.DataFrame
    t: np.ndarray
    theta_true: np.ndarray
    theta: np.ndarray = None
    theta_fed: np.ndarray = None
    u: np.ndarray = None

    def __iter__(self):
        return iter((self.metrics, self.trajectories()))

    def trajectories(self) -> dict[str, np.ndarray]:
        """The recorded arrays as a dict: ``t`` and every ``(n, N)`` array that was recorded.

        Returns
        -------
        dict of str to numpy.ndarray
            ``t`` [s] (shape ``(n,)``), then ``theta_true``, ``theta``,
            ``theta_fed`` [rad] and ``u`` [u] when recorded (not copies).
        """
        out = {"t": self.t}
        for name in ("theta_true", "theta", "theta_fed", "u"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out

    def to_pandas(self) -> pd.DataFrame:
        """The trajectories as one long table: ``case, t`` and the recorded signals.

        Returns
        -------
        pandas.DataFrame
            ``n * N`` rows, case by case: ``case`` (int), ``t`` [s] and the arrays of
            :meth:`trajectories`.
        """
        if self.theta_true is None:
            raise ValueError("no trajectories were recorded; run simulate_cases with "
                             "record=True.")
        arrays = self.trajectories()
        n, n_cases = self.theta_true.shape
        table = {"case": np.repeat(np.arange(n_cases), n), "t": np.tile(self.t, n_cases)}
        for name, values in arrays.items():
            if name != "t":
                table[name] = values.T.reshape(-1)
        return pd.DataFrame(table)


def simulate_cases(model: RobotModel, cases: pd.DataFrame, *,
                   duration: float = paper.STEP_DURATION_S,
                   setpoint: float = paper.STEP_SETPOINT_RAD, quantise: bool = False,
                   record: bool = False, band: float = SETTLING_BAND,
                   memory_budget: float = MEMORY_BUDGET, workers: int | None = None,
                   progress: bool | None = None) -> LoopBatch:
    """Closed-loop set-point steps of many cases at once, with their metrics.

    A loop over time, arrays over the cases: the control law is one
    :class:`paperlib.orientation.controller.LoopController` over every case, the plant one
    :class:`ThetaPlant`. Without ``record`` the cases run in chunks sized from
    ``memory_budget`` and only their metrics are kept, so the memory stays flat
    however many cases there are; the metrics are the same, bit for bit,
    whatever the chunks and the workers.

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); the controller's model of each case is
        :func:`paperlib.orientation.cases.perturbed_model` of it.
    cases : pandas.DataFrame
        One row per case, columns :data:`paperlib.orientation.cases.CASE_COLUMNS` (+ optional
        :data:`paperlib.orientation.cases.OPTIONAL_COLUMNS`), e.g. from
        :func:`paperlib.orientation.cases.make_cases`.
    duration : float
        Run length [s]; ``round(duration / dt)`` samples.
    setpoint : float
        Heading set-point [rad] from sample 0 on.
    quantise : bool
        Round the wheel commands to integers within the command limits, as
        the robot's transmitter does; default off (a linear loop).
    record : bool
        Keep the trajectories of every case (the plant's heading, the measured
        heading, the fed-back value and ``u``), all in one batch; a request that
        needs more memory than the machine has is refused with the figure.
    band : float
        Settling band of the metrics (fraction of the step).
    memory_budget : float
        Working memory of the chunks without ``record`` [bytes], the total over
        this process and its workers (default
        :data:`paperlib.batches.MEMORY_BUDGET`, 128 MiB).
    workers : int, optional
        Worker processes for the chunks (1: this process only). Default: every
        core when the sweep is expected to take long enough to pay for starting
        them (:func:`paperlib.batches.default_workers`), else 1.
    progress : bool, optional
        Show a progress bar over the cases; default: when the sweep is expected
        to take more than a few seconds and ``PAPERLIB_PROGRESS`` is not ``0``
        (:func:`paperlib.batches.progress_enabled`).

    Returns
    -------
    LoopBatch
        ``metrics``: the cases followed by ``stable`` (the unsaturated linear
        closed loop has every pole strictly inside the unit circle:
        :func:`paperlib.orientation.stability.characteristic_polynomial` and
        :func:`paperlib.orientation.stability.schur_stable`), ``settled`` (finite
        settling time), and the step metrics of the plant's actual heading
        (``theta_true``, without the measurement noise;
        :func:`paperlib.orientation.metrics.step_metrics_batch`, on the samples before a
        case's disturbance or output step), ``iae_total`` [rad s] over the
        whole run; when some case has a disturbance, also ``peak_deviation``,
        ``recovery_time`` and ``iae_disturbance``
        (:func:`paperlib.orientation.metrics.disturbance_metrics`; NaN for undisturbed
        cases). With ``record`` the trajectories are its other fields; without,
        they are None.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    clean = validate_cases(cases, duration)
    n_cases = len(clean)
    n = sample_count(duration, model.dt)
    t = np.arange(n) * model.dt
    events = (bool((clean["disturbance"] != 0).any()), bool((clean["output_step"] != 0).any()))
    options = (duration, setpoint, quantise, band, events)
    if record:
        need = n_cases * n * 8 * RECORD_ARRAYS
        available = available_memory()
        if need > available:
            raise ValueError(
                f"record=True keeps {RECORD_ARRAYS} arrays of {n} samples x {n_cases} cases: "
                f"{need / 1e9:.1f} GB, more than the {available / 1e9:.1f} GB this machine has "
                "free; run without record (metrics only, in chunks) or record fewer cases.")
        return _simulate_block(model, clean, *options, record=True)
    expected = n_cases * n * SECONDS_PER_CASE_SAMPLE
    workers = check_workers(workers, expected)
    sizes = chunk_sizes(n_cases, n * BYTES_PER_CASE_SAMPLE + BYTES_PER_CASE,
                        memory_budget, workers)
    starts = np.r_[0, np.cumsum(sizes)]
    chunks = ((model, clean.iloc[a:b].reset_index(drop=True), *options)
              for a, b in zip(starts[:-1], starts[1:], strict=True))
    with progress_bar(n_cases, "closed loops", expected / workers, unit="case",
                      show=progress) as bar:
        parts = run_chunks(_simulate_metrics, chunks, len(sizes), workers=workers, bar=bar,
                           steps=sizes)
    for name in list(parts[0]):          # the cases' table gets the metrics' columns,
        clean[name] = np.concatenate([part.pop(name) for part in parts])   # freed as joined
    return LoopBatch(clean, t, None)


def _simulate_metrics(model, clean, duration, setpoint, quantise, band, events):
    """The metric columns of one chunk of cases (a worker's task): ``{name: array}``."""
    result = _simulate_block(model, clean, duration, setpoint, quantise, band, events,
                             record=False).metrics
    return {name: result[name].to_numpy() for name in result.columns[len(clean.columns):]}


def _simulate_block(model, clean, duration, setpoint, quantise, band, events, *, record):
    """:func:`simulate_cases` of validated cases in one batch."""
    n_cases = len(clean)
    dt = model.dt
    n = sample_count(duration, dt)
    t = np.arange(n) * dt
    controller, (a1, a2, b1, b2), (w1, w2) = controller_for_cases(model, clean)
    delay = clean["true_delay"].to_numpy()
    plant = ThetaPlant(a1, a2, b1, b2, delay, weights=(w1, w2),
                       noise_std=clean["noise_std"].to_numpy(float),
                       seeds=clean["seed"].to_numpy(), quantise=quantise)
    disturbance = clean["disturbance"].to_numpy(float)
    k_dist = np.ceil(clean["disturbance_time"].to_numpy(float) / dt - 1e-9).astype(int)
    jump = clean["output_step"].to_numpy(float)
    k_jump = np.ceil(clean["output_step_time"].to_numpy(float) / dt - 1e-9).astype(int)
    any_dist, any_jump = events           # of every case of the sweep, not of this chunk
    actual = np.empty((n, n_cases))
    if record:
        measured = np.empty((n, n_cases))
        fed_rec = np.empty((n, n_cases))
        u_rec = np.empty((n, n_cases))
    torque = step = None
    with np.errstate(over="ignore", invalid="ignore"):
        total = np.zeros(n_cases)           # sum_k |r - theta_k|, in the order numpy sums
        for k in range(n):
            meas = plant.measure()
            actual[k] = plant.theta
            total += np.abs(setpoint - plant.theta)
            u, fed = controller.update(setpoint, meas)
            if record:
                measured[k], fed_rec[k], u_rec[k] = meas, fed, u
            if k == n - 1:
                break
            if any_dist:
                torque = np.where(k >= k_dist, disturbance, 0.0)
            if any_jump:
                step = np.where(k + 1 == k_jump, jump, 0.0)
            plant.step(w1 * u, w2 * u, torque, step)
    poly = characteristic_polynomial(controller, a1, a2, b1 * w1 + b2 * w2, delay)
    has_dist, has_jump = disturbance != 0, jump != 0
    start = np.where(has_dist, clean["disturbance_time"], np.inf)
    start = np.minimum(start, np.where(has_jump, clean["output_step_time"], np.inf))
    metrics = step_metrics_batch(t, actual, setpoint, end=start, band=band)
    result = clean.copy()
    result["stable"] = schur_stable(poly)
    result["settled"] = np.isfinite(metrics["settling_time"].to_numpy())
    result = pd.concat([result, metrics], axis=1)
    with np.errstate(invalid="ignore", over="ignore"):
        total = total * dt
    result["iae_total"] = np.where(np.isfinite(total), total, np.inf)
    if any_dist or any_jump:
        disturbed = np.isfinite(start)
        dm = disturbance_metrics(t, actual, setpoint, np.where(disturbed, start, t[0]),
                                 band=band)
        for name, column in (("peak_deviation", "peak_deviation"),
                             ("recovery_time", "recovery_time"), ("iae", "iae_disturbance")):
            result[column] = np.where(disturbed, dm[name].to_numpy(), np.nan)
    if record:
        return LoopBatch(result, t, actual, measured, fed_rec, u_rec)
    return LoopBatch(result, t, None)
