"""Linear analysis of the orientation loops: characteristic polynomials, loop poles,
critical gains of the loops and against the delay.

Everything here ignores saturation and quantisation, as any linear analysis
does; :func:`paperlib.orientation.runners.simulate_cases` reports the same ``stable`` flag
from :func:`characteristic_polynomial` beside its nonlinear runs.
"""

import numpy as np
import pandas as pd

from ..datasets.schema import check_whole_numbers
from ..model import RobotModel
from .cases import controller_for_cases, make_cases, validate_cases
from .controller import SCHEMES, default_horizon
from .rootlocus import critical_gain_of_polynomials, monic_theta_polynomials, schur_stable

__all__ = ["characteristic_polynomial", "critical_gain_table", "critical_gain_vs_delay",
           "critical_kp", "loop_critical_gain", "loop_margins", "loop_poles", "loop_polynomials",
           "spectral_radius"]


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


def characteristic_polynomial(controller, plant_a1, plant_a2, plant_gain, plant_delay):
    """Characteristic polynomial of the unsaturated closed loop, per case, in ``z^-1``.

    Row ``i`` holds ``c0, c1, ...`` of ``c0 + c1 z^-1 + ...`` (``c0 = 1``);
    the loop is stable when every root of ``z^M c(1/z)`` is inside the unit
    circle (:func:`paperlib.orientation.rootlocus.schur_stable`). With ``A`` the plant's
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
    if controller._use_predictor:
        alpha = np.where(pred, controller._alpha, 1.0)
        beta = np.where(pred, controller._beta, 0.0)
        c = controller._c_window[::-1].T * pred[:, None]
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



def loop_poles(model, cases):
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
    return _poles_of(_case_polynomials(model, validate_cases(cases)))


def _case_polynomials(model, clean):
    """:func:`characteristic_polynomial` of every case of a validated case table."""
    controller, (a1, a2, b1, b2), (w1, w2) = controller_for_cases(model, clean)
    return characteristic_polynomial(controller, a1, a2, b1 * w1 + b2 * w2,
                                     clean["true_delay"].to_numpy())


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


def spectral_radius(model, cases):
    """Largest pole magnitude of each case's linear loop (< 1: stable); see :func:`loop_poles`."""
    poles = loop_poles(model, cases)
    return np.abs(poles[:, 0]) if poles.shape[1] else np.zeros(len(poles))


def critical_kp(model, cases, kp_max=5.0, n_grid=200, tol=1e-9):
    """The proportional gain at which each case's linear loop loses stability.

    For every case (its ``kp`` column is ignored; ``ki``, the scheme, the
    delays and the model errors are kept), ``Kp`` is scanned on a geometric
    grid from ``1e-4 kp_max`` to ``kp_max``; between the first stable grid
    point and the first unstable one after it, the boundary is refined by
    bisection of the Schur-Cohn test (spectral radius below 1,
    :func:`paperlib.orientation.rootlocus.schur_stable`), vectorised over the cases.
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
    # bisection only run the Schur-Cohn test (rootlocus.schur_stable: spectral radius < 1,
    # without roots), with no case table rebuilt per step
    c0 = _case_polynomials(model, clean.assign(kp=0.0))
    c1 = _case_polynomials(model, clean.assign(kp=1.0)) - c0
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


def loop_critical_gain(model, scheme="none", horizon=None):
    """Largest proportional gain [u per rad] of the nominal loop, from the root locus.

    With a perfect model, the predictor and the Smith predictor leave the
    delay ``D - horizon`` in the loop, so this is
    :func:`~paperlib.orientation.rootlocus.critical_gain` of the theta channel with that
    delay (``D`` for ``"none"``).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(SCHEMES)}.")
    h = int(default_horizon(scheme, model.delay, np.nan if horizon is None else horizon))
    remaining = max(model.delay - h, 1)
    # the polynomials of theta_tf(single_input=True), without importing python-control
    return critical_gain_of_polynomials(
        *model.with_changes(delay=remaining).theta_polynomials(single_input=True))




def critical_gain_vs_delay(model, delays, extra_delay=0):
    """Stability limit of the orientation loop of eq. (6) against the delay.

    For each delay ``d`` the model's theta line is taken with input delay
    ``d`` (``model.with_changes(delay=d)``) plus ``extra_delay`` samples, and
    :func:`paperlib.orientation.rootlocus.critical_gain` is applied to the monic channel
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



def critical_gain_table(model, delays):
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



# ------------------------------------------------------------------ margins and sensitivity
def _z_tf(num, den, dt):
    """``num(z^-1) / den(z^-1)`` (coefficients in ascending powers of z^-1) as a control.tf in z."""
    import control

    n = max(len(num), len(den))
    num = np.pad(np.asarray(num, dtype=float), (0, n - len(num)))
    den = np.pad(np.asarray(den, dtype=float), (0, n - len(den)))
    return control.tf(num, den, dt)


def loop_polynomials(model, kp, ki, scheme="none", *, horizon=None, plant=None):
    """The loop of one PI and compensator as polynomials in ``z^-1``, broken at the command ``u``.

    With ``C = ((Kp + Ki) - Kp z^-1) / (1 - z^-1)`` the PI, ``P = g z^-D / A``
    the plant's theta channel and ``M`` what the compensator feeds back per
    unit of the measured heading, the loop gain is ``L = C (M P + F)``: ``M =
    1, F = 0`` for the PI alone; ``M = alpha + beta z^-1`` and ``F`` the
    predictor's input terms (:func:`paperlib.orientation.controller.predictor_coefficients`);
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
    from .controller import channel_terms, predictor_coefficients

    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(SCHEMES)}.")
    plant = model if plant is None else plant
    weights = model.theta_input_weights()
    a1, a2, g, dm = channel_terms(model, weights)
    pa1, pa2, pg, pdel = channel_terms(plant, weights)
    h = int(default_horizon(scheme, dm, np.nan if horizon is None else horizon))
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


def loop_margins(model, loops, *, plant=None, max_gain=1e3, max_extra_delay=200, n_noise=4000):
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
        One row per loop: ``gain_margin`` (python-control, a factor),
        ``gain_margin_exact``, ``phase_margin`` [deg], ``crossover``
        [rad/sample], ``delay_margin`` [samples, phase margin / crossover],
        ``delay_margin_exact`` [whole samples], ``peak_sensitivity`` (max
        ``|S|``, ``S = 1 / (1 + L)``) and ``noise_to_command``: the rms of
        ``u`` per rms of white camera noise on the heading [u per rad], the
        2-norm of ``-C M / (1 + L)``.
    """
    import control

    from .rootlocus import schur_stable

    rows = {}
    for label, row in loops.iterrows():
        h = row.get("horizon", np.nan)
        p = loop_polynomials(model, float(row["kp"]), float(row["ki"]), str(row["scheme"]),
                             horizon=None if pd.isna(h) else int(h), plant=plant)
        num, den = p["loop_num"], p["loop_den"]
        L = _z_tf(num, den, model.dt)
        gm, pm, sm, _, wgc, _ = control.stability_margins(L, method="poly")
        closed = _poly_sum(den, num)
        if not schur_stable(closed[None, :])[0]:
            raise ValueError(f"loop {label!r} is unstable; margins are defined for stable loops.")

        def stable_at(k, num=num, den=den):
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
        from scipy import signal  # on first use: importing scipy.signal costs seconds

        impulse = signal.lfilter(t_num, closed, np.r_[1.0, np.zeros(n_noise - 1)])
        rows[label] = {"gain_margin": float(gm), "gain_margin_exact": float(gm_exact),
                       "phase_margin": float(pm), "crossover": float(wgc * model.dt),
                       "delay_margin": float(np.radians(pm) / (wgc * model.dt)),
                       "delay_margin_exact": int(extra), "peak_sensitivity": float(1.0 / sm),
                       "noise_to_command": float(np.sqrt(np.sum(impulse ** 2)))}
    return pd.DataFrame(rows).T
