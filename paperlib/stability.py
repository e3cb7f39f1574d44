"""Linear analysis of the orientation loops: characteristic polynomials, loop poles,
critical gains of the loops and against the delay.

Everything here ignores saturation and quantisation, as any linear analysis
does; :func:`paperlib.loops.simulate_cases` reports the same ``stable`` flag
from :func:`characteristic_polynomial` beside its nonlinear runs.
"""

import numpy as np
import pandas as pd

from .cases import controller_for_cases, make_cases, validate_cases
from .controller import SCHEMES, default_horizon
from .model import RobotModel
from .rootlocus import critical_gain, monic_theta_tf

__all__ = ["characteristic_polynomial", "critical_gain_table", "critical_gain_vs_delay",
           "critical_kp", "loop_critical_gain", "loop_poles", "spectral_radius"]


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
    circle (:func:`paperlib.rootlocus.schur_stable`). With ``A`` the plant's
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
    controller : paperlib.controller.LoopController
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
    polynomial behind the ``stable`` column of :func:`paperlib.loops.simulate_cases`), found
    as the eigenvalues of the companion matrices of all cases at once
    (``numpy.linalg.eigvals`` on a stack; ``numpy.roots`` would take one
    polynomial at a time).

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); the controller's model of each case is
        :func:`paperlib.cases.perturbed_model` of it.
    cases : pandas.DataFrame
        Columns :data:`paperlib.cases.CASE_COLUMNS` (noise and seed are irrelevant here).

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
    clean = validate_cases(cases)
    controller, (a1, a2, b1, b2), (w1, w2) = controller_for_cases(model, clean)
    poly = characteristic_polynomial(controller, a1, a2, b1 * w1 + b2 * w2,
                                         clean["true_delay"].to_numpy())
    # roots at 0 are split off exactly: as eigenvalues, a k-fold zero would come out
    # perturbed by eps^(1/k), which is 0.04 for the ten of a long delay; trailing
    # coefficients at rounding level (left by the deflation of 1 - z^-1) count as zero
    nonzero = np.abs(poly) > 1e-12 * np.abs(poly).max(axis=1, keepdims=True)
    orders = poly.shape[1] - 1 - np.argmax(nonzero[:, ::-1], axis=1)
    poles = np.zeros((len(clean), poly.shape[1] - 1), dtype=complex)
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
    bisection of the spectral radius (:func:`spectral_radius`) against 1,
    vectorised over the cases. With a perfect model and ``ki = 0`` this is
    :func:`loop_critical_gain` (the root-locus limit); with a wrong delay or
    gain in the predictor's model it is the limit no root locus of eq. (6)
    shows.

    Parameters
    ----------
    model : RobotModel
        The plant.
    cases : pandas.DataFrame
        Columns :data:`paperlib.cases.CASE_COLUMNS`.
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
    grid = np.geomspace(1e-4 * kp_max, kp_max, int(n_grid))
    scan = clean.loc[np.repeat(np.arange(n), grid.size)].reset_index(drop=True)
    scan["kp"] = np.tile(grid, n)
    stable = (spectral_radius(model, scan) < 1.0).reshape(n, grid.size)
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
        part = clean.loc[rows].reset_index(drop=True)
        while np.max((hi - lo) / hi) > tol:
            mid = 0.5 * (lo + hi)
            ok = spectral_radius(model, part.assign(kp=mid)) < 1.0
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        result[rows] = 0.5 * (lo + hi)
    return result


def loop_critical_gain(model, scheme="none", horizon=None):
    """Largest proportional gain [u per rad] of the nominal loop, from the root locus.

    With a perfect model, the predictor and the Smith predictor leave the
    delay ``D - horizon`` in the loop, so this is
    :func:`~paperlib.rootlocus.critical_gain` of the theta channel with that
    delay (``D`` for ``"none"``).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(SCHEMES)}.")
    h = int(default_horizon(scheme, model.delay, np.nan if horizon is None else horizon))
    remaining = max(model.delay - h, 1)
    return critical_gain(model.with_changes(delay=remaining).theta_tf(single_input=True))



def _whole_numbers(values, name, minimum):
    """``values`` as a 1-D int array of whole numbers >= ``minimum``, or a ValueError."""
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of whole numbers, "
                         f"e.g. range({minimum}, 16).")
    if not np.isfinite(array).all() or (array != np.round(array)).any() or (array < minimum).any():
        raise ValueError(f"{name} must hold whole numbers >= {minimum}, got {array.tolist()}; "
                         f"give samples as integers, e.g. range({minimum}, 16).")
    return array.astype(int)


def critical_gain_vs_delay(model, delays, extra_delay=0):
    """Stability limit of the orientation loop of eq. (6) against the delay.

    For each delay ``d`` the model's theta line is taken with input delay
    ``d`` (``model.with_changes(delay=d)``) plus ``extra_delay`` samples, and
    :func:`paperlib.rootlocus.critical_gain` is applied to the monic channel
    :func:`paperlib.rootlocus.monic_theta_tf`, i.e. to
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
    delays = _whole_numbers(delays, "delays", 1)
    if int(extra_delay) != extra_delay or extra_delay < 0:
        raise ValueError(f"extra_delay must be a whole number of samples >= 0, got "
                         f"{extra_delay!r}; use 0 for the model alone, 1 for the paper's eq. (6).")
    extra = int(extra_delay)
    gain = model.theta_gain()
    # one exact root-locus computation per delay (each a polynomial problem of its own degree)
    limits = [critical_gain(monic_theta_tf(model.with_changes(delay=int(d)), extra))
              for d in delays]
    return pd.DataFrame({"delay": delays, "dead_time": delays + extra - 2,
                         "critical_gain": limits, "controller_gain": np.divide(limits, gain)})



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
        locus :func:`~paperlib.rootlocus.monic_theta_tf`, i.e. of
        ``z^-(d-2) / ((z - 1)(z - p))``, what the difference equation with
        ``d`` gives), ``locus_gain_paper`` (the same with the paper's one
        extra sample, ``z^-(d-1)``, as eq. (6) and Figs. 6-7), ``kp_plain``
        (the largest Kp [u per rad] of the PI loop, ``locus_gain`` divided by
        the channel gain), ``kp_predictor`` (a predictor whose model has the
        right delay and the full horizon: :func:`loop_critical_gain`) and
        ``kp_predictor_fixed`` (a predictor that keeps assuming
        ``model.delay`` while the plant has ``d``: :func:`critical_kp`).
    """
    # the root-locus limits in both conventions (validates ``delays`` too)
    loop = critical_gain_vs_delay(model, np.atleast_1d(delays))
    locus_paper = critical_gain_vs_delay(model, loop["delay"], extra_delay=1)["critical_gain"]
    delays = loop["delay"].to_numpy()
    variants = [model.with_changes(delay=int(d)) for d in delays]
    fixed = make_cases(model, true_delay=delays, kp=0.0, scheme="predictor")
    kp_max = 2.0 * loop_critical_gain(model, "predictor")
    return pd.DataFrame({
        "delay": delays,
        "locus_gain": loop["critical_gain"].to_numpy(),
        "locus_gain_paper": locus_paper.to_numpy(),
        "kp_plain": loop["controller_gain"].to_numpy(),
        "kp_predictor": [loop_critical_gain(m, "predictor") for m in variants],
        "kp_predictor_fixed": critical_kp(model, fixed, kp_max=kp_max),
    })

