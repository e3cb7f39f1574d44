"""Linear analysis of the orientation loops: the Schur test, characteristic polynomials, loop
poles, critical gains (of a transfer function, of the loops and against the delay).

Everything here ignores saturation and quantisation, as any linear analysis
does; :func:`paperlib.orientation.runners.simulate_cases` reports the same ``stable`` flag
from :func:`characteristic_polynomial` beside its nonlinear runs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import lazy
from ..datasets.schema import check_whole_numbers
from ..model import RobotModel
from .cases import controller_for_cases, make_cases, validate_cases
from .controller import LoopController, scheme_horizon
from .schemes import SCHEMES

if TYPE_CHECKING:
    import control

__all__ = ["case_polynomials", "characteristic_polynomial", "critical_gain",
           "critical_gain_of_polynomials", "critical_gain_table", "critical_gain_vs_delay",
           "critical_kp", "loop_critical_gain", "monic_theta_polynomials", "schur_stable",
           "siso_polynomials"]


def _poly_mul(a, b):
    """Product of polynomials in z^-1 given per case as rows: (N, la) x (N, lb)."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1))
    for j in range(b.shape[1]):
        out[:, j:j + a.shape[1]] += a * b[:, j:j + 1]
    return out


def _poly_add(*polys):
    length = max(p.shape[1] for p in polys)
    out = np.zeros((polys[0].shape[0], length))
    for p in polys:
        out[:, :p.shape[1]] += p
    return out


def _delay_poly(gain, lag, length):
    """``gain z^-lag`` as rows of length ``length`` (lag per case)."""
    out = np.zeros((gain.size, length))
    out[np.arange(gain.size), lag] = gain
    return out


def characteristic_polynomial(controller: LoopController, plant_a1: ArrayLike, plant_a2: ArrayLike,
                              plant_gain: ArrayLike, plant_delay: ArrayLike) -> np.ndarray:
    """Characteristic polynomial of the unsaturated closed loop, per case, in ``z^-1``.

    Row ``i`` holds ``c0, c1, ...`` of ``c0 + c1 z^-1 + ...`` (``c0 = 1``);
    the loop is stable when every root of ``z^M c(1/z)`` is inside the unit
    circle (:func:`schur_stable`). With ``A`` the plant's
    ``1 - a1 z^-1 - a2 z^-2``, ``Am`` the controller model's, ``N_c = (Kp + Ki) -
    Kp z^-1`` the PI, ``F`` the predictor's input terms and ``S`` the Smith
    branch::

        (1 - z^-1) A Am + N_c [F A Am + (alpha + beta z^-1) g z^-D Am + S A]

    The Smith branch ``g (z^-(Dm-h) - z^-Dm) / Am`` shares the model's
    integrator with ``(1 - z^-h)``; when the model has ``a1 + a2 = 1`` the
    common factor is cancelled (it is a hidden, marginal mode). With ``Ki = 0``
    the velocity form's integrator only holds the initial offset (also hidden,
    also cancelled). Saturation and quantisation are ignored, as in any linear
    analysis.

    Parameters
    ----------
    controller : paperlib.orientation.controller.LoopController
    plant_a1, plant_a2 : array_like
        The plant's theta-line coefficients.
    plant_gain : array_like
        The plant's channel gain with the controller's weights [rad per u].
    plant_delay : array_like of int
        The plant's true delay [samples].

    Returns
    -------
    numpy.ndarray
        Shape ``(N, M + 1)``.
    """
    n = controller.n_cases
    pa1, pa2, pg, pd_ = (np.broadcast_to(np.asarray(v, dtype=float), (n,))
                         for v in (plant_a1, plant_a2, plant_gain, plant_delay))
    pd_ = pd_.astype(int)
    plant_den = np.column_stack([np.ones(n), -pa1, -pa2])
    smith = controller.scheme == "smith"
    pred = controller.scheme == "predictor"
    h = controller.horizon
    dm = controller.delay
    unit = np.abs(controller.a1 + controller.a2 - 1.0) < 1e-9
    deflate = smith & unit
    am = np.column_stack([np.ones(n), np.where(smith, -controller.a1, 0.0),
                          np.where(smith, -controller.a2, 0.0)])
    am = np.where(deflate[:, None], np.column_stack([np.ones(n), controller.a2, np.zeros(n)]),
                  am)
    length = int(max(pd_.max(), dm.max())) + 2
    # Smith numerator: g (z^-(Dm-h) - z^-Dm), or g z^-(Dm-h) (1 + ... + z^-(h-1)) deflated
    s_num = np.zeros((n, length))
    rows = np.arange(n)
    g_s = np.where(smith, controller.gain, 0.0)
    for j in range(int(h.max()) + 1 if h.size else 1):
        active = smith & (j < h)
        s_num[rows[active], (dm - h + j)[active]] += np.where(deflate, g_s, 0.0)[active]
    plain = smith & ~deflate
    s_num[rows[plain], (dm - h)[plain]] += g_s[plain]
    s_num[rows[plain], dm[plain]] -= g_s[plain]
    if controller.uses_predictor:
        alpha = np.where(pred, controller.predictor_alpha, 1.0)
        beta = np.where(pred, controller.predictor_beta, 0.0)
        c = controller.predictor_c * pred[:, None]
        f = np.column_stack([np.zeros(n), c])
    else:
        alpha, beta, f = np.ones(n), np.zeros(n), np.zeros((n, 1))
    nc = np.column_stack([controller.kp + controller.ki, -controller.kp])
    integ = np.column_stack([np.ones(n), -np.ones(n)])
    a_am = _poly_mul(plant_den, am)
    plant_num = _delay_poly(pg, pd_, int(pd_.max()) + 1)
    position = np.column_stack([alpha, beta])
    inner = _poly_add(_poly_mul(f, a_am), _poly_mul(_poly_mul(position, plant_num), am),
                      _poly_mul(s_num, plant_den))
    poly = _poly_add(_poly_mul(integ, a_am), _poly_mul(nc, inner))
    # Ki = 0: the velocity form's integrator only holds the initial offset, a hidden
    # marginal mode; (1 - z^-1) divides the polynomial and is cancelled.
    return _deflate_unit_root(poly, controller.ki == 0)


def _deflate_unit_root(poly, rows):
    """Divide the selected rows of ``poly`` (in z^-1) by ``1 - z^-1`` (synthetic division)."""
    if not rows.any():
        return poly
    out = poly.copy()
    quotient = np.cumsum(poly[rows], axis=1)      # d_i = c_i + d_{i-1}
    quotient[:, -1] = 0.0                         # the remainder, zero when divisible
    out[rows] = quotient
    return out


def case_polynomials(model: RobotModel, clean: pd.DataFrame) -> np.ndarray:
    """:func:`characteristic_polynomial` of every case of a validated case table.

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); each case's controller model is
        :func:`paperlib.orientation.cases.perturbed_model` of it.
    clean : pandas.DataFrame
        Cases checked by :func:`paperlib.orientation.cases.validate_cases`.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, M + 1)``: coefficients in ascending powers of ``z^-1``.
    """
    controller, (a1, a2, b1, b2), (w1, w2) = controller_for_cases(model, clean)
    return characteristic_polynomial(controller, a1, a2, b1 * w1 + b2 * w2,
                                     clean["true_delay"].to_numpy())


def critical_kp(model: RobotModel, cases: pd.DataFrame, kp_max: float = 5.0, n_grid: int = 200,
                tol: float = 1e-9) -> np.ndarray:
    """The proportional gain at which each case's linear loop loses stability.

    For every case (its ``kp`` column is ignored; ``ki``, the scheme, the
    delays and the model errors are kept), ``Kp`` is scanned on a geometric
    grid from ``1e-4 kp_max`` to ``kp_max``; between the first stable grid
    point and the first unstable one after it, the boundary is refined by
    bisection of the Schur-Cohn test (spectral radius below 1,
    :func:`schur_stable`), vectorised over the cases.
    With a perfect model and ``ki = 0`` this is :func:`loop_critical_gain`
    (the root-locus limit); with a wrong delay or gain in the predictor's
    model it is the limit no root locus of eq. (6) shows.

    Parameters
    ----------
    model : RobotModel
        The plant.
    cases : pandas.DataFrame
        Columns :data:`paperlib.orientation.cases.CASE_COLUMNS`.
    kp_max : float
        Largest gain searched [u per rad].
    n_grid : int
        Points of the scan (a stable interval narrower than a grid step can be missed).
    tol : float
        Relative width at which the bisection stops.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)`` [u per rad]; ``inf`` if still stable at ``kp_max``,
        NaN if no grid point is stable.
    """
    if not (np.isfinite(kp_max) and kp_max > 0):
        raise ValueError(f"kp_max must be a positive gain in u per rad, got {kp_max!r}.")
    if int(n_grid) != n_grid or n_grid < 2:
        raise ValueError(f"n_grid must be a whole number >= 2, got {n_grid!r}.")
    clean = validate_cases(cases)
    n = len(clean)
    # the characteristic polynomial is affine in Kp (the PI's numerator is Ki + Kp (1 - z^-1)
    # and nothing else depends on Kp): c(Kp) = c0 + Kp c1, built once, so the scan and the
    # bisection only run the Schur-Cohn test (schur_stable: spectral radius < 1,
    # without roots), with no case table rebuilt per step
    c0 = case_polynomials(model, clean.assign(kp=0.0))
    c1 = case_polynomials(model, clean.assign(kp=1.0)) - c0
    grid = np.geomspace(1e-4 * kp_max, kp_max, int(n_grid))
    scan = (c0[:, None, :] + grid[None, :, None] * c1[:, None, :]).reshape(n * grid.size, -1)
    stable = schur_stable(scan).reshape(n, grid.size)
    any_stable = stable.any(axis=1)
    lost = ~stable & (np.arange(grid.size)[None, :] >= np.argmax(stable, axis=1)[:, None])
    # the grid point before the first unstable one that follows the first stable one
    last_stable = np.where(lost.any(axis=1), np.argmax(lost, axis=1), grid.size) - 1
    never_lost = any_stable & (last_stable == grid.size - 1)
    search = any_stable & ~never_lost
    result = np.where(never_lost, np.inf, np.nan)
    if search.any():
        rows = np.flatnonzero(search)
        lo, hi = grid[last_stable[rows]], grid[last_stable[rows] + 1]
        while np.max((hi - lo) / hi) > tol:
            mid = 0.5 * (lo + hi)
            ok = schur_stable(c0[rows] + mid[:, None] * c1[rows])
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        result[rows] = 0.5 * (lo + hi)
    return result


def loop_critical_gain(model: RobotModel, scheme: str = "none", horizon: int | None = None
                       ) -> float:
    """Largest proportional gain [u per rad] of the nominal loop, from the root locus.

    With a perfect model, the predictor and the Smith predictor leave the
    delay ``D - horizon`` in the loop, so this is
    :func:`critical_gain` of the theta channel with that
    delay (``D`` for ``"none"``).

    Parameters
    ----------
    model : RobotModel
        Plant and controller model alike (perfect model); its delay is ``D`` [samples].
    scheme : {"none", "predictor", "smith"}
        The compensator.
    horizon : int, optional
        Steps compensated [samples]; default ``D - 1`` (ignored for ``"none"``).

    Returns
    -------
    float
        Critical ``Kp`` [u per rad] of the delay ``max(D - horizon, 1)``; ``math.inf``
        if the locus never reaches the unit circle.
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(SCHEMES)}.")
    h = int(scheme_horizon(scheme, model.delay, np.nan if horizon is None else horizon))
    remaining = max(model.delay - h, 1)
    # the polynomials of theta_tf(single_input=True), without importing python-control
    return critical_gain_of_polynomials(
        *model.with_changes(delay=remaining).theta_polynomials(single_input=True))


def critical_gain_vs_delay(model: RobotModel, delays: ArrayLike, extra_delay: int = 0
                           ) -> pd.DataFrame:
    """Stability limit of the orientation loop of eq. (6) against the delay.

    For each delay ``d`` the model's theta line is taken with input delay
    ``d`` (``model.with_changes(delay=d)``) plus ``extra_delay`` samples, and
    :func:`critical_gain` is applied to the monic channel
    :func:`paperlib.orientation.rootlocus.monic_theta_tf`, i.e. to
    ``z^-n / ((z - 1)(z - p))`` with ``n = d + extra_delay - 2`` (the
    difference equation ``theta_k = a1 theta_{k-1} + a2 theta_{k-2} + b u_{k-d}``
    absorbs two samples of ``z^-d`` in its ``z^2`` denominator).

    Parameters
    ----------
    model : paperlib.model.RobotModel
        Supplies the theta line (``a1, a2`` and the gain ``K``).
    delays : sequence of int
        Input delays ``d`` of eq. (4) [samples], each >= 1.
    extra_delay : int
        Samples of dead time added to every ``d`` (the paper's eq. 6 with
        ``z^-7`` is ``d = 8`` with ``extra_delay = 1``).

    Returns
    -------
    pandas.DataFrame
        One row per delay, columns ``delay`` (d) [samples], ``dead_time``
        (n, the power of ``z^-n`` in eq. 6) [samples], ``critical_gain``
        (the locus gain of the paper's Figs. 6 and 7, dimensionless) and
        ``controller_gain`` (``critical_gain / K``: the largest proportional
        gain from the heading error to ``u`` [1/rad]).

    Raises
    ------
    ValueError
        ``delays`` holds something other than whole numbers >= 1, or
        ``extra_delay`` is not a whole number >= 0.

    Examples
    --------
    >>> from paperlib.model import PAPER_MODEL
    >>> critical_gain_vs_delay(PAPER_MODEL, [8], extra_delay=1).round(4).to_dict("records")
    [{'delay': 8, 'dead_time': 7, 'critical_gain': 0.0728, 'controller_gain': 0.0364}]
    """
    delays = check_whole_numbers(delays, "delays", 1)
    if int(extra_delay) != extra_delay or extra_delay < 0:
        raise ValueError(f"extra_delay must be a whole number of samples >= 0, got "
                         f"{extra_delay!r}; use 0 for the model alone, 1 for the paper's eq. (6).")
    extra = int(extra_delay)
    limits = _locus_limits(model, delays + extra)
    return _limits_frame(model, delays, extra, limits)


def _locus_limits(model, totals):
    """Critical gain of the monic locus for each total input delay, one computation per value.

    The locus of ``d`` with ``extra`` samples is that of the delay ``d + extra`` alone
    (the same ``z^-(d + extra - 2) / ((z - 1)(z - p))``), so repeated totals share it.
    """
    # one exact root-locus computation per distinct delay (each a polynomial problem of its
    # own degree)
    known = {int(n): critical_gain_of_polynomials(
                 *monic_theta_polynomials(model.with_changes(delay=int(n))))
             for n in np.unique(totals)}
    return np.array([known[int(n)] for n in totals], dtype=float)


def _limits_frame(model, delays, extra, limits):
    return pd.DataFrame({"delay": delays, "dead_time": delays + extra - 2,
                         "critical_gain": limits,
                         "controller_gain": np.divide(limits, model.theta_gain())})


def critical_gain_table(model: RobotModel, delays: ArrayLike) -> pd.DataFrame:
    """Stability limits against the delay, in the paper's convention and in the loop's.

    Parameters
    ----------
    model : RobotModel
        The model whose delay is varied (its own delay is what a fixed
        predictor assumes).
    delays : array_like of int
        Delays ``d`` [samples], >= 1.

    Returns
    -------
    pandas.DataFrame
        One row per ``delay``: ``locus_gain`` (critical gain of the monic
        locus :func:`~paperlib.orientation.rootlocus.monic_theta_tf`, i.e. of
        ``z^-(d-2) / ((z - 1)(z - p))``, what the difference equation with
        ``d`` gives), ``locus_gain_paper`` (the same with the paper's one
        extra sample, ``z^-(d-1)``, as eq. (6) and Figs. 6-7), ``kp_plain``
        (the largest Kp [u per rad] of the PI loop, ``locus_gain`` divided by
        the channel gain), ``kp_predictor`` (a predictor whose model has the
        right delay and the full horizon: :func:`loop_critical_gain`) and
        ``kp_predictor_fixed`` (a predictor that keeps assuming
        ``model.delay`` while the plant has ``d``: :func:`critical_kp`).
    """
    delays = check_whole_numbers(np.atleast_1d(delays), "delays", 1)
    # the root-locus limits in both conventions: the paper's z^-(d-1) at d is the loop's
    # z^-(d-2) at d + 1, so each distinct total delay is computed once
    limits = _locus_limits(model, np.r_[delays, delays + 1])
    loop = _limits_frame(model, delays, 0, limits[:delays.size])
    # a predictor with the right delay and the full horizon d - 1 leaves max(d - (d - 1), 1)
    # = 1 sample in the loop whatever d is: one limit for every delay
    kp_predictor = loop_critical_gain(model.with_changes(delay=int(delays[0])), "predictor")
    fixed = make_cases(model, true_delay=delays, kp=0.0, scheme="predictor")
    kp_max = 2.0 * loop_critical_gain(model, "predictor")
    return pd.DataFrame({
        "delay": delays,
        "locus_gain": loop["critical_gain"].to_numpy(),
        "locus_gain_paper": limits[delays.size:],
        "kp_plain": loop["controller_gain"].to_numpy(),
        "kp_predictor": np.full(delays.size, kp_predictor),
        "kp_predictor_fixed": critical_kp(model, fixed, kp_max=kp_max),
    })


#: Frequencies on the grid that brackets the crossings (per unit of the half circle).
_GRID = 20001


def siso_polynomials(sys: control.LTI) -> tuple[np.ndarray, np.ndarray, bool]:
    """Numerator and denominator (highest power first) of a SISO LTI system, and its dt.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        SISO system with finite coefficients and a non-zero numerator.

    Returns
    -------
    num, den : numpy.ndarray
        Coefficients with leading zeros trimmed.
    discrete : bool
        Whether ``sys`` is discrete-time (not its sampling time itself).
    """
    control = lazy.python_control()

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


def monic_theta_polynomials(model: RobotModel, extra_delay: int = 0
                            ) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of :func:`monic_theta_tf`, without python-control.

    ``(z^(2-d) padding, z^(d-2) (z^2 - a1 z - a2))``: the locus of the paper as
    polynomials for :func:`critical_gain_of_polynomials`.

    Parameters
    ----------
    model : RobotModel
        Its theta line and delay ``d`` [samples].
    extra_delay : int
        Samples of pure delay added to ``d`` [samples].

    Returns
    -------
    num, den : numpy.ndarray
        Powers of ``z``, highest first; ``num`` divided by :meth:`RobotModel.theta_gain`.
    """
    num, den = model.theta_polynomials(extra_delay, single_input=True)
    return num / model.theta_gain(), den


def _crossing_gain(num, den, point):
    """K = -den/num at a point of the stability boundary (complex)."""
    return -np.polyval(den, point) / np.polyval(num, point)


def critical_gain(sys: control.LTI) -> float:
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
    return critical_gain_of_polynomials(*siso_polynomials(sys))


def critical_gain_of_polynomials(num: ArrayLike, den: ArrayLike, discrete: bool = True) -> float:
    """:func:`critical_gain` of ``G = num / den`` given as polynomials (highest power first).

    The same computation without building a python-control system (whose
    import costs seconds); ``discrete`` selects the unit circle (True) or the
    imaginary axis (False) as the stability boundary.

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients of ``G``, finite, ``num`` not all zero.
    discrete : bool
        Unit circle (True) or imaginary axis (False) as the boundary.

    Returns
    -------
    float
        The critical gain (units of ``1 / G``), ``math.inf`` if never reached.
    """
    brentq = lazy.scipy_optimize().brentq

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


def schur_stable(coefficients: ArrayLike) -> np.ndarray | bool:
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
