"""Closed orientation loops: one plant for the theta channel, the runners and their results.

:class:`ThetaPlant` is the theta line of eq. (4) for ``N`` cases at once:
the delay line of the commands, their quantisation by the transmitter
(:func:`paperlib.robot.quantise_command`), an input-side torque, an instant
output jump and the camera noise on the measurement
(:func:`paperlib.signals.gaussian_noise`). The batch runner
:func:`simulate_cases` steps it with ``N`` cases; :class:`ModelPlant` steps it
with one case (and adds the x and y lines), for :func:`closed_loop`. So a
case through either runner is the same arithmetic.

:func:`closed_loop` runs the control law of :mod:`paperlib.controller` on
a :class:`ModelPlant` or on the :class:`paperlib.robot.VirtualRobot`;
:func:`simulate_cases` runs a table of cases (:mod:`paperlib.cases`) and
returns a :class:`LoopBatch` whose ``metrics`` table has one row per case
and whose :meth:`LoopBatch.to_pandas` gives the recorded trajectories.
"""

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import paper
from .cases import controller_for_cases, perturbed_model, validate_cases
from .controller import InputHistory, make_controller
from .metrics import SETTLING_BAND, disturbance_metrics, step_metrics_batch
from .model import PAPER_MODEL, RobotModel
from .robot import quantise_command
from .rootlocus import schur_stable
from .signals import noise_keys, noise_pair
from .stability import characteristic_polynomial

__all__ = ["LoopBatch", "ModelPlant", "ThetaPlant", "case_closed_loop", "closed_loop",
           "simulate_cases", "theta_line_step"]


def theta_line_step(a1, a2, b1, b2, theta1, theta2, u1, u2):
    """The theta line of eq. (4): ``a1 theta_{k} + a2 theta_{k-1} + b1 u1 + b2 u2``.

    ``u1, u2`` are the commands that act now (sent ``D`` samples earlier)
    [command units]; arrays broadcast (one plant per case).
    """
    return a1 * theta1 + a2 * theta2 + b1 * u1 + b2 * u2


class ThetaPlant:
    """The theta line of eq. (4) for ``N`` cases, stepped one sample at a time.

    Parameters
    ----------
    a1, a2, b1, b2 : float
        The plant's theta-line coefficients (``b`` per command unit).
    delay : int or array_like of int
        True delay of every case [samples], >= 1; its size sets ``N``.
    weights : tuple of float
        ``(w1, w2)`` [command units per u]: they turn a torque in ``u`` units
        into wheel commands.
    noise_std : float or array_like
        White measurement noise on theta [rad], per case.
    seeds : int or array_like of int
        Noise seeds, per case (draw ``k`` of :func:`paperlib.signals.gaussian_noise`
        for sample ``k``).
    quantise : bool
        Round the commands to integers within the command limits, as the
        transmitter does (default off: a linear loop).
    """

    def __init__(self, a1, a2, b1, b2, delay, *, weights, noise_std=0.0, seeds=0,
                 quantise=False):
        self.a1, self.a2, self.b1, self.b2 = a1, a2, b1, b2
        self.delay = np.atleast_1d(np.asarray(delay)).astype(int)
        if (self.delay < 1).any():
            raise ValueError("the plant's delay must be a whole number of samples >= 1.")
        n = self.delay.size
        self.n_cases = n
        self.weights = tuple(weights)
        self.quantise = bool(quantise)
        noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float), (n,))
        seeds = np.broadcast_to(np.asarray(seeds), (n,))
        self._noisy = np.flatnonzero(noise_std > 0)
        self._all_noisy = self._noisy.size == n
        self._keys = noise_keys(seeds[self._noisy])
        self._noisy_std = noise_std[self._noisy]
        uniform = bool((self.delay == self.delay[0]).all())
        # one lag for every case when they share a delay: a row of the history, no gather
        self._lag = int(self.delay[0]) if uniform else np.r_[self.delay, self.delay]
        self.reset()

    def reset(self, theta=0.0):
        """At rest at heading ``theta`` [rad] with no past commands; sample 0."""
        n = self.n_cases
        self.k = 0
        self.theta = np.full(n, float(theta))
        self.theta_prev = self.theta.copy()
        self.commands = (np.zeros(n), np.zeros(n))
        self._inputs = InputHistory(int(self.delay.max()), 2 * n)
        self._pair = None

    def measure(self):
        """The measured heading at the present sample [rad]: the true one plus camera noise."""
        if not self._noisy.size:
            return self.theta
        k = self.k
        if self._pair is None or self._pair[0] != k // 2:
            self._pair = (k // 2, noise_pair(self._keys, k // 2))
        draw = self._noisy_std * self._pair[1][k % 2]
        if self._all_noisy:
            return self.theta + draw
        measured = self.theta.copy()
        measured[self._noisy] += draw
        return measured

    def step(self, u1, u2, torque=None, jump=None):
        """Send the commands of this sample and advance to the next one.

        Parameters
        ----------
        u1, u2 : array_like
            Commands sent now [command units], per case; they act ``delay``
            samples later.
        torque : array_like, optional
            Input-side disturbance in ``u`` units acting at once (adds
            ``w1 torque, w2 torque`` to the commands acting now).
        jump : array_like, optional
            Instant change of the heading [rad] at the next sample, velocity
            unchanged.

        Returns
        -------
        numpy.ndarray
            The true heading at the next sample [rad]. ``commands`` holds the
            (quantised) commands that acted, valid until the next step.
        """
        n = self.n_cases
        self._inputs.push(np.concatenate((np.broadcast_to(u1, (n,)),
                                          np.broadcast_to(u2, (n,)))))
        acting = self._inputs.lag(self._lag)
        u1d, u2d = acting[:n], acting[n:]
        if self.quantise:
            u1d, u2d = quantise_command(u1d), quantise_command(u2d)
        self.commands = (u1d, u2d)
        if torque is not None:
            w1, w2 = self.weights
            u1d, u2d = u1d + w1 * torque, u2d + w2 * torque
        new = theta_line_step(self.a1, self.a2, self.b1, self.b2, self.theta, self.theta_prev,
                              u1d, u2d)
        if jump is None:
            self.theta, self.theta_prev = new, self.theta
        else:
            self.theta, self.theta_prev = new + jump, self.theta + jump
        self.k += 1
        return self.theta


class ModelPlant:
    """A :class:`RobotModel` run one sample at a time, with the robot's ``reset``/``step``.

    Its theta line is a one-case :class:`ThetaPlant` (the plant of the batch
    runner); the x and y lines follow eq. (4) with the commands that acted.

    Parameters
    ----------
    model : RobotModel
        The plant. Its three lines are simulated (x and y with the theta of
        the previous sample, as in eq. 4).
    delay : int, optional
        True delay [samples]; default ``model.delay`` (set it apart from the
        controller's model for mismatch studies).
    noise_std : float
        Standard deviation of white measurement noise on theta [rad]
        (:func:`paperlib.signals.gaussian_noise`, draw ``k`` for sample ``k``).
    seed : int
        Seed of that noise.
    quantise : bool
        Round the commands to integers and saturate them to the command
        limits, as the transmitter does. Default False so that the loop stays
        linear (the analysis and :func:`simulate_cases` assume it).
    weights : tuple of float, optional
        ``(w1, w2)`` that convert a disturbance in ``u`` units into wheel
        commands; default ``model.theta_input_weights()``.
    """

    def __init__(self, model, delay=None, noise_std=0.0, seed=0, quantise=False, weights=None):
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        delay = model.delay if delay is None else delay
        if int(delay) != delay or delay < 1:
            raise ValueError(f"delay must be a whole number of samples >= 1, got {delay!r}.")
        if not (np.isfinite(noise_std) and noise_std >= 0):
            raise ValueError(f"noise_std must be >= 0 rad, got {noise_std!r}.")
        self.model = model
        self.delay = int(delay)
        self.noise_std = float(noise_std)
        self.seed = int(seed)
        self.quantise = bool(quantise)
        self.weights = model.theta_input_weights() if weights is None else tuple(weights)
        self.dt = model.dt
        self.reset()

    def reset(self, initial=None, seed=None):
        """At rest at ``initial`` (``x, y`` [px], ``theta`` [rad]; default 0); returns sample 0."""
        start = {"x": 0.0, "y": 0.0, "theta": 0.0}
        if initial is not None:
            unknown = set(initial) - set(start)
            if unknown:
                raise ValueError(f"initial has unknown keys {sorted(unknown)}; "
                                 "use 'x', 'y' and 'theta'.")
            start.update({k: float(v) for k, v in dict(initial).items()})
        if seed is not None:
            self.seed = int(seed)
        a1, a2, b1, b2 = (float(v) for v in self.model.coefficients["theta"])
        self._theta = ThetaPlant(a1, a2, b1, b2, self.delay, weights=self.weights,
                                 noise_std=self.noise_std, seeds=self.seed,
                                 quantise=self.quantise)
        self._theta.reset(start["theta"])
        self._state = {c: [start[c], start[c]] for c in ("x", "y")}   # [now, previous]
        return self._measure()

    @property
    def k(self):
        """Samples since the last reset."""
        return self._theta.k

    def true_values(self):
        """The noiseless state now as a tuple ``(x, y, theta)`` [px, px, rad]."""
        return self._state["x"][0], self._state["y"][0], float(self._theta.theta[0])

    def true_pose(self):
        """The noiseless state now: ``x, y`` [px], ``theta`` [rad] (as the robot's)."""
        return pd.Series(self.true_values(), index=["x", "y", "theta"], dtype=float)

    def _values(self):
        return self._state["x"][0], self._state["y"][0], float(self._theta.measure()[0])

    def _measure(self):
        return pd.Series(self._values(), index=["x", "y", "theta"], dtype=float)

    def step_values(self, u1, u2, torque=0.0, heading_jump=0.0):
        """:meth:`step` returning a plain tuple ``(x, y, theta)`` (no pandas, for loops)."""
        theta_now = float(self._theta.theta[0])
        with np.errstate(invalid="ignore", over="ignore"):     # a diverging loop: NaN, not error
            self._theta.step(float(u1), float(u2), torque, heading_jump)
            u1d, u2d = (float(v[0]) for v in self._theta.commands)
            coef = self.model.coefficients
            s = self._state
            for c in ("x", "y"):
                a1, a2, b1, b2 = coef[c]
                factor = np.cos(theta_now) if c == "x" else np.sin(theta_now)
                s[c] = [a1 * s[c][0] + a2 * s[c][1] + (b1 * u1d + b2 * u2d) * factor, s[c][0]]
        return self._values()

    def step(self, u1, u2, torque=0.0, heading_jump=0.0):
        """Apply the commands of this sample; return the measurement at the next one.

        Parameters
        ----------
        u1, u2 : float
            Commands [command units]; they act ``delay`` samples later.
        torque : float
            Disturbance on the heading in ``u`` units, acting at once: it adds
            ``w1 torque`` and ``w2 torque`` to the commands that act on the
            theta line now (a push on the robot, not through the link).
        heading_jump : float
            Instant change of the heading at the next sample [rad], velocity
            unchanged (both stored thetas are shifted).

        Returns
        -------
        pandas.Series
            ``x, y`` [px], ``theta`` [rad] at the next sample.
        """
        return pd.Series(self.step_values(u1, u2, torque, heading_jump),
                         index=["x", "y", "theta"], dtype=float)


def _steps(duration, dt):
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive time in seconds, got {duration!r}.")
    n = int(round(duration / dt))
    if n < 2:
        raise ValueError(f"duration {duration} s is shorter than two samples of {dt} s.")
    return n


def closed_loop(plant, kp, ki, scheme="none", *, horizon=None, model=None, weights=None,
                setpoint=paper.STEP_SETPOINT_RAD, duration=paper.STEP_DURATION_S,
                disturbance=0.0, disturbance_time=None, output_step=0.0,
                output_step_time=None, command_limits=(paper.COMMAND_MIN, paper.COMMAND_MAX),
                initial=None, seed=None, observer=None):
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
        Steps compensated; default ``Dm - 1`` (see :mod:`paperlib.controller`).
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
    observer : paperlib.observer.ThetaObserver, optional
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
    n = _steps(duration, dt)
    t = np.arange(n) * dt
    k_dist = _sample_at(disturbance_time, duration, dt)
    k_jump = _sample_at(output_step_time, duration, dt)
    if observer is not None and scheme != "predictor":
        raise ValueError("an observer replaces the predictor's raw start: use it with "
                         "scheme='predictor'.")
    controller = make_controller(model, kp, ki, "none" if observer is not None else scheme,
                                 horizon=horizon, weights=weights, command_limits=command_limits)
    obs_horizon = None
    if observer is not None:
        obs_horizon = model.delay - 1 if horizon is None else int(horizon)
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
            return tuple(plant.step(u1, u2, torque=torque, **extra)[list(_POSE)])
    if callable(getattr(plant, "true_values", None)):
        def true_theta():
            return plant.true_values()[2]
    elif callable(getattr(plant, "true_pose", None)):
        def true_theta():
            return float(plant.true_pose()["theta"])
    else:
        def true_theta():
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


def _sample_at(time, duration, dt):
    """First sample index at or after ``time`` [s] (default half the duration)."""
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
    theta_true : numpy.ndarray
        The plant's heading [rad], ``(n, N)``.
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

    def trajectories(self):
        """The recorded arrays as a dict: ``t`` and every ``(n, N)`` array that was recorded."""
        out = {"t": self.t, "theta_true": self.theta_true}
        for name in ("theta", "theta_fed", "u"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out

    def to_pandas(self):
        """The trajectories as one long table: ``case, t`` and the recorded signals."""
        arrays = self.trajectories()
        n, n_cases = self.theta_true.shape
        table = {"case": np.repeat(np.arange(n_cases), n), "t": np.tile(self.t, n_cases)}
        for name, values in arrays.items():
            if name != "t":
                table[name] = values.T.reshape(-1)
        return pd.DataFrame(table)


def simulate_cases(model, cases, *, duration=paper.STEP_DURATION_S,
                   setpoint=paper.STEP_SETPOINT_RAD, quantise=False, record=False,
                   band=SETTLING_BAND):
    """Closed-loop set-point steps of many cases at once, with their metrics.

    A loop over time, arrays over the cases: the control law is one
    :class:`paperlib.controller.LoopController` over every case, the plant one
    :class:`ThetaPlant`.

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); the controller's model of each case is
        :func:`paperlib.cases.perturbed_model` of it.
    cases : pandas.DataFrame
        One row per case, columns :data:`paperlib.cases.CASE_COLUMNS` (+ optional
        :data:`paperlib.cases.OPTIONAL_COLUMNS`), e.g. from
        :func:`paperlib.cases.make_cases`.
    duration : float
        Run length [s]; ``round(duration / dt)`` samples.
    setpoint : float
        Heading set-point [rad] from sample 0 on.
    quantise : bool
        Round the wheel commands to integers within the command limits, as
        the robot's transmitter does; default off (a linear loop).
    record : bool
        Also keep the measured heading, the fed-back value and ``u`` of every case.
    band : float
        Settling band of the metrics (fraction of the step).

    Returns
    -------
    LoopBatch
        ``metrics``: the cases followed by ``stable`` (the unsaturated linear
        closed loop has every pole strictly inside the unit circle:
        :func:`paperlib.stability.characteristic_polynomial` and
        :func:`paperlib.rootlocus.schur_stable`), ``settled`` (finite
        settling time), and the step metrics of the plant's actual heading
        (``theta_true``, without the measurement noise;
        :func:`paperlib.metrics.step_metrics_batch`, on the samples before a
        case's disturbance or output step), ``iae_total`` [rad s] over the
        whole run; when some case has a disturbance, also ``peak_deviation``,
        ``recovery_time`` and ``iae_disturbance``
        (:func:`paperlib.metrics.disturbance_metrics`; NaN for undisturbed
        cases). The trajectories are its other fields.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    clean = validate_cases(cases, duration)
    n_cases = len(clean)
    dt = model.dt
    n = _steps(duration, dt)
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
    any_dist, any_jump = bool(disturbance.any()), bool(jump.any())
    actual = np.empty((n, n_cases))
    if record:
        measured = np.empty((n, n_cases))
        fed_rec = np.empty((n, n_cases))
        u_rec = np.empty((n, n_cases))
    torque = step = None
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n):
            meas = plant.measure()
            actual[k] = plant.theta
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
        total = np.abs(setpoint - actual).sum(axis=0) * dt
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
    return LoopBatch(result, t, actual)


def case_closed_loop(model, case, *, duration=paper.STEP_DURATION_S,
                     setpoint=paper.STEP_SETPOINT_RAD, quantise=False):
    """One case through :func:`closed_loop` (the reference for a batch).

    Parameters
    ----------
    model : RobotModel
        The plant.
    case : mapping or pandas.Series
        One row of a ``cases`` table.
    duration, setpoint : float
        As in :func:`simulate_cases` [s], [rad].
    quantise : bool
        Quantised commands (:class:`ModelPlant`).

    Returns
    -------
    pandas.DataFrame
        The :func:`closed_loop` trajectories.
    """
    row = validate_cases(pd.DataFrame([dict(case)]), duration).iloc[0]
    plant = ModelPlant(model, delay=int(row["true_delay"]), noise_std=row["noise_std"],
                           seed=int(row["seed"]), quantise=quantise)
    controller_model = perturbed_model(model, row["gain_error"], row["pole_error"],
                                       int(row["predictor_delay"]))
    horizon = int(row["horizon"]) if row["scheme"] != "none" else None
    return closed_loop(
        plant, row["kp"], row["ki"], row["scheme"], horizon=horizon, model=controller_model,
        weights=model.theta_input_weights(), setpoint=setpoint, duration=duration,
        disturbance=row["disturbance"], disturbance_time=row["disturbance_time"],
        output_step=row["output_step"], output_step_time=row["output_step_time"])
