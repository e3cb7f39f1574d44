"""Closed orientation loops on a :class:`paperlib.robot.fleet.RobotFleet`: many trials in lockstep.

:func:`fleet_closed_loop` is :func:`paperlib.orientation.runners.closed_loop` on the
VirtualRobot for ``N`` (loop, seed) trials at once: one robot of one
:class:`~paperlib.robot.fleet.RobotFleet` per trial, one
:class:`~paperlib.orientation.controller.LoopController` over every trial (its own
``Kp``, ``Ki``, scheme and horizon each) and, for the trials of the
``"observer"`` scheme, one :class:`~paperlib.prediction.ThetaObserver`.
The fleet reproduces the single robot bit for bit (``tests/test_fleet.py``)
and the controller and observer are elementwise over the trials, so trial
``i`` is ``closed_loop(VirtualRobot(params, seed=seeds[i]), ...)`` with
its own gains; ``tests/test_fleet_runner.py`` checks it, and says where the
two part by a rounding error.

Why: the robot's physics is 27 integration steps per control sample in
Python; stepping it for one trial at a time costs about as much per sample
as stepping a fleet of a few hundred with numpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..batches import progress as progress_bar
from ..model import PAPER_MODEL, RobotModel
from ..prediction import PROCESS_STD, ThetaObserver, channel_terms, default_horizon
from ..robot import RobotFleet, RobotParams
from .adaptive import ADAPTIVE_FORGETTING, GAIN_PRIOR_VARIANCE, AdaptiveGain
from .controller import LoopController, command_limits_u
from .runners import first_sample_at, sample_count
from .schemes import ROBOT_SCHEMES

__all__ = ["FleetLoops", "fleet_closed_loop"]

#: Columns of one trial's table, as :func:`paperlib.orientation.runners.closed_loop` returns them.
_COLUMNS = ("t", "setpoint", "theta", "theta_fed", "u", "u1", "u2", "disturbance", "x", "y",
            "theta_true")


@dataclass(frozen=True)
class FleetLoops:
    """The trajectories of :func:`fleet_closed_loop`, one column per trial.

    Attributes
    ----------
    cases : pandas.DataFrame
        One row per trial: ``kp`` [u per rad], ``ki`` [u per rad per sample] (the
        design gains; an adaptive trial retunes them), ``scheme``, ``horizon`` (the
        steps compensated, 0 for ``"none"``), ``delay`` (the controller model's ``Dm``
        [samples]), ``seed`` and ``retune`` (an adaptive trial that retunes its PI).
    t : numpy.ndarray
        Sample times [s], ``(n,)``.
    setpoint : float or numpy.ndarray
        Heading set-point [rad]: a number, or ``(n,)`` for a set-point profile.
    weights : tuple of float
        ``(w1, w2)`` [command units per u]: ``u1 = w1 u``, ``u2 = w2 u``.
    theta, theta_fed, u, disturbance, x, y, theta_true : numpy.ndarray
        ``(n, N)``: measured heading [rad], what the PI saw [rad], the control
        signal [u], the torque on the robot [N m], measured position [px] and
        the robot's actual heading [rad], as in :func:`paperlib.orientation.runners.closed_loop`.
    gain_estimate : numpy.ndarray, optional
        ``(n, N)``: the channel gain the ``"adaptive"`` trials used at each sample
        [rad per u], NaN for the other trials; None without adaptive trials.
    gain_variance : numpy.ndarray, optional
        ``(n, N)``: its ``P_k`` [(rad per u)^2], laid out as ``gain_estimate``.
    """

    cases: pd.DataFrame
    t: np.ndarray
    setpoint: float | np.ndarray
    weights: tuple
    theta: np.ndarray
    theta_fed: np.ndarray
    u: np.ndarray
    disturbance: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta_true: np.ndarray
    gain_estimate: np.ndarray | None = None
    gain_variance: np.ndarray | None = None

    def __len__(self):
        return len(self.cases)

    def select(self, trials: ArrayLike) -> FleetLoops:
        """The trials at some positions, as a FleetLoops of their own.

        Parameters
        ----------
        trials : array_like of int or bool
            Positions (rows of ``cases``) or a mask of ``len(self)``.

        Returns
        -------
        FleetLoops
            ``cases`` re-indexed from 0; every ``(n, N)`` array cut to the trials.
        """
        idx = np.arange(len(self))[np.asarray(trials)]
        if idx.size == 0:
            raise ValueError("select needs at least one trial.")

        def cut(values):
            return None if values is None else values[:, idx]

        return FleetLoops(self.cases.iloc[idx].reset_index(drop=True), self.t, self.setpoint,
                          self.weights, cut(self.theta), cut(self.theta_fed), cut(self.u),
                          cut(self.disturbance), cut(self.x), cut(self.y),
                          cut(self.theta_true), cut(self.gain_estimate),
                          cut(self.gain_variance))

    def frame(self, i: int) -> pd.DataFrame:
        """Trial ``i`` as the DataFrame :func:`paperlib.orientation.runners.closed_loop` returns.

        Parameters
        ----------
        i : int
            Position of the trial (row of ``cases``).

        Returns
        -------
        pandas.DataFrame
            Columns ``t, setpoint, theta, theta_fed, u, u1, u2, disturbance, x,
            y, theta_true`` (and ``gain_estimate`` [rad per u] for an ``"adaptive"``
            trial); ``attrs`` hold ``kp, ki, scheme, horizon, delay``.
        """
        i = int(i)
        if not 0 <= i < len(self):
            raise ValueError(f"trial {i} does not exist; there are {len(self)} (0 .. "
                             f"{len(self) - 1}).")
        w1, w2 = self.weights
        u = self.u[:, i]
        df = pd.DataFrame(np.column_stack(
            [self.t, np.broadcast_to(self.setpoint, self.t.shape), self.theta[:, i],
             self.theta_fed[:, i], u, w1 * u, w2 * u, self.disturbance[:, i], self.x[:, i],
             self.y[:, i], self.theta_true[:, i]]), columns=list(_COLUMNS))
        case = self.cases.iloc[i]
        if self.gain_estimate is not None and case["scheme"] == "adaptive":
            df["gain_estimate"] = self.gain_estimate[:, i]
        df.attrs.update(kp=float(case["kp"]), ki=float(case["ki"]), scheme=str(case["scheme"]),
                        horizon=int(case["horizon"]), delay=int(case["delay"]))
        return df

    def to_pandas(self) -> pd.DataFrame:
        """Every trial in one long table: ``case`` and the columns of :meth:`frame`.

        Returns
        -------
        pandas.DataFrame
            ``n_samples * n_cases`` rows, case by case (no ``gain_estimate``):
            ``case`` (int), ``t`` [s],
            ``setpoint``, ``theta``, ``theta_fed``, ``theta_true`` [rad], ``u`` [u],
            ``u1``, ``u2`` [command units], ``disturbance`` and ``x``, ``y`` [px].
        """
        n, n_cases = self.u.shape
        w1, w2 = self.weights
        table = {"case": np.repeat(np.arange(n_cases), n), "t": np.tile(self.t, n_cases),
                 "setpoint": np.tile(np.broadcast_to(self.setpoint, self.t.shape), n_cases)}
        for name in _COLUMNS[2:]:
            values = {"u1": w1 * self.u, "u2": w2 * self.u}.get(name)
            values = getattr(self, name) if values is None else values
            table[name] = values.T.reshape(-1)
        return pd.DataFrame(table)


def fleet_closed_loop(kp: ArrayLike, ki: ArrayLike, scheme: str | ArrayLike = "none", *,
                      horizon: ArrayLike | None = None, seeds: ArrayLike = 0,
                      params: RobotParams | None = None, model: RobotModel = PAPER_MODEL,
                      setpoint: float | ArrayLike = paper.STEP_SETPOINT_RAD,
                      duration: float = paper.STEP_DURATION_S, disturbance: ArrayLike = 0.0,
                      disturbance_time: ArrayLike | None = None,
                      command_limits: tuple[float, float] | None = (paper.COMMAND_MIN,
                                                                     paper.COMMAND_MAX),
                      measurement_std: float | None = None,
                      process_std: float = PROCESS_STD,
                      progress: bool | None = None,
                      changes: Sequence[tuple[float, Mapping[str, Any]]] | None = None,
                      forgetting: float = ADAPTIVE_FORGETTING,
                      initial_variance: float = GAIN_PRIOR_VARIANCE,
                      windup: str | None | Sequence[str | None] = None,
                      trace_limit: float | None = None,
                      retune: bool | ArrayLike = True) -> FleetLoops:
    """Orientation loops on the VirtualRobot, ``N`` trials at once on a :class:`RobotFleet`.

    Every argument given per trial broadcasts to one size ``N``; trial ``i``
    equals :func:`paperlib.orientation.runners.closed_loop` on
    ``VirtualRobot(params, seed=seeds[i])`` with its own ``kp[i]``, ``ki[i]``,
    ``scheme[i]``, ``horizon[i]`` and disturbance (an ``"observer"`` trial:
    ``closed_loop(..., "predictor", observer=ThetaObserver(model,
    measurement_std, process_std))``).

    Parameters
    ----------
    kp, ki : float or array_like
        PI gains [u per rad] and [u per rad per sample], per trial.
    scheme : str or array_like of str
        ``"none"``, ``"predictor"``, ``"smith"``, ``"observer"`` or ``"adaptive"``
        (the predictor with its channel gain re-estimated online by an
        :class:`~paperlib.orientation.adaptive.AdaptiveGain`, and with ``retune`` the PI
        gains scaled by ``g0 / g_k``), per trial.
    horizon : array_like, optional
        Steps compensated per trial [samples] (NaN or None: ``Dm - 1``; ignored
        for ``"none"``): ``0..Dm`` for the predictor and the observer,
        ``0..Dm-1`` for the Smith predictor.
    seeds : int or array_like of int
        Camera-noise seed of each trial's robot.
    params : paperlib.robot.RobotParams, optional
        The robot of every trial (default ``DEFAULT_PARAMS``).
    model : RobotModel
        The controller's model (eq. 5 by default); its delay is ``Dm``.
    setpoint : float or array_like
        Heading set-point from sample 0 on [rad], or one per sample (shape ``(n,)``,
        e.g. :func:`paperlib.signals.staircase`).
    duration : float
        Run length [s]; ``round(duration / dt)`` samples.
    disturbance : float or array_like
        Torque step on each robot [N m] from ``disturbance_time`` on.
    disturbance_time : float or array_like, optional
        Start of the torque [s], per trial; default half the duration.
    command_limits : tuple or None
        Command range of the anti-windup; None for an unsaturated PI.
    measurement_std : float, optional
        Camera noise the observer assumes [rad]; default the robot's ``heading_noise_rad``.
    process_std : float
        Unknown push per sample the observer assumes [rad] (default
        :data:`paperlib.prediction.PROCESS_STD`).
    progress : bool, optional
        Show a progress bar over the samples; default: when the first samples
        promise more than a few seconds and ``PAPERLIB_PROGRESS`` is not ``0``
        (:func:`paperlib.batches.progress`).
    changes : sequence of (float, mapping), optional
        Scheduled changes of every robot's build (``RobotFleet(..., changes=)``,
        e.g. ``[(20.0, {"servo_speed_per_unit": 0.6 * v})]``).
    forgetting, initial_variance, windup, trace_limit
        The estimator of the ``"adaptive"`` trials
        (:class:`~paperlib.orientation.adaptive.AdaptiveGain`): forgetting factor [-],
        prior variance [(rad per u)^2], wind-up remedy (None or ``"constant_trace"``, one
        for all trials or one per trial) and its bound. It regresses on the commands as
        the robot received them (whole units within the robot's own command range,
        whatever ``command_limits``).
    retune : bool or array_like of bool
        ``"adaptive"`` trials (one for all or one per trial): scale ``Kp`` and
        ``Ki`` by ``g0 / g_k`` (certainty equivalence: the loop gain ``Kp g`` stays
        at its design value); False adapts the predictor alone.

    Returns
    -------
    FleetLoops
        The trajectories; :meth:`FleetLoops.frame` gives trial ``i`` as the
        :func:`paperlib.orientation.runners.closed_loop` DataFrame.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    try:
        kp, ki, scheme, horizon, seeds, disturbance, start = np.broadcast_arrays(
            np.asarray(kp, dtype=float), np.asarray(ki, dtype=float),
            np.asarray(scheme, dtype=object),
            np.asarray(np.nan if horizon is None else horizon, dtype=float),
            np.asarray(seeds), np.asarray(disturbance, dtype=float),
            np.asarray(duration / 2 if disturbance_time is None else disturbance_time,
                       dtype=float))
    except ValueError as error:
        raise ValueError("kp, ki, scheme, horizon, seeds and the disturbance must be scalars "
                         f"or arrays of one length (one entry per trial): {error}") from None
    kp, ki, scheme, horizon, seeds, disturbance, start = (
        np.atleast_1d(v).ravel() for v in (kp, ki, scheme, horizon, seeds, disturbance, start))
    n_trials = kp.size
    bad = sorted({str(s) for s in scheme} - set(ROBOT_SCHEMES))
    if bad:
        raise ValueError(f"unknown scheme(s) {bad}; use some of {list(ROBOT_SCHEMES)}.")
    if not np.isfinite(np.r_[kp, ki, disturbance]).all():
        raise ValueError("kp, ki and the disturbances must be finite.")
    if (seeds != np.round(seeds)).any():
        raise ValueError(f"seeds must be whole numbers, got {seeds!r}.")
    flags = np.asarray(retune)
    if flags.dtype != bool:
        raise ValueError(f"retune must be True or False (one or one per trial), got "
                         f"{retune!r}.")
    try:
        retune = np.broadcast_to(flags, (n_trials,))
    except ValueError:
        raise ValueError(f"retune must be one bool or one per trial ({n_trials}), got "
                         f"{np.shape(retune)}.") from None
    fleet = RobotFleet(n_trials, params, seeds=seeds.astype(int).tolist(), changes=changes)
    dt = float(fleet.dt)
    n = sample_count(duration, dt)
    reference = _setpoint_profile(setpoint, n)
    k_dist = np.array([first_sample_at(float(s), duration, dt) for s in start])
    scheme = scheme.astype(str)
    is_obs = scheme == "observer"
    delay = model.delay
    obs = np.flatnonzero(is_obs)
    obs_h = np.where(np.isfinite(horizon[obs]), horizon[obs], default_horizon(delay))
    if ((obs_h != np.round(obs_h)) | (obs_h < 0) | (obs_h > delay)).any():
        raise ValueError(f"observer horizon must be a whole number of samples in 0..Dm "
                         f"(0..{delay}), got {np.unique(obs_h)}.")
    obs_h = obs_h.astype(int)
    # the controller's horizon: Dm - 1 where not given; an observer trial's PI is fed
    # the observer's prediction and compensates nothing itself
    horizon = np.where(is_obs | (scheme == "none"), 0,
                       np.where(np.isfinite(horizon), horizon, default_horizon(delay)))
    weights = model.theta_input_weights()
    w1, w2 = weights
    a1, a2, gain, _ = channel_terms(model, weights)
    u_min, u_max = (-np.inf, np.inf) if command_limits is None \
        else command_limits_u(weights, *command_limits)
    is_ad = scheme == "adaptive"
    fed_scheme = np.where(is_obs, "none", np.where(is_ad, "predictor", scheme))
    controller = LoopController(kp, ki, fed_scheme, horizon, a1=a1, a2=a2, gain=gain,
                                delay=delay, u_min=u_min, u_max=u_max, n_cases=n_trials)
    ad = np.flatnonzero(is_ad)
    tracker = None
    gain_rec = var_rec = None
    if ad.size:
        if not (windup is None or isinstance(windup, str)):
            remedies = list(windup)
            if len(remedies) != n_trials:
                raise ValueError(f"windup must be one remedy or one per trial ({n_trials}), "
                                 f"got {len(remedies)}.")
            windup = [remedies[i] for i in ad]
        tracker = AdaptiveGain(model, ad.size, forgetting=forgetting,
                               initial_variance=initial_variance, windup=windup,
                               trace_limit=trace_limit, weights=weights,
                               command_limits=(fleet.params.command_min,
                                               fleet.params.command_max))
        gain_rec = np.full((n, n_trials), np.nan)
        var_rec = np.full((n, n_trials), np.nan)
        pole = tracker.pole
        kp_ad, ki_ad, retune_ad = kp[ad], ki[ad], retune[ad]
    observer = None
    if obs.size:
        std = fleet.params.heading_noise_rad if measurement_std is None else measurement_std
        observer = ThetaObserver(model, obs.size, std, process_std)
    pose = np.empty((n, n_trials, 3))
    fed_rec, u_rec, true_rec = (np.empty((n, n_trials)) for _ in range(3))
    torque_rec = np.where(np.arange(n)[:, None] >= k_dist[None, :], disturbance, 0.0)
    measurement = fleet.reset()
    bar = progress_bar(n, f"{n_trials} robot loops", None, unit="sample", show=progress)
    with bar, np.errstate(over="ignore", invalid="ignore"):  # an unstable loop may diverge
        for k in range(n):
            bar.update(1)
            pose[k] = measurement
            theta = measurement[:, 2]
            if observer is not None:
                observer.update(theta[obs])
                theta = theta.copy()
                theta[obs] = observer.predict(obs_h)
            if tracker is not None:
                g_k = tracker.update(theta[ad])
                gain_rec[k, ad] = g_k
                var_rec[k, ad] = tracker.variance
                # the integrator held: a1 = 1 + p, a2 = -p (AdaptiveGain's model)
                controller.set_predictor_model(ad, 1.0 + pole, -pole, g_k)
                if retune_ad.any():
                    scale = np.where(retune_ad, gain / np.where(g_k == 0.0,
                                                                np.finfo(float).tiny, g_k), 1.0)
                    controller.set_gains(ad, kp_ad * scale, ki_ad * scale)
            u, fed_rec[k] = controller.update(reference[k], theta)
            if observer is not None:
                observer.push(u[obs])
            if tracker is not None:
                tracker.push(u[ad])
            u_rec[k] = u
            true_rec[k] = fleet.true_values()[:, 2]
            if k == n - 1:
                break
            measurement = fleet.step_values(w1 * u, w2 * u, torque_rec[k])
    cases = pd.DataFrame({"kp": kp, "ki": ki, "scheme": scheme,
                          "horizon": np.where(is_obs, 0, controller.horizon),
                          "delay": controller.delay, "seed": seeds.astype(int),
                          "retune": retune & is_ad})
    cases.loc[is_obs, "horizon"] = obs_h
    return FleetLoops(cases, np.arange(n) * dt,
                      float(reference[0]) if np.ndim(setpoint) == 0 else reference, weights,
                      pose[:, :, 2], fed_rec, u_rec, torque_rec, pose[:, :, 0], pose[:, :, 1],
                      true_rec, gain_rec, var_rec)


def _setpoint_profile(setpoint, n):
    """The set-point of every sample, ``(n,)``, from a number or a profile (checked)."""
    values = np.asarray(setpoint, dtype=float)
    if values.ndim == 0:
        values = np.full(n, float(values))
    if values.shape != (n,):
        raise ValueError(f"setpoint must be a number or one value per sample ({n} for this "
                         f"duration), got shape {values.shape}.")
    if not np.isfinite(values).all():
        raise ValueError("setpoint must be finite.")
    return values
