"""The robot in motion: the heading step of Fig. 10 with the true, measured and predicted poses.

:func:`heading_step_motion` runs the orientation loop of section 6 on the
simulated robot, without and with the predictor, and returns for every
sample the three poses an animation draws: what the camera reports, where
the robot really is, and the *ghost*, the pose the eq. (5) predictor
expects ``h`` samples after the measurement from the wheel commands the robot
received. For the compensated loop its heading is close to what the PI acts
on, not equal: the PI's predictor runs on its own unrounded command ``u``, the
ghost on the integer commands sent (:func:`heading_gaps` measures the
difference, and the other gaps an animation shows).

The closed loops come from one call of the package's orientation-loop
runner, in :func:`_orientation_loop` only.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from .. import paper
from ..model import PAPER_MODEL, RobotModel
from ..orientation.runners import closed_loop
from ..orientation.tuning import MAX_OVERSHOOT, SIMC_INTEGRAL_FACTOR, tune_pi_simc
from ..prediction import RecursivePredictor, default_horizon, predict_record
from ..robot import DEFAULT_PARAMS, RobotParams, VirtualRobot, quantise_command

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["heading_gaps", "heading_step_gains", "heading_step_motion"]


def heading_step_gains(model: RobotModel = PAPER_MODEL, horizon: int | None = None,
                       noise_std: float | None = None, seeds: Iterable[int] = range(1000, 1010),
                       max_overshoot: float = MAX_OVERSHOOT,
                       max_settling: float = paper.STEP_DURATION_S / 2,
                       factor: float = SIMC_INTEGRAL_FACTOR
                       ) -> dict[str, tuple[float, float]]:
    """PI gains of the heading step, without and with the predictor, by notebook 09's rule.

    The SIMC-line search of :func:`paperlib.orientation.tuning.tune_pi_simc` on the model
    with integer commands and the camera's heading noise (least mean IAE with
    overshoot <= ``max_overshoot`` and settling within ``max_settling``).

    Parameters
    ----------
    model : RobotModel
        Plant and controller model of the search.
    horizon : int, optional
        Steps the predictor compensates [samples]; default ``delay - 1``.
    noise_std : float, optional
        Heading noise of the camera [rad]; default ``DEFAULT_PARAMS.heading_noise_rad``.
    seeds : iterable of int
        Noise seeds of the model runs.
    max_overshoot : float
        Largest admissible overshoot [%].
    max_settling : float
        Latest admissible 5 % settling time [s].
    factor : float
        SIMC integral-time factor (:func:`paperlib.orientation.tuning.simc_integral_gain`).

    Returns
    -------
    dict
        ``{"none": (kp, ki), "predictor": (kp, ki)}`` [u per rad, u per rad per sample].
    """
    horizon = default_horizon(model.delay) if horizon is None else int(horizon)
    noise = DEFAULT_PARAMS.heading_noise_rad if noise_std is None else float(noise_std)
    out = {}
    for scheme in ("none", "predictor"):
        best, _ = tune_pi_simc(model, scheme, horizon=horizon, factor=factor,
                               max_overshoot=max_overshoot, max_settling=max_settling,
                               noise_std=noise, seeds=seeds, quantise=True)
        out[scheme] = (float(best["kp"]), float(best["ki"]))
    return out


def _orientation_loop(robot, kp, ki, scheme, horizon, model, duration, seed):
    """The orientation loop of section 6 on one robot (the package's runner, called here only)."""
    return closed_loop(robot, kp, ki, scheme, horizon=horizon, model=model, duration=duration,
                       seed=seed)


def heading_step_motion(gains: dict[str, tuple[float, float]], seed: int = 0,
                        duration: float = 4.0,
                        params: RobotParams = DEFAULT_PARAMS, model: RobotModel = PAPER_MODEL,
                        horizon: int | None = None) -> dict[str, dict]:
    """The heading step on the robot, without and with the predictor, with every pose drawn.

    Parameters
    ----------
    gains : dict
        ``{"none": (kp, ki), "predictor": (kp, ki)}`` (:func:`heading_step_gains`).
    seed : int
        Camera seed of both runs.
    duration : float
        Length of the runs [s] (the set-point step of Fig. 10 starts at 0).
    params : RobotParams
    model : RobotModel
        The predictor's model (eq. 5).
    horizon : int, optional
        Steps predicted [samples]; ``d - 1`` when omitted (the PI's horizon).

    Returns
    -------
    dict
        ``scheme -> dict`` with ``t`` [s] and arrays of shape ``(K, 3)``:
        ``measured``, ``true`` and ``ghost`` (the eq. (5) prediction ``h``
        samples ahead of the measurement, made at each sample), the
        ``commands`` ``(K, 2)``, the ``setpoint`` [rad] and ``replay_exact``:
        True when replaying the recorded commands on the robot reproduced
        the loop's measurements bit for bit (the true poses come from that
        replay; the loop records only the true heading), and ``fed`` ``(K,)``:
        the heading the PI acted on [rad] (the measurement without
        compensation, the loop's own prediction with it).
    """
    horizon = default_horizon(model.delay) if horizon is None else int(horizon)
    out = {}
    for scheme in ("none", "predictor"):
        kp, ki = gains[scheme]
        robot = VirtualRobot(params, seed=seed)
        loop = _orientation_loop(robot, kp, ki, scheme, None if scheme == "none" else horizon,
                                 model, duration, seed)
        u = np.column_stack([quantise_command(loop["u1"].to_numpy(), params),
                             quantise_command(loop["u2"].to_numpy(), params)])
        # replay the commands the robot received on an identical robot, recording its pose
        twin = VirtualRobot(params, seed=seed)
        z = tuple(twin.reset(seed=seed))
        measured, true = [], []
        for k in range(len(loop)):
            measured.append(z)
            true.append(twin.true_values())
            z = twin.step_values(u[k, 0], u[k, 1])
        measured, true = np.array(measured), np.array(true)
        record = loop[["t", "x", "y", "theta"]].copy()
        record["u1"], record["u2"] = u[:, 0], u[:, 1]
        predicted = predict_record(RecursivePredictor(model, horizon=horizon),
                                   record[["t", "u1", "u2", "x", "y", "theta"]], horizon)
        ghost = np.full((len(loop), 3), np.nan)
        ghost[:len(loop) - horizon] = predicted[["x", "y", "theta"]].to_numpy()[horizon:]
        out[scheme] = dict(t=loop["t"].to_numpy(), measured=measured, true=true, ghost=ghost,
                           commands=u, setpoint=float(loop["setpoint"].iloc[0]),
                           replay_exact=bool(np.array_equal(
                               measured, loop[["x", "y", "theta"]].to_numpy())
                               and np.array_equal(true[:, 2], loop["theta_true"].to_numpy())),
                           kp=kp, ki=ki, horizon=horizon, fed=loop["theta_fed"].to_numpy())
    return out


def _best_shift(signal, reference, max_shift):
    """The shift ``s`` (samples) minimising the RMS of ``signal[k] - reference[k - s]``."""
    n = len(reference)
    rms = [np.sqrt(np.nanmean((signal[max_shift:n - max_shift]
                               - reference[max_shift - s:n - max_shift - s]) ** 2))
           for s in range(-max_shift, max_shift + 1)]
    return int(np.argmin(rms)) - max_shift


def heading_gaps(motion: dict[str, dict], rest_from: float = 1.5, max_shift: int = 12
                 ) -> pd.DataFrame:
    """How far the camera's and the ghost's headings are from the robot's, per loop.

    Parameters
    ----------
    motion : dict
        :func:`heading_step_motion` output.
    rest_from : float
        Time from which the robot is at rest at the set-point [s].
    max_shift : int
        Largest lag or lead searched [samples].

    Returns
    -------
    pandas.DataFrame
        One row per loop: ``camera_lag`` (the shift in samples that best
        aligns the measured heading with the true one: positive, the camera
        is late) and ``ghost_lead`` (the same for the ghost: negative, it is
        ahead); the largest gaps ``camera_max``, ``ghost_max`` [deg] (noise
        included); at rest, the standard deviations ``camera_rest_std``,
        ``ghost_rest_std`` [deg]; and ``ghost_vs_fed_max`` [deg], the largest
        gap between the ghost and the heading the PI acted on (for the loop
        with the predictor; NaN without).
    """
    import pandas as pd

    if isinstance(max_shift, bool) or int(max_shift) != max_shift or max_shift < 1:
        raise ValueError(f"max_shift must be a whole number of samples >= 1, got {max_shift!r}.")
    max_shift = int(max_shift)
    rows = {}
    for scheme, m in motion.items():
        true, measured, ghost = m["true"][:, 2], m["measured"][:, 2], m["ghost"][:, 2]
        if len(true) <= 2 * max_shift + 1:
            raise ValueError(f"the {scheme!r} run has {len(true)} samples, too few to search "
                             f"shifts of +-{max_shift}; use a smaller max_shift or a longer run.")
        rest = m["t"] >= rest_from
        if not rest.any():
            raise ValueError(f"rest_from = {rest_from!r} s is after the end of the {scheme!r} run "
                             f"({m['t'][-1]:.2f} s); give an earlier time.")
        fed_gap = (np.degrees(np.nanmax(np.abs(ghost - m["fed"]))) if scheme != "none"
                   else np.nan)
        rows[scheme] = {
            "camera_lag": _best_shift(measured, true, max_shift),
            "ghost_lead": _best_shift(ghost, true, max_shift),
            "camera_max": np.degrees(np.max(np.abs(measured - true))),
            "ghost_max": np.degrees(np.nanmax(np.abs(ghost - true))),
            "camera_rest_std": np.degrees(np.nanstd((measured - true)[rest])),
            "ghost_rest_std": np.degrees(np.nanstd((ghost - true)[rest])),
            "ghost_vs_fed_max": fed_gap,
        }
    return pd.DataFrame.from_dict(rows, orient="index")
