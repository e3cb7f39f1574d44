"""Tuning of the orientation PI: a grid search by one rule, and SIMC's integral time.

:func:`tune_pi` searches ``Kp`` and ``Ki`` freely; :func:`tune_pi_simc` searches
``Kp`` along Skogestad's SIMC relation ``Ki = simc_integral_gain(Kp)``. Both
score the grid points with :func:`paperlib.orientation.runners.simulate_cases` on the model.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..model import RobotModel
from ..prediction import default_horizon
from .cases import make_cases
from .runners import simulate_cases
from .stability import critical_gain_of_polynomials, loop_critical_gain, monic_theta_polynomials

__all__ = ["MAX_OVERSHOOT", "SIMC_INTEGRAL_FACTOR", "gain_margin_gains", "integrating_gain",
           "simc_integral_gain", "tune_pi", "tune_pi_simc"]

#: Largest admissible overshoot of the tuning rules [%] (:func:`tune_pi`, :func:`tune_pi_simc`).
MAX_OVERSHOOT = 25.0


def _score_grid(model, cases, duration, setpoint, quantise, max_settling, max_overshoot,
                none_message):
    """Run the grid cases of a tuning rule and pick its best point.

    The best point has the least mean IAE among the stable points whose every
    seed settles (5 %) by ``max_settling`` [s] with overshoot <= ``max_overshoot``
    [%]. Shared by :func:`tune_pi` and :func:`tune_pi_simc`.
    """
    runs = simulate_cases(model, cases, duration=duration, setpoint=setpoint,
                          quantise=quantise).metrics
    grid = runs.groupby(["kp", "ki"], sort=False).agg(
        stable=("stable", "all"), settled=("settled", "all"), iae=("iae", "mean"),
        rise_time=("rise_time", "mean"), settling_time=("settling_time", "mean"),
        overshoot=("overshoot", "max"), worst_settling=("settling_time", "max")).reset_index()
    grid["admissible"] = (grid["stable"] & (grid["worst_settling"] <= max_settling)
                          & (grid["overshoot"] <= max_overshoot))
    if not grid["admissible"].any():
        raise ValueError(none_message.format(max_overshoot=max_overshoot,
                                             max_settling=max_settling))
    return grid.loc[grid.loc[grid["admissible"], "iae"].idxmin()].copy(), grid


def tune_pi(model: RobotModel, scheme: str = "none", *, horizon: int | None = None,
            kp_grid: ArrayLike | None = None, ki_grid: ArrayLike | None = None,
            max_overshoot: float = MAX_OVERSHOOT, max_settling: float | None = None,
            noise_std: float = 0.0, n_seeds: int = 1, quantise: bool = False,
            duration: float = paper.STEP_DURATION_S, setpoint: float = paper.STEP_SETPOINT_RAD,
            true_delay: int | None = None) -> tuple[pd.Series, pd.DataFrame]:
    """Grid search of the PI gains by one rule: least IAE with overshoot <= ``max_overshoot``.

    Every grid point is run as ``n_seeds`` cases of :func:`paperlib.orientation.simulate_cases` on
    the model (perfect model, true delay = the model's unless ``true_delay``,
    optional measurement noise and quantised commands). A point is
    admissible if its linear loop is stable and, for every seed, the actual
    heading settles (5 %) within ``max_settling`` with an overshoot of at most
    ``max_overshoot``; the admissible point of least mean IAE wins.

    Parameters
    ----------
    model : RobotModel
        Plant and controller model.
    scheme : str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).
    kp_grid : array_like, optional
        Proportional gains [u per rad]; default 60 values from 2 % to 100 %
        of :func:`loop_critical_gain` of the scheme, so every loop is searched
        over the same fraction of its own stability range.
    ki_grid : array_like, optional
        Integral gains per sample; default 0 and 30 values geometrically
        spaced from ``1e-4`` to ``0.3`` times that critical gain.
    max_overshoot : float
        Largest admissible overshoot [%] (default :data:`MAX_OVERSHOOT`).
    max_settling : float, optional
        Latest admissible 5 % settling time [s]; default half the duration
        (a response still drifting in the band's edge at the end does not count).
    noise_std : float
        Measurement noise on theta [rad] (the robot's camera: 0.02).
    n_seeds : int
        Noise realisations per grid point (seeds ``0..n_seeds-1``).
    quantise : bool
        Quantise the commands as the transmitter does.
    duration, setpoint : float
        The step of the search [s], [rad].
    true_delay : int, optional
        The plant's delay if it differs from the model's.

    Returns
    -------
    best : pandas.Series
        ``kp, ki`` of the chosen point with its mean metrics and ``critical_gain``.
    grid : pandas.DataFrame
        One row per grid point: ``kp, ki, stable``, mean ``iae``, mean
        ``rise_time`` and ``settling_time``, worst ``overshoot`` and
        ``worst_settling``, ``settled`` (every seed) and ``admissible``.
    """
    if not (np.isfinite(max_overshoot) and max_overshoot >= 0):
        raise ValueError(f"max_overshoot must be >= 0 %, got {max_overshoot!r}.")
    if int(n_seeds) != n_seeds or n_seeds < 1:
        raise ValueError(f"n_seeds must be a whole number >= 1, got {n_seeds!r}.")
    k_c = loop_critical_gain(model, scheme, horizon)
    kp_grid = k_c * np.linspace(0.02, 1.0, 60) if kp_grid is None else np.asarray(kp_grid)
    ki_grid = (np.r_[0.0, k_c * np.geomspace(1e-4, 0.3, 30)] if ki_grid is None
               else np.asarray(ki_grid))
    if kp_grid.size == 0 or ki_grid.size == 0:
        raise ValueError("kp_grid and ki_grid must not be empty.")
    pairs = np.array(list(itertools.product(kp_grid, ki_grid, range(int(n_seeds)))))
    cases = make_cases(model, true_delay=model.delay if true_delay is None else int(true_delay),
                       horizon=np.nan if horizon is None else int(horizon), kp=pairs[:, 0],
                       ki=pairs[:, 1], noise_std=float(noise_std),
                       seed=pairs[:, 2].astype(int), scheme=scheme)
    max_settling = duration / 2 if max_settling is None else float(max_settling)
    best, grid = _score_grid(model, cases, duration, setpoint, quantise, max_settling,
                             max_overshoot, "no grid point has overshoot <= {max_overshoot} % and "
                             "settles within {max_settling} s; widen kp_grid/ki_grid or relax "
                             "the limits.")
    best["critical_gain"] = k_c
    grid.attrs.update(scheme=scheme, critical_gain=k_c, max_overshoot=max_overshoot,
                      noise_std=float(noise_std), n_seeds=int(n_seeds), quantise=bool(quantise))
    return best, grid


#: Integral time of the SIMC PI for an integrating plant, in closed-loop times ``tau_c + theta``.
SIMC_INTEGRAL_FACTOR = 4.0


def integrating_gain(model: RobotModel) -> float:
    """Integrating gain per sample of the theta channel, ``K / (1 + a2)`` [rad per u per sample].

    The theta line ``(1 - a1 z^-1 - a2 z^-2) theta = K z^-d u`` with
    ``a1 + a2 = 1`` is ``K z^-(d-2) / ((z - 1)(z - p))`` with ``p = -a2``; at
    low frequency ``(z - p) -> 1 - p``, so the channel is ``K / (1 - p)`` times
    the integrator ``1 / (z - 1)``: the steady turn rate per unit of ``u``
    [rad per sample]. Eq. (5): ``2 / (1 - 0.564) = 4.59``.

    Parameters
    ----------
    model : RobotModel

    Returns
    -------
    float
    """
    a2 = float(model.coefficients.loc["a2", "theta"])
    if not 1 + a2 > 0:
        raise ValueError(f"the theta line has a2 = {a2}: no stable velocity pole -a2 < 1, so "
                         "no integrating gain; check the model.")
    return model.theta_gain() / (1.0 + a2)


def simc_integral_gain(kp: ArrayLike, gain: float, factor: float = SIMC_INTEGRAL_FACTOR
                       ) -> np.ndarray | float:
    """Integral gain of the SIMC PI for an integrating plant, given its proportional gain.

    Skogestad's SIMC rule for ``k' e^{-theta s} / s`` sets ``Kp = 1 / (k' (tau_c + theta))``
    and ``Ti = 4 (tau_c + theta)``, so ``Ti = factor / (k' Kp)`` whatever the
    delay and the closed-loop time ``tau_c``. With the integrating gain per
    sample ``k' T = gain`` and ``Ki = Kp T / Ti`` this is ``Ki = gain Kp^2 / factor``
    (per sample): one relation between the two gains, valid for a loop with
    or without delay compensation. For ``K z^-n / ((z - 1)(z - p))`` the
    low-frequency form is ``K / (1 - p)`` times an integrator ``1 / (z - 1)``,
    so ``gain`` is :func:`integrating_gain`, ``K / (1 - p)`` (4.59 for eq. 5),
    not the channel gain ``K`` (2): taking ``K`` makes the integral time
    ``4.59 / 2 = 2.29`` times longer than SIMC's.

    Parameters
    ----------
    kp : array_like
        Proportional gain [u per rad].
    gain : float
        Integrating gain of the plant per sample, :func:`integrating_gain`
        [rad per u per sample; 4.59 for eq. 5].
    factor : float
        ``Ti`` in units of ``1 / (k' Kp)`` (SIMC: 4).

    Returns
    -------
    numpy.ndarray or float
        ``Ki`` [u per rad per sample].
    """
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor must be a positive number (SIMC uses 4), got {factor!r}.")
    if not (np.isfinite(gain) and gain > 0):
        raise ValueError(f"gain must be the plant's positive integrating gain (integrating_gain"
                         f"(model)), got {gain!r}.")
    return gain * np.asarray(kp, dtype=float) ** 2 / factor


def tune_pi_simc(model: RobotModel, scheme: str = "none", *, horizon: int | None = None,
                 kp_grid: ArrayLike | None = None, factor: float = SIMC_INTEGRAL_FACTOR,
                 max_overshoot: float = MAX_OVERSHOOT, max_settling: float | None = None,
                 noise_std: float = 0.0, seeds: Iterable[int] = (0,), quantise: bool = False,
                 duration: float = paper.STEP_DURATION_S,
                 setpoint: float = paper.STEP_SETPOINT_RAD) -> tuple[pd.Series, pd.DataFrame]:
    """Least-IAE search of ``Kp`` for a PI whose integral time follows the SIMC rule.

    The same admissibility as :func:`tune_pi` (stable linear loop; for every
    seed, overshoot <= ``max_overshoot`` and 5 % settling within
    ``max_settling``; the least mean IAE wins), but along the line
    ``Ki = simc_integral_gain(Kp)`` instead of a free ``Ki``: on this
    integrating plant a free ``Ki`` always comes out 0 by IAE, which leaves a
    P loop with no answer to quantisation or to a constant load.

    Parameters
    ----------
    model : RobotModel
        Plant and controller model (a perfect model).
    scheme : str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).
    kp_grid : array_like, optional
        Proportional gains [u per rad]; default 60 values geometrically spaced
        from 0.2 % to 100 % of :func:`loop_critical_gain` of the scheme.
    factor : float
        SIMC integral-time factor (:func:`simc_integral_gain`).
    max_overshoot : float
        Largest admissible overshoot [%] (default :data:`MAX_OVERSHOOT`).
    max_settling : float, optional
        Latest admissible 5 % settling time [s]; default half the duration.
    noise_std : float
        Measurement noise on theta [rad].
    seeds : sequence of int
        Noise seeds of the model runs (choose them apart from any evaluation seeds).
    quantise : bool
        Integer commands within the limits, as the transmitter sends them.
    duration, setpoint : float
        The step of the search [s], [rad].

    Returns
    -------
    best : pandas.Series
        ``scheme, horizon, kp, ki`` of the chosen point, its mean metrics on the
        model and ``critical_gain``.
    grid : pandas.DataFrame
        One row per ``Kp``: ``kp, ki, stable``, mean ``iae``, ``rise_time``,
        ``settling_time``, worst ``overshoot`` and ``worst_settling``,
        ``settled`` and ``admissible``.
    """
    if not (np.isfinite(max_overshoot) and max_overshoot >= 0):
        raise ValueError(f"max_overshoot must be >= 0 %, got {max_overshoot!r}.")
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    if not seeds:
        raise ValueError("seeds is empty; give at least one noise seed, e.g. seeds=(0,).")
    k_c = loop_critical_gain(model, scheme, horizon)
    kp_grid = (k_c * np.geomspace(0.002, 1.0, 60) if kp_grid is None
               else np.atleast_1d(np.asarray(kp_grid, dtype=float)))
    if kp_grid.size == 0 or not (np.isfinite(kp_grid).all() and (kp_grid > 0).all()):
        raise ValueError("kp_grid must hold positive, finite gains [u per rad].")
    kp = np.repeat(kp_grid, len(seeds))
    cases = make_cases(model, horizon=np.nan if horizon is None else int(horizon), kp=kp,
                       ki=simc_integral_gain(kp, integrating_gain(model), factor),
                       noise_std=float(noise_std), seed=np.tile(seeds, kp_grid.size),
                       scheme=scheme)
    h = int(cases["horizon"].iloc[0])
    max_settling = duration / 2 if max_settling is None else float(max_settling)
    best, grid = _score_grid(model, cases, duration, setpoint, quantise, max_settling,
                             max_overshoot, "no Kp of the grid has overshoot <= {max_overshoot} % "
                             "and settles within {max_settling} s for every seed; widen kp_grid, "
                             "relax the limits or lower the noise.")
    best["critical_gain"] = k_c
    best = pd.concat([pd.Series({"scheme": scheme, "horizon": h}, dtype=object), best])
    grid.attrs.update(scheme=scheme, horizon=h, critical_gain=k_c, factor=float(factor),
                      max_overshoot=max_overshoot, max_settling=max_settling,
                      noise_std=float(noise_std), seeds=seeds, quantise=bool(quantise))
    return best, grid



def gain_margin_gains(model: RobotModel, gain_margin: float, *,
                      factor: float = SIMC_INTEGRAL_FACTOR, extra_delay: int = 1,
                      horizon: int | None = None) -> pd.DataFrame:
    """PI gains read off the paper's root loci: one gain margin for both loops.

    The paper chose its gains on two root loci of eq. (6): with the dead time
    (Fig. 6, ``z^-7``, limit 0.07) for the loop without compensation, and
    without it (Fig. 7, limit 0.44) for the loop whose dead time the predictor
    removes. This rule takes the same gain margin on each: ``Kp = Kc / (K g)``
    with ``Kc`` the exact critical locus gain (:func:`paperlib.orientation.stability.critical_gain`
    of :func:`paperlib.orientation.rootlocus.monic_theta_tf`), ``K`` the channel gain and
    ``g`` the margin, and the SIMC integral of the same ``Kp``
    (:func:`simc_integral_gain` with :func:`integrating_gain`).

    Parameters
    ----------
    model : RobotModel
        Gives the theta line (eq. 5 for the paper's loci).
    gain_margin : float
        Factor ``g > 1`` between the locus limit and the chosen gain (2 is 6 dB).
    factor : float
        SIMC integral-time factor of both loops.
    extra_delay : int
        Samples of dead time beyond the model's ``d`` in the locus with delay
        (the paper's ``z^-7`` for ``d = 8``: 1).
    horizon : int, optional
        Steps the predictor compensates (default ``d - 1``); the predictor row
        carries it, the locus of Fig. 7 does not depend on it.

    Returns
    -------
    pandas.DataFrame
        Two rows, ``scheme`` ``"none"`` (locus with delay) and ``"predictor"``
        (locus without): ``locus`` (``"Fig. 6"``/``"Fig. 7"``),
        ``critical_locus_gain`` [-], ``critical_kp`` [u per rad],
        ``gain_margin``, ``kp`` [u per rad], ``ki`` [u per rad per sample] and
        ``horizon`` [samples].
    """
    if not (np.isfinite(gain_margin) and gain_margin > 1):
        raise ValueError(f"gain_margin must be a number > 1 (2 is 6 dB), got {gain_margin!r}.")
    if int(extra_delay) != extra_delay or extra_delay < 0:
        raise ValueError(f"extra_delay must be a whole number of samples >= 0, got "
                         f"{extra_delay!r}.")
    h = default_horizon(model.delay) if horizon is None else int(horizon)
    loci = {"none": ("Fig. 6", monic_theta_polynomials(model, extra_delay=int(extra_delay)), 0),
            "predictor": ("Fig. 7", monic_theta_polynomials(model.with_changes(delay=2)), h)}
    k, k_int = model.theta_gain(), integrating_gain(model)
    rows = []
    for scheme, (locus, (num, den), steps) in loci.items():
        k_c = critical_gain_of_polynomials(num, den)
        kp = k_c / k / gain_margin
        rows.append({"scheme": scheme, "locus": locus, "critical_locus_gain": k_c,
                     "critical_kp": k_c / k, "gain_margin": float(gain_margin), "kp": kp,
                     "ki": float(simc_integral_gain(kp, k_int, factor)), "horizon": steps})
    return pd.DataFrame(rows)
