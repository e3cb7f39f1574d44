"""Root locus of ``1 + K G = 0``: the critical gain, the branches and the poles on them.

The paper's Figs. 6 and 7 draw the locus of eq. (6) with and without the dead
time and read off the gain at which a branch leaves the unit circle (0.07 and
0.44). :func:`paperlib.orientation.stability.critical_gain` computes that gain exactly;
:func:`locus_branches` gives the branches as a table for a figure; :func:`poles_at_gain` and
:func:`critical_poles` give the closed-loop poles at one gain. The stability tests
themselves (Schur test, critical gains) live in :mod:`paperlib.orientation.stability`.

Which gain is "K"?
    :meth:`paperlib.model.RobotModel.theta_tf` with ``single_input=True``
    already contains the channel gain ``K = 2`` of eq. (6). The paper's locus
    gain multiplies the *monic-gain* ``z^-7 / ((z - 1)(z - 0.564))``;
    :func:`monic_theta_tf` returns that transfer function, so
    ``stability.critical_gain(monic_theta_tf(PAPER_MODEL, extra_delay=1))`` is the
    paper's 0.0728. The critical gain of ``theta_tf(..., single_input=True)``
    itself is 0.0364 = 0.0728 / 2: it is the largest *proportional controller
    gain* [u per rad] of the loop that feeds the single signal ``u``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import lazy
from .stability import critical_gain, siso_polynomials

if TYPE_CHECKING:
    import control
    import pandas as pd

    from ..model import RobotModel

__all__ = ["LOCUS_POINTS", "RootLocus", "critical_poles", "dead_time_locus", "delay_free_locus",
           "locus_branches", "locus_gains", "locus_map", "monic_theta_tf", "poles_at_gain"]

#: Locus gains per branch of :func:`locus_gains` (log-spaced around the critical gain).
LOCUS_POINTS = 200


def monic_theta_tf(model: RobotModel, extra_delay: int = 0) -> control.TransferFunction:
    """The orientation channel of eq. (6) divided by its gain: the locus of the paper.

    ``model.theta_tf(extra_delay, single_input=True) / model.theta_gain()``, so
    for eq. (5) with ``extra_delay=1`` it is ``z^-7 / ((z - 1)(z - 0.564))``.

    Parameters
    ----------
    model : paperlib.model.RobotModel
    extra_delay : int
        Samples of delay added to the model's own (the paper's eq. 6 is 1).

    Returns
    -------
    control.TransferFunction
    """
    return model.theta_tf(extra_delay=extra_delay, single_input=True) / model.theta_gain()


def poles_at_gain(sys: control.LTI, gain: float) -> np.ndarray:
    """Closed-loop poles of ``1 + gain G = 0`` (roots of ``den + gain num``).

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO open loop.
    gain : float
        Locus gain ``K`` (same units as for :func:`critical_gain`).

    Returns
    -------
    numpy.ndarray
        Complex poles, sorted by decreasing magnitude.
    """
    num, den, _ = siso_polynomials(sys)
    if not np.isfinite(gain):
        raise ValueError(f"gain must be finite, got {gain!r}; critical_gain returns inf when "
                         "the locus never reaches the boundary.")
    roots = np.roots(np.polyadd(den, gain * num))
    return roots[np.argsort(-np.abs(roots), kind="stable")]


def critical_poles(sys: control.LTI) -> np.ndarray:
    """Closed-loop poles at :func:`critical_gain` (empty array when it is ``inf``).

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO open loop.

    Returns
    -------
    numpy.ndarray
        Complex poles of ``den + K_crit num``, sorted by decreasing magnitude
        (:func:`poles_at_gain`); shape ``(0,)`` when the critical gain is ``inf``.
    """
    k = critical_gain(sys)
    if math.isinf(k):
        return np.array([], dtype=complex)
    return poles_at_gain(sys, k)


def locus_branches(sys: control.LTI, gains: ArrayLike | None = None) -> pd.DataFrame:
    """The root-locus branches as a long table, from :func:`control.root_locus_map`.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO open loop.
    gains : array_like, optional
        Locus gains; default: python-control's choice, with the critical gain
        added so that the crossing is on the curve.

    Returns
    -------
    pandas.DataFrame
        Columns ``gain, branch, real, imag`` (one row per gain and branch).
        The open-loop poles and zeros are in ``df.attrs["poles"]`` and
        ``df.attrs["zeros"]``, the critical gain in ``df.attrs["critical_gain"]``.
    """
    control = lazy.python_control()
    import pandas as pd

    siso_polynomials(sys)
    k_c = critical_gain(sys)
    if gains is not None:
        gains = np.asarray(gains, dtype=float)
        if gains.ndim != 1 or not np.isfinite(gains).all() or (gains < 0).any():
            raise ValueError("gains must be a 1-D array of finite gains >= 0.")
    else:
        gains = control.root_locus_map(sys).gains
        gains = np.unique(np.r_[gains[np.isfinite(gains)], [k_c] if np.isfinite(k_c) else []])
    data = control.root_locus_map(sys, gains=gains)
    loci = np.asarray(data.loci)
    n_gain, n_branch = loci.shape
    table = pd.DataFrame({
        "gain": np.repeat(np.asarray(data.gains, dtype=float), n_branch) + 0.0,   # no -0.0
        "branch": np.tile(np.arange(n_branch), n_gain),
        "real": loci.real.ravel(),
        "imag": loci.imag.ravel(),
    })
    table.attrs["poles"] = np.asarray(data.poles)
    table.attrs["zeros"] = np.asarray(data.zeros)
    table.attrs["critical_gain"] = k_c
    table.attrs["discrete"] = bool(sys.isdtime())
    return table


def locus_gains(sys: control.LTI, points: int = LOCUS_POINTS) -> np.ndarray:
    """Gains for a smooth drawing of the locus of ``1 + K G = 0``.

    Log-spaced from far below to far beyond the critical gain, a linear grid up
    to twice the critical gain, the critical gain itself, and clusters at the
    break-away gains (where two real branches meet and the poles move as the
    square root of the gain, so an even grid leaves a visible corner).

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO open loop.
    points : int
        Gains of the log-spaced and of the linear grid, each.

    Returns
    -------
    numpy.ndarray
        Sorted unique gains ``>= 0``.
    """
    num, den, _ = siso_polynomials(sys)
    k_c = critical_gain(sys)
    scale = k_c if math.isfinite(k_c) else 1.0
    gains = [np.geomspace(1e-7 * scale, 1e4 * scale, points), np.linspace(0.0, 2 * scale, points)]
    if math.isfinite(k_c):
        gains.append([k_c])
    # break-away points: real roots of num den' - den num' (dK/dz = 0 with K = -den/num)
    candidates = np.roots(np.polysub(np.polymul(num, np.polyder(den)),
                                     np.polymul(den, np.polyder(num))))
    offsets = np.r_[-np.geomspace(1e-1, 1e-8, 40), 0.0, np.geomspace(1e-8, 1e-1, 40)]
    for z in candidates[np.abs(candidates.imag) < 1e-9].real:
        k_b = -np.polyval(den, z) / np.polyval(num, z)
        if np.isfinite(k_b) and k_b > 0:
            gains.append(k_b * (1.0 + offsets))
    return np.unique(np.concatenate([np.ravel(g) for g in gains]))


@dataclass(frozen=True, eq=False)
class RootLocus:
    """A computed root locus of ``1 + K G = 0``: what :mod:`paperlib.figures` draws.

    Attributes
    ----------
    branches : pandas.DataFrame
        Columns ``gain, branch, real, imag`` (:func:`locus_branches`).
    poles, zeros : numpy.ndarray
        Open-loop poles and zeros (complex).
    critical_gain : float
        :func:`critical_gain` (``inf`` when no branch reaches the boundary).
    crossing_poles : numpy.ndarray
        The closed-loop poles *on* the boundary at the critical gain (empty when it is ``inf``).
    discrete : bool
        Whether ``G`` is discrete (boundary: the unit circle).
    dead_time : int or None
        ``n`` of ``z^-n`` of eq. (6) when built by :func:`dead_time_locus` or
        :func:`delay_free_locus` [samples].
    velocity_pole : float or None
        The theta line's velocity pole ``p`` of ``(z - 1)(z - p)`` in the same case.
    """

    branches: object
    poles: np.ndarray
    zeros: np.ndarray
    critical_gain: float
    crossing_poles: np.ndarray
    discrete: bool
    dead_time: int | None = None
    velocity_pole: float | None = None

    def to_pandas(self) -> pd.DataFrame:
        """The branches as a long table (a copy): ``gain, branch, real, imag``.

        Returns
        -------
        pandas.DataFrame
            A copy of :attr:`branches`: one row per gain and branch, the pole's
            real and imaginary parts (dimensionless, z-plane).
        """
        return self.branches.copy()


def locus_map(sys: control.LTI, gains: ArrayLike | None = None,
              points: int = LOCUS_POINTS) -> RootLocus:
    """The root locus of ``1 + K G = 0`` with its marked points, ready to draw.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO open loop ``G`` (without the locus gain ``K``).
    gains : array_like, optional
        Locus gains; default :func:`locus_gains` (``points`` per grid).
    points : int
        See :func:`locus_gains`.

    Returns
    -------
    RootLocus
    """
    if gains is None:
        gains = locus_gains(sys, points)
    branches = locus_branches(sys, gains=gains)
    k_c = branches.attrs["critical_gain"]
    crossing = np.array([], dtype=complex)
    if math.isfinite(k_c):
        at_limit = poles_at_gain(sys, k_c)
        distance = (np.abs(np.abs(at_limit) - 1) if branches.attrs["discrete"]
                    else np.abs(at_limit.real))
        crossing = at_limit[distance < 1e-6]
    return RootLocus(branches=branches, poles=branches.attrs["poles"],
                     zeros=branches.attrs["zeros"], critical_gain=k_c, crossing_poles=crossing,
                     discrete=branches.attrs["discrete"])


def _theta_locus(model, loop_model, extra_delay, points):
    sys = monic_theta_tf(loop_model, extra_delay=extra_delay)
    result = locus_map(sys, points=points)
    n = max(loop_model.delay + int(extra_delay) - 2, 0)
    p = float(model.dynamics().loc["theta", "pole_velocity"])
    return RootLocus(**{**result.__dict__, "dead_time": n, "velocity_pole": p})


def dead_time_locus(model: RobotModel, extra_delay: int = 1,
                    points: int = LOCUS_POINTS) -> RootLocus:
    """The locus of Fig. 6: eq. (6) with the dead time, ``z^-n / ((z - 1)(z - p))``.

    Parameters
    ----------
    model : paperlib.model.RobotModel
    extra_delay : int
        Samples added to the model's delay (1 gives the paper's ``z^-7`` for ``d = 8``).
    points : int
        See :func:`locus_gains`.

    Returns
    -------
    RootLocus
        With ``dead_time = d + extra_delay - 2`` and the model's velocity pole.
    """
    return _theta_locus(model, model, extra_delay, points)


def delay_free_locus(model: RobotModel, points: int = LOCUS_POINTS) -> RootLocus:
    """The locus of Fig. 7: eq. (6) without the dead time, ``1 / ((z - 1)(z - p))``.

    The theta line with delay ``d = 2`` has no ``z^-n`` left: its ``z^-2`` is
    absorbed by the ``z^2`` of the denominator.

    Parameters
    ----------
    model : paperlib.model.RobotModel
    points : int
        See :func:`locus_gains`.

    Returns
    -------
    RootLocus
        With ``dead_time = 0``.
    """
    return _theta_locus(model, model.with_changes(delay=2), 0, points)
