"""Poles, margins and sensitivity of the linear orientation loops.

:func:`loop_poles` and :func:`spectral_radius` give the closed-loop poles of a case table
(the roots of :func:`paperlib.orientation.stability.case_polynomials`);
:func:`loop_polynomials` breaks one loop at the command ``u`` and :func:`loop_margins` reads
its gain, phase and delay margins, peak sensitivity and noise-to-command gain. Like
:mod:`paperlib.orientation.stability`, everything ignores saturation and quantisation.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from .. import lazy
from ..model import RobotModel
from .cases import validate_cases
from .controller import scheme_horizon
from .schemes import SCHEMES
from .stability import case_polynomials, schur_stable

__all__ = ["loop_margins", "loop_poles", "loop_polynomials", "spectral_radius"]


def loop_poles(model: RobotModel, cases: pd.DataFrame) -> np.ndarray:
    """Closed-loop poles of the unsaturated linear loop of every case.

    The roots of :func:`characteristic_polynomial` (the
    polynomial behind the ``stable`` column of :func:`paperlib.orientation.simulate_cases`), found
    as the eigenvalues of the companion matrices of all cases at once
    (``numpy.linalg.eigvals`` on a stack; ``numpy.roots`` would take one
    polynomial at a time).

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); the controller's model of each case is
        :func:`paperlib.orientation.cases.perturbed_model` of it.
    cases : pandas.DataFrame
        Columns :data:`paperlib.orientation.CASE_COLUMNS` (noise and seed are irrelevant here).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(N, M)``, each row sorted by decreasing magnitude.
        Cases of lower order than the largest are padded with poles at 0
        (a delay adds poles at the origin, so these are genuine poles of the
        padded polynomial, and they never change the spectral radius).
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    return _poles_of(case_polynomials(model, validate_cases(cases)))


def _poles_of(poly):
    """Roots of each row of ``poly`` (in z^-1), sorted by decreasing magnitude (see loop_poles)."""
    # roots at 0 are split off exactly: as eigenvalues, a k-fold zero would come out
    # perturbed by eps^(1/k), which is 0.04 for the ten of a long delay; trailing
    # coefficients at rounding level (left by the deflation of 1 - z^-1) count as zero
    nonzero = np.abs(poly) > 1e-12 * np.abs(poly).max(axis=1, keepdims=True)
    orders = poly.shape[1] - 1 - np.argmax(nonzero[:, ::-1], axis=1)
    poles = np.zeros((len(poly), poly.shape[1] - 1), dtype=complex)
    for order in np.unique(orders[orders > 0]):          # a few distinct orders, not cases
        rows = np.flatnonzero(orders == order)
        companion = np.zeros((rows.size, order, order))
        companion[:, 0, :] = -poly[rows, 1:order + 1] / poly[rows, :1]
        companion[:, np.arange(1, order), np.arange(order - 1)] = 1.0
        poles[rows, :order] = np.linalg.eigvals(companion)
    poles = poles[:, :max(int(orders.max()), 0)]
    return np.take_along_axis(poles, np.argsort(-np.abs(poles), axis=1, kind="stable"), axis=1)


def spectral_radius(model: RobotModel, cases: pd.DataFrame) -> np.ndarray:
    """Largest pole magnitude of each case's linear loop (< 1: stable); see :func:`loop_poles`.

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line).
    cases : pandas.DataFrame
        Columns :data:`paperlib.orientation.CASE_COLUMNS`.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``, float, dimensionless (zeros if the loops have no poles).
    """
    poles = loop_poles(model, cases)
    return np.abs(poles[:, 0]) if poles.shape[1] else np.zeros(len(poles))

# ------------------------------------------------------------------ margins and sensitivity
def _z_tf(num, den, dt):
    """``num(z^-1) / den(z^-1)`` (coefficients in ascending powers of z^-1) as a control.tf in z."""
    control = lazy.python_control()

    n = max(len(num), len(den))
    num = np.pad(np.asarray(num, dtype=float), (0, n - len(num)))
    den = np.pad(np.asarray(den, dtype=float), (0, n - len(den)))
    return control.tf(num, den, dt)


def loop_polynomials(model: RobotModel, kp: float, ki: float, scheme: str = "none", *,
                     horizon: int | None = None, plant: RobotModel | None = None
                     ) -> dict[str, np.ndarray]:
    """The loop of one PI and compensator as polynomials in ``z^-1``, broken at the command ``u``.

    With ``C = ((Kp + Ki) - Kp z^-1) / (1 - z^-1)`` the PI, ``P = g z^-D / A``
    the plant's theta channel and ``M`` what the compensator feeds back per
    unit of the measured heading, the loop gain is ``L = C (M P + F)``: ``M =
    1, F = 0`` for the PI alone; ``M = alpha + beta z^-1`` and ``F`` the
    predictor's input terms (:func:`paperlib.prediction.predictor_coefficients`);
    ``M = 1`` and ``F = g (z^-(Dm-h) - z^-Dm) / Am`` for the Smith predictor.

    Parameters
    ----------
    model : RobotModel
        The controller's model (predictor, Smith predictor, weights).
    kp, ki : float
        PI gains [u per rad], [u per rad per sample].
    scheme : str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).
    plant : RobotModel, optional
        The plant (default ``model``: a perfect model).

    Returns
    -------
    dict
        Arrays in ascending powers of ``z^-1``: ``loop_num``, ``loop_den``
        (``L``), ``pi_num``, ``pi_den`` (``C``; ``Kp`` alone when ``Ki = 0``),
        ``meas`` (``M``) and ``inner_den`` (the denominator of ``M P + F``).
        Modes that cancel (the model's integrator in the Smith branch, the
        PI's integrator when ``Ki = 0``) are cancelled.
    """
    from ..prediction import channel_terms, predictor_coefficients

    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(SCHEMES)}.")
    plant = model if plant is None else plant
    weights = model.theta_input_weights()
    a1, a2, g, dm = channel_terms(model, weights)
    pa1, pa2, pg, pdel = channel_terms(plant, weights)
    h = int(scheme_horizon(scheme, dm, np.nan if horizon is None else horizon))
    A = np.array([1.0, -pa1, -pa2])
    Am = np.array([1.0, -a1, -a2])
    plant_num = np.zeros(pdel + 1)
    plant_num[pdel] = pg
    if scheme == "predictor":
        alpha, beta, c = predictor_coefficients(a1, a2, g, dm, h)
        meas = np.array([alpha[0], beta[0]])
        f_num, f_den = np.r_[0.0, c[0]], np.array([1.0])
    elif scheme == "smith":
        meas = np.array([1.0])
        f_num = np.zeros(dm + 1)
        if abs(a1 + a2 - 1.0) < 1e-9:
            # the model's integrator is shared with (z^-(Dm-h) - z^-Dm): cancel the hidden mode
            f_num[dm - h:dm] = g
            f_den = np.array([1.0, a2])
        else:
            f_num[dm - h] += g
            f_num[dm] -= g
            f_den = Am
    else:
        meas, f_num, f_den = np.array([1.0]), np.array([0.0]), np.array([1.0])
    # M P + F = (meas plant_num f_den + f_num A) / (A f_den)
    inner_num = _poly_sum(np.convolve(np.convolve(meas, plant_num), f_den), np.convolve(f_num, A))
    inner_den = np.convolve(A, f_den)
    if ki == 0:            # a P loop: the velocity form's integrator cancels
        pi_num, pi_den = np.array([float(kp)]), np.array([1.0])
    else:
        pi_num, pi_den = np.array([kp + ki, -kp]), np.array([1.0, -1.0])
    return {"loop_num": np.convolve(pi_num, inner_num), "loop_den": np.convolve(pi_den, inner_den),
            "pi_num": pi_num, "pi_den": pi_den, "meas": meas, "inner_den": inner_den}


def _poly_sum(a, b):
    n = max(len(a), len(b))
    return np.pad(a, (0, n - len(a))) + np.pad(b, (0, n - len(b)))


def _spectral_radius_of(poly):
    poly = np.trim_zeros(np.asarray(poly, dtype=float), "b")
    return np.abs(np.roots(poly)).max() if len(poly) > 1 else 0.0


def _python_control_margins(control, L, dt):
    """python-control's margins of ``L``: gain margin, phase margin, stability margin, crossover.

    One call of ``stability_margins`` with every crossing; the phase margin and
    the stability margin are its smallest, as python-control reports them. The
    gain margin is read at the phase crossings one by one, as python-control's
    own minimum is unreliable for these loops at both ends of the band: at
    w -> 0 the double pole at z = 1 (the PI's integrator and the heading's)
    holds the phase at -180 deg, and the rounding of that double pole makes a
    crossing appear there or not (a gain margin of 0 or of inf for one loop,
    written two ways); at the Nyquist frequency (z = -1) ``L`` is real and a
    crossing there is missed. So the crossings above 1e-3 rad per sample are
    kept and z = -1 is added when ``L(-1) < 0``.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)     # its fallback to the frd method
        gms, pms, sms, wpcs, wgcs, _ = control.stability_margins(L, method="poly",
                                                                returnall=True)
    found = [float(g) for g, w in zip(np.atleast_1d(gms), np.atleast_1d(wpcs), strict=True)
             if w * dt > 1e-3]
    nyquist = complex(L(-1.0))
    if nyquist.real < 0 and abs(nyquist.imag) < 1e-12 * max(1.0, abs(nyquist)):
        found.append(1.0 / abs(nyquist))
    pms, wgcs = np.atleast_1d(pms), np.atleast_1d(wgcs)
    pm, wgc = (float(pms.min()), float(wgcs[pms.argmin()])) if pms.size else (np.inf, np.nan)
    sm = float(np.min(sms)) if np.size(sms) else np.inf
    return min(found, default=np.inf), pm, sm, wgc


def loop_margins(model: RobotModel, loops: pd.DataFrame, *, plant: RobotModel | None = None,
                 max_gain: float = 1e3, max_extra_delay: int = 200,
                 n_noise: int = 4000) -> pd.DataFrame:
    """Gain, phase and delay margins, peak sensitivity and noise-to-command gain of PI loops.

    The margins of ``L`` (:func:`loop_polynomials`) by python-control's
    ``stability_margins`` on the discrete transfer function, beside two exact
    computations from the characteristic polynomial ``den(L) + k num(L)``:
    ``gain_margin_exact``, the factor on ``L`` at which a closed-loop pole
    reaches the unit circle (bisection of the largest root magnitude), and
    ``delay_margin_exact``, the most whole samples of extra delay the loop
    stays stable with (a discrete loop can only be delayed by whole samples;
    ``phase margin / crossover`` is the continuous bound).

    Parameters
    ----------
    model : RobotModel
        The controller's model.
    loops : pandas.DataFrame
        One row per loop, indexed by a label, with ``scheme``, ``kp`` [u per
        rad], ``ki`` [u per rad per sample] and optionally ``horizon``.
    plant : RobotModel, optional
        The plant (default ``model``).
    max_gain : float
        Largest factor searched for the exact gain margin.
    max_extra_delay : int
        Largest extra delay searched [samples].
    n_noise : int
        Samples of the impulse responses behind ``noise_to_command``.

    Returns
    -------
    pandas.DataFrame
        One row per loop: ``gain_margin`` (a factor, from python-control's phase
        crossings above 1e-3 rad per sample and the crossing at z = -1, where
        python-control alone gives 0 or inf for a loop with two integrators),
        ``gain_margin_exact``, ``phase_margin`` [deg], ``crossover``
        [rad/sample], ``delay_margin`` [samples, phase margin / crossover],
        ``delay_margin_exact`` [whole samples], ``peak_sensitivity`` (max
        ``|S|``, ``S = 1 / (1 + L)``) and ``noise_to_command``: the rms of
        ``u`` per rms of white camera noise on the heading [u per rad], the
        2-norm of ``-C M / (1 + L)``.
    """
    control = lazy.python_control()

    rows = {}
    for label, row in loops.iterrows():
        h = row.get("horizon", np.nan)
        p = loop_polynomials(model, float(row["kp"]), float(row["ki"]), str(row["scheme"]),
                             horizon=None if pd.isna(h) else int(h), plant=plant)
        num, den = p["loop_num"], p["loop_den"]
        L = _z_tf(num, den, model.dt)
        gm, pm, sm, wgc = _python_control_margins(control, L, model.dt)
        closed = _poly_sum(den, num)
        if not schur_stable(closed[None, :])[0]:
            raise ValueError(f"loop {label!r} is unstable; margins are defined for stable loops.")

        def stable_at(k, num=num, den=den):
            """Whether the loop with its gain scaled by ``k`` is stable.

            Parameters
            ----------
            k : float
                Gain factor (dimensionless).
            num, den : numpy.ndarray
                Loop numerator and denominator in ``z^-1`` (bound to this loop).

            Returns
            -------
            bool
                Spectral radius of ``den + k num`` below 1.
            """
            return _spectral_radius_of(_poly_sum(den, k * num)) < 1.0

        lo, hi = 1.0, max_gain
        if stable_at(hi):
            gm_exact = np.inf
        else:
            for _ in range(60):
                mid = np.sqrt(lo * hi)
                lo, hi = (mid, hi) if stable_at(mid) else (lo, mid)
            gm_exact = np.sqrt(lo * hi)
        extra = 0
        while extra < max_extra_delay and _spectral_radius_of(
                _poly_sum(den, np.r_[np.zeros(extra + 1), num])) < 1.0:
            extra += 1
        # noise n on the measured heading -> u = -C M n / (1 + L)
        t_num = np.convolve(np.convolve(p["pi_num"], p["meas"]), p["inner_den"])
        signal = lazy.scipy_signal()

        impulse = signal.lfilter(t_num, closed, np.r_[1.0, np.zeros(n_noise - 1)])
        rows[label] = {"gain_margin": float(gm), "gain_margin_exact": float(gm_exact),
                       "phase_margin": float(pm), "crossover": float(wgc * model.dt),
                       "delay_margin": float(np.radians(pm) / (wgc * model.dt)),
                       "delay_margin_exact": int(extra), "peak_sensitivity": float(1.0 / sm),
                       "noise_to_command": float(np.sqrt(np.sum(impulse ** 2)))}
    return pd.DataFrame(rows).T
