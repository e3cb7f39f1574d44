"""Root locus of ``1 + K G = 0``: the critical gain, the branches and the poles on them.

The paper's Figs. 6 and 7 draw the locus of eq. (6) with and without the dead
time and read off the gain at which a branch leaves the unit circle (0.07 and
0.44). :func:`critical_gain` computes that gain exactly; :func:`locus_branches`
gives the branches as a table for a figure; :func:`poles_at_gain` and
:func:`critical_poles` give the closed-loop poles at one gain.

Which gain is "K"?
    :meth:`paperlib.model.RobotModel.theta_tf` with ``single_input=True``
    already contains the channel gain ``K = 2`` of eq. (6). The paper's locus
    gain multiplies the *monic-gain* ``z^-7 / ((z - 1)(z - 0.564))``;
    :func:`monic_theta_tf` returns that transfer function, so
    ``critical_gain(monic_theta_tf(PAPER_MODEL, extra_delay=1))`` is the
    paper's 0.0728. The critical gain of ``theta_tf(..., single_input=True)``
    itself is 0.0364 = 0.0728 / 2: it is the largest *proportional controller
    gain* [u per rad] of the loop that feeds the single signal ``u``.
"""

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["LOCUS_POINTS", "RootLocus", "critical_gain", "critical_gain_of_polynomials",
           "critical_poles", "dead_time_locus", "delay_free_locus", "locus_branches",
           "locus_gains", "locus_map", "monic_theta_polynomials", "monic_theta_tf",
           "poles_at_gain", "schur_stable"]

#: Locus gains per branch of :func:`locus_gains` (log-spaced around the critical gain).
LOCUS_POINTS = 200

#: Frequencies on the grid that brackets the crossings (per unit of the half circle).
_GRID = 20001


def _siso_polynomials(sys):
    """Numerator and denominator (highest power first) of a SISO LTI system, and its dt."""
    import control  # imported on first use: ``import paperlib`` does not pay its 3 s

    if isinstance(sys, control.StateSpace):
        sys = control.ss2tf(sys)
    if not isinstance(sys, control.TransferFunction):
        raise ValueError(f"sys must be a python-control TransferFunction or StateSpace, got "
                         f"{type(sys).__name__}; build it with control.tf(num, den[, dt]).")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"sys must be SISO, got {sys.noutputs} outputs x {sys.ninputs} inputs; "
                         "pick one channel, e.g. sys[0, 0], or use theta_tf(single_input=True).")
    num = np.trim_zeros(np.atleast_1d(np.asarray(sys.num[0][0], dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(sys.den[0][0], dtype=float)), "f")
    if num.size == 0 or not np.any(num):
        raise ValueError("sys has a zero numerator; 1 + K G = 0 has no locus to follow.")
    if not (np.isfinite(num).all() and np.isfinite(den).all()):
        raise ValueError("sys has NaN or inf coefficients; give a finite transfer function.")
    return num, den, bool(sys.isdtime())


def monic_theta_tf(model, extra_delay=0):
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


def monic_theta_polynomials(model, extra_delay=0):
    """Numerator and denominator of :func:`monic_theta_tf`, without python-control.

    ``(z^(2-d) padding, z^(d-2) (z^2 - a1 z - a2))``: the locus of the paper as
    polynomials for :func:`critical_gain_of_polynomials`.
    """
    num, den = model.theta_polynomials(extra_delay, single_input=True)
    return num / model.theta_gain(), den


def _crossing_gain(num, den, point):
    """K = -den/num at a point of the stability boundary (complex)."""
    return -np.polyval(den, point) / np.polyval(num, point)


def critical_gain(sys):
    """Smallest gain K > 0 at which a root of ``1 + K G = 0`` reaches the stability boundary.

    The boundary is the unit circle for a discrete ``sys`` and the imaginary
    axis for a continuous one. At a boundary point ``p`` (``p = e^{jw}`` or
    ``p = jw``) the characteristic polynomial ``den + K num`` vanishes for the
    single gain ``K(w) = -den(p) / num(p)``, which must be real. The crossings
    are therefore the zeros of ``Im K(w)``, computed as
    ``Im(den(p) conj(num(p)))``. They are bracketed by the sign changes of this
    function on a fine frequency grid, joined by the boundary roots of the
    polynomial ``den(z) num(1/z) - num(z) den(1/z)`` (discrete) or of the real
    polynomial in ``w`` (continuous) so that tangencies are not missed, and
    refined with Brent's method; the real points ``z = +-1`` (``s = 0``) are
    checked directly. The smallest positive real ``K`` among them is returned.

    A margin routine is not used on purpose: a gain margin picks one phase
    crossover, which need not be the first crossing of the locus.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO open loop ``G``, discrete or continuous.

    Returns
    -------
    float
        The critical gain, ``math.inf`` if no branch reaches the boundary for
        any ``K > 0``. For an open loop that is unstable, this can be the gain
        at which the closed loop *becomes* stable (the first crossing).

    Raises
    ------
    ValueError
        ``sys`` is not a python-control LTI system, is not SISO, or has a zero
        numerator.

    Examples
    --------
    >>> import control
    >>> round(critical_gain(control.tf([1], [1, 3, 2, 0])), 6)   # K / (s (s+1) (s+2))
    6.0
    """
    return critical_gain_of_polynomials(*_siso_polynomials(sys))


def critical_gain_of_polynomials(num, den, discrete=True):
    """:func:`critical_gain` of ``G = num / den`` given as polynomials (highest power first).

    The same computation without building a python-control system (whose
    import costs seconds); ``discrete`` selects the unit circle (True) or the
    imaginary axis (False) as the stability boundary.
    """
    from scipy.optimize import brentq

    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if num.size == 0 or not np.any(num):
        raise ValueError("the numerator is zero; 1 + K G = 0 has no locus to follow.")
    if not (np.isfinite(num).all() and np.isfinite(den).all()):
        raise ValueError("num or den has NaN or inf coefficients; give finite polynomials.")
    scale = np.abs(den).max() / np.abs(num).max()
    tiny = 1e-9 * scale
    candidates = []

    def add(point):
        k = _crossing_gain(num, den, point)
        if np.isfinite(k) and abs(k.imag) <= 1e-6 * max(abs(k.real), tiny) and k.real > tiny:
            candidates.append(float(k.real))

    if discrete:
        def boundary(w):
            return np.exp(1j * w)
        span = (0.0, math.pi)
        for point in (1.0, -1.0):
            if np.polyval(num, point) != 0:
                add(complex(point))
        # den(z) num(1/z) - num(z) den(1/z), times z^n: its unit-circle roots hold every crossing
        n = max(len(num), len(den)) - 1
        numr = np.r_[np.zeros(n + 1 - len(num)), num]
        denr = np.r_[np.zeros(n + 1 - len(den)), den]
        poly = np.polysub(np.polymul(denr, numr[::-1]), np.polymul(numr, denr[::-1]))
        extra = _boundary_roots(poly, lambda r: abs(abs(r) - 1), np.angle)
    else:
        # w in [0, inf) mapped to phi in [0, pi/2) with w = tan(phi)
        def boundary(phi):
            return 1j * np.tan(phi)
        span = (0.0, math.pi / 2)
        if np.polyval(num, 0.0) != 0:
            add(0j)
        # Im(den(jw) conj(num(jw))) is a real polynomial in w
        jd = den * (1j ** np.arange(len(den) - 1, -1, -1))
        jn = num * (1j ** np.arange(len(num) - 1, -1, -1))
        poly = np.polymul(jd, np.conj(jn)).imag
        extra = _boundary_roots(poly, lambda r: abs(r.imag), lambda r: np.arctan(r.real))

    def im_part(w):
        p = boundary(w)
        return float((np.polyval(den, p) * np.conj(np.polyval(num, p))).imag)

    grid = np.linspace(*span, _GRID)[1:-1]
    points = boundary(grid)
    values = (np.polyval(den, points) * np.conj(np.polyval(num, points))).imag
    brackets = [(grid[i], grid[i + 1]) for i in np.flatnonzero(np.sign(values[:-1])
                                                                * np.sign(values[1:]) < 0)]
    step = grid[1] - grid[0]
    for w in extra:
        if span[0] < w < span[1]:
            lo, hi = max(w - step, span[0] + 1e-15), min(w + step, span[1] - 1e-15)
            if im_part(lo) * im_part(hi) < 0:
                brackets.append((lo, hi))
            else:                                 # a tangency: keep the polished root
                add(boundary(w))
    for lo, hi in brackets:
        if im_part(lo) == 0:
            add(boundary(lo))
            continue
        w = brentq(im_part, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        add(boundary(w))
    return min(candidates) if candidates else math.inf


def _boundary_roots(poly, distance, to_frequency):
    """Roots of ``poly`` that lie (numerically) on the boundary, as frequencies."""
    poly = np.trim_zeros(np.asarray(poly, dtype=float), "f")
    if poly.size < 2 or not np.any(poly):
        return []
    roots = np.roots(poly)
    return [float(to_frequency(r)) for r in roots if distance(r) < 1e-6]


def poles_at_gain(sys, gain):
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
    num, den, _ = _siso_polynomials(sys)
    if not np.isfinite(gain):
        raise ValueError(f"gain must be finite, got {gain!r}; critical_gain returns inf when "
                         "the locus never reaches the boundary.")
    roots = np.roots(np.polyadd(den, gain * num))
    return roots[np.argsort(-np.abs(roots), kind="stable")]


def critical_poles(sys):
    """Closed-loop poles at :func:`critical_gain` (empty array when it is ``inf``)."""
    k = critical_gain(sys)
    if math.isinf(k):
        return np.array([], dtype=complex)
    return poles_at_gain(sys, k)


def locus_branches(sys, gains=None):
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
    import control
    import pandas as pd

    _siso_polynomials(sys)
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


def schur_stable(coefficients):
    """Whether every root of each polynomial lies strictly inside the unit circle.

    The Schur-Cohn (Jury) test by the step-down recursion of the reflection
    coefficients, vectorised over rows: a polynomial is Schur stable if and
    only if every reflection coefficient has magnitude below 1. Written out
    because numpy and scipy offer only root finding, one polynomial at a
    time.

    Parameters
    ----------
    coefficients : array_like
        Shape ``(N, M + 1)`` (or ``(M + 1,)``): ``c0 z^M + c1 z^(M-1) + ... + cM``,
        i.e. ``c0 + c1 z^-1 + ... + cM z^-M``; ``c0`` must be non-zero.
        Trailing zeros (roots at 0) are allowed.

    Returns
    -------
    numpy.ndarray of bool
        Shape ``(N,)`` (or a bool for one polynomial).
    """
    c = np.asarray(coefficients, dtype=float)
    single = c.ndim == 1
    c = np.atleast_2d(c)
    if c.ndim != 2 or c.shape[1] < 1:
        raise ValueError("coefficients must be a 2-D array, one polynomial per row.")
    finite = np.isfinite(c).all(axis=1)
    lead = c[:, 0]
    if (finite & (lead == 0)).any():
        raise ValueError("a polynomial has a zero leading coefficient c0; trim leading zeros.")
    a = np.where(finite[:, None], c / np.where(lead == 0, 1.0, lead)[:, None], 0.0)
    stable = finite.copy()
    for m in range(a.shape[1] - 1, 0, -1):
        k = a[:, m]
        stable &= np.abs(k) < 1.0
        k = np.where(stable, k, 0.0)
        a = (a[:, :m] - k[:, None] * a[:, m:0:-1]) / (1.0 - k * k)[:, None]
    return bool(stable[0]) if single else stable


def locus_gains(sys, points=LOCUS_POINTS):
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
    num, den, _ = _siso_polynomials(sys)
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

    def to_pandas(self):
        """The branches as a long table (a copy): ``gain, branch, real, imag``."""
        return self.branches.copy()


def locus_map(sys, gains=None, points=LOCUS_POINTS):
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


def dead_time_locus(model, extra_delay=1, points=LOCUS_POINTS):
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


def delay_free_locus(model, points=LOCUS_POINTS):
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
