"""The prediction-error method for the eq. (4) lines: ARMAX (one-step error) and output error.

Each line of eq. (4) is ``A(q) y_k = B(q) u_{k-d} f_k + v_k`` with
``A = 1 - a1 q^-1 - a2 q^-2``, ``B u f = (b1 u1 + b2 u2) f``
(``f = cos(theta_{k-1})``, ``sin(theta_{k-1})`` or 1). The two noise models:

``noise="armax"``
    ``v_k = C(q) e_k``, ``C = 1 + c1 q^-1 + ... + cq q^-q``, ``e`` white.
    The one-step prediction error is ``eps = (A y - B u f) / C`` and the
    estimate minimises ``sum eps_k^2`` over ``a, b, c``. Measurement noise on
    an integrating output (the camera's) gives ``v = A n``: an ARMAX with
    ``C = A``, which this structure holds exactly when ``q = 2``.
``noise="oe"``
    Output error: ``y = (B/A) u f + e``. The estimate minimises the
    simulation error ``y - yhat`` with ``A yhat = B u f``; the ``theta`` inside
    ``f`` is the *measured* one (the x and y lines are simulated on the
    recorded heading), and the recursion starts from the measured first
    outputs.

Both are nonlinear least-squares problems, solved by
:func:`scipy.optimize.least_squares` (Levenberg-Marquardt) with the exact
Jacobian of filtered regressors (``d eps / d theta = -phi / C`` and
``d eps / d c_j = -q^-j eps / C`` for ARMAX, ``d yhat / d a_i = q^-i yhat / A``
and ``d yhat / d b_j = u_j f / A`` for OE; the filters are
:func:`scipy.signal.lfilter`), started from extended least squares. ARMAX is
solved in the velocity basis of least squares
(:func:`paperlib.identify.regressors.velocity_regressors`). Only the
Jacobian and the root reflection that keeps ``C`` stable are written here:
no library fits this structure (two lines are nonlinear in theta), though
each solve is textbook (Ljung, *System Identification*, 2nd ed., ch. 7 and 10).

A step to a ``C`` with a root on or outside the unit circle is rejected, so
the solver only stands on strictly stable noise models, however close to the
circle the minimum lies. A fit has converged when a Gauss-Newton step from it
would lower the cost by less than :data:`DECREMENT_TOL` relative (first-order
optimality, :func:`_optimality`); when the solver stops on a short step or a
flat cost before that, it is restarted from where it stopped with tight
tolerances, at most :data:`MAX_RESTARTS` times.
"""

from functools import partial

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import lazy, paper
from ..model import COEFFICIENT_NAMES, OUTPUTS, RobotModel
from .common import NA, check_count, prepare_fit
from .least_squares import fit_els
from .regressors import (
    from_velocity,
    line_regressors,
    to_velocity,
    velocity_map,
    velocity_regressors,
)

__all__ = ["DECREMENT_TOL", "MAX_RESTARTS", "NOISE_MODELS", "fit_pem", "lagged_simulation",
           "reflect_into_unit_circle", "simulate_line"]

#: Noise models accepted by :func:`fit_pem`.
NOISE_MODELS = ("armax", "oe")


def reflect_into_unit_circle(poly: ArrayLike) -> np.ndarray:
    """The monic polynomial with each root outside the unit circle replaced by ``1/conj(root)``.

    ``C(q)`` and its reflection give the same noise spectrum up to a gain,
    so the reflected one is the stable (invertible) spectral factor.

    Parameters
    ----------
    poly : array_like
        ``[1, c1, ..., cq]`` (coefficients of ``z^q + c1 z^(q-1) + ... + cq``).

    Returns
    -------
    numpy.ndarray
        The same length, leading 1, every root with modulus <= 1.
    """
    poly = np.asarray(poly, dtype=float)
    if len(poly) == 1:
        return poly
    roots = np.roots(poly)
    outside = np.abs(roots) > 1.0
    if not outside.any():
        return poly
    roots[outside] = 1.0 / np.conj(roots[outside])
    return np.real(np.poly(roots))


def simulate_line(phi: np.ndarray, beta: ArrayLike, na: int = NA) -> np.ndarray:
    """Noise-free simulation of one line on its regressor rows, from the measured first outputs.

    ``A(q) yhat_k = B(q) u_{k-d} f_k`` with ``A = 1 - a1 q^-1 - ... - a_na q^-na``:
    the input columns of ``phi`` drive the recursion (so for the x and y
    lines ``f`` holds the *measured* heading), started from the measured
    outputs before the first row (``phi[0, :na]``).

    Parameters
    ----------
    phi : numpy.ndarray, shape (n, p)
        Regressors of the line (:func:`paperlib.identify.line_regressors`).
    beta : array_like, shape (p,)
        ``a1..a_na, b1, b2, ...`` of the model (dimensionless).
    na : int
        Lagged outputs.

    Returns
    -------
    numpy.ndarray, shape (n,)
        The simulated output on the rows of ``phi`` (px or rad).
    """
    beta = np.asarray(beta, dtype=float)
    a = np.r_[1.0, -beta[:na]]
    drive = phi[:, na:] @ beta[na:phi.shape[1]]
    zi = lazy.scipy_signal().lfiltic([1.0], a, phi[0, :na])
    yhat, _ = lazy.scipy_signal().lfilter([1.0], a, drive, zi=zi)
    return yhat


def lagged_simulation(yhat: np.ndarray, initial: ArrayLike, na: int = NA) -> np.ndarray:
    """The lagged simulated outputs ``yhat[k-1], ..., yhat[k-na]`` on the rows of a line.

    Before the first row the simulation has no value: the measured outputs
    the recursion started from take its place (as in :func:`simulate_line`).

    Parameters
    ----------
    yhat : numpy.ndarray, shape (n,)
        The simulation on the rows (:func:`simulate_line`), px or rad.
    initial : array_like, shape (na,)
        The measured outputs before the first row, most recent first
        (``phi[0, :na]``), same units.
    na : int
        Lags.

    Returns
    -------
    numpy.ndarray, shape (n, na)
        Column ``i - 1`` is ``yhat`` delayed by ``i`` samples, Fortran-ordered.
    """
    initial = np.asarray(initial, dtype=float)
    lags = np.empty((len(yhat), na), order="F")
    for i in range(1, na + 1):
        lags[:i, i - 1] = initial[:i][::-1]
        lags[i:, i - 1] = yhat[:-i]
    return lags


#: Factor on the prediction errors of a noise model that is not strictly stable: such a point
#: costs a million times its reflected (stable) model, far above where the solver stands (at
#: most the cost of the ELS start), so a step there is rejected and the next one is shorter.
_BARRIER = 1e3

#: The convergence test of :func:`fit_pem`: a Gauss-Newton step from the fit would lower the
#: cost by less than this fraction (first-order optimality, see :func:`_optimality`).
DECREMENT_TOL = 1e-10

#: Most restarts of the solver (tight tolerances, from where it stopped) that :func:`fit_pem`
#: makes on a line whose fit fails the convergence test.
MAX_RESTARTS = 5


def _strictly_stable(poly):
    """Every root of the monic ``poly`` strictly inside the unit circle."""
    return len(poly) == 1 or bool(np.all(np.abs(np.roots(poly)) < 1.0))


def _optimality(eps, jac, target):
    """Cost, gradient and Gauss-Newton decrement of a line at a fit.

    Parameters
    ----------
    eps : numpy.ndarray, shape (n,)
        Errors at the fit (units of the line).
    jac : numpy.ndarray, shape (n, m)
        Their Jacobian.
    target : numpy.ndarray, shape (n,)
        What the fit explains. It sets a floor under the cost,
        ``0.5 (1e-6 ||target||)^2`` (the cost of a fit exact to a part per
        million): on noiseless data the cost is rounding, and what a step
        could still remove from it is measured against the floor instead.

    Returns
    -------
    tuple
        ``cost = 0.5 eps^T eps``; ``grad_norm = ||J^T eps||_inf``;
        ``decrement = 0.5 ||P_J eps||^2 / max(cost, floor)``, with ``P_J``
        the projection on the columns of ``J``: the fraction of the cost a
        Gauss-Newton step would remove, ``g^T (J^T J)^-1 g / (2 cost)`` with
        ``g = J^T eps``. It is the gradient norm in the metric of ``J^T J``
        relative to the cost, so it does not depend on the units of the
        parameters or of the line, and it is zero at a stationary point;
        ``step``, the Gauss-Newton step (``x - step`` is its point).
    """
    cost = 0.5 * float(eps @ eps)
    grad = jac.T @ eps
    step = np.linalg.lstsq(jac, eps, rcond=None)[0]
    floor = 0.5 * (1e-6 * float(np.linalg.norm(target))) ** 2
    decrement = 0.5 * max(float(grad @ step), 0.0) / max(cost, floor, np.finfo(float).tiny)
    return cost, float(np.abs(grad).max()), decrement, step


def _lagged(values, j):
    """``values`` delayed by ``j`` samples, zero before the start."""
    out = np.zeros_like(values)
    out[j:] = values[:-j]
    return out


class _ArmaxLine:
    """One line as an ARMAX problem in the well-conditioned basis of least squares."""

    def __init__(self, phi, target, q):
        self.q = q
        self.basis, self.target = velocity_regressors(phi, target)   # target y[k] - y[k-1]
        self.p = phi.shape[1]

    def start(self, beta, c):
        """The solver's starting point from original-basis coefficients.

        Parameters
        ----------
        beta : array_like, shape (p,)
            Process coefficients ``a1..a_na, b..`` on the original regressors.
        c : array_like, shape (q,)
            Noise coefficients ``c1..cq`` (dimensionless).

        Returns
        -------
        numpy.ndarray, shape (p + q,)
            ``beta`` in the velocity basis, followed by ``c``.
        """
        return np.r_[to_velocity(beta), c]

    def beta(self, x):
        """The process coefficients on the original regressors.

        Parameters
        ----------
        x : numpy.ndarray, shape (p + q,)
            Solver parameters (velocity-basis process coefficients, then ``c1..cq``).

        Returns
        -------
        numpy.ndarray, shape (p,)
            ``a1..a_na, b..`` (the noise part of ``x`` is ignored).
        """
        return from_velocity(x[:self.p], offset_first=False)

    def _c(self, x):
        return reflect_into_unit_circle(np.r_[1.0, x[self.p:]])

    def residual(self, x):
        """Prediction errors ``C(q)^-1 (target - basis x_p)`` of the line.

        Parameters
        ----------
        x : numpy.ndarray, shape (p + q,)
            Solver parameters. Where a root of ``C`` is on or outside the unit
            circle the errors are those of the reflected ``C``
            (:func:`reflect_into_unit_circle`) times :data:`_BARRIER`: the
            solver rejects such a step and shortens the next one, so it only
            ever stands on a strictly stable ``C`` (where :meth:`jacobian` is
            the derivative of this residual) and can approach the circle as
            closely as the minimum lies.

        Returns
        -------
        numpy.ndarray, shape (n,)
            One prediction error per regressor row, in the units of the line
            ([px] for x and y, [rad] for theta).
        """
        w = self.target - self.basis @ x[:self.p]
        c = np.r_[1.0, x[self.p:]]
        if _strictly_stable(c):
            return lazy.scipy_signal().lfilter([1.0], c, w)
        return _BARRIER * lazy.scipy_signal().lfilter([1.0], reflect_into_unit_circle(c), w)

    def jacobian(self, x):
        """Derivatives of :meth:`residual` with respect to ``x``.

        Parameters
        ----------
        x : numpy.ndarray, shape (p + q,)
            Solver parameters.

        Returns
        -------
        numpy.ndarray, shape (n, p + q)
            ``d residual / d x``: the filtered basis columns, then the filtered
            lagged prediction errors for ``c1..cq``.
        """
        c = self._c(x)
        eps = lazy.scipy_signal().lfilter([1.0], c, self.target - self.basis @ x[:self.p])
        jac = np.empty((len(eps), self.p + self.q))
        jac[:, :self.p] = -lazy.scipy_signal().lfilter([1.0], c, self.basis, axis=0)
        for j in range(1, self.q + 1):
            jac[:, self.p + j - 1] = -lazy.scipy_signal().lfilter([1.0], c, _lagged(eps, j))
        return jac

    def covariance_map(self):
        """d(beta, c)/d(x): the linear map from the solved parameters to the reported ones.

        Returns
        -------
        numpy.ndarray, shape (p + q, p + q)
            Identity except the process block, which is the velocity-to-original map.
        """
        t = np.eye(self.p + self.q)
        t[:self.p, :self.p] = velocity_map(self.p)
        return t


class _OutputErrorLine:
    """One line as an output-error problem, simulated from the measured first outputs."""

    def __init__(self, phi, target, q):
        self.q = 0
        self.p = phi.shape[1]
        self.phi = phi
        self.forcing = phi[:, NA:]                 # u_j[k-d] f[k]
        self.target = target
        self.initial = phi[0, :NA]                 # y[first-1], y[first-2]

    def start(self, beta, c):
        """The solver's starting point: the process coefficients as they are.

        Parameters
        ----------
        beta : array_like, shape (p,)
            Process coefficients ``a1..a_na, b..`` on the original regressors.
        c : array_like
            Noise coefficients; ignored (output error has no noise model).

        Returns
        -------
        numpy.ndarray, shape (p,)
            ``beta`` as floats.
        """
        return np.asarray(beta, dtype=float)

    def beta(self, x):
        """The process coefficients (the solver works in the original basis).

        Parameters
        ----------
        x : array_like, shape (p,)
            Solver parameters.

        Returns
        -------
        numpy.ndarray, shape (p,)
            ``a1..a_na, b..``, equal to ``x``.
        """
        return np.asarray(x, dtype=float)

    def _simulate(self, x):
        return simulate_line(self.phi, x), np.r_[1.0, -x[:NA]]

    def residual(self, x):
        """Output errors: measured target minus the noise-free simulation.

        Parameters
        ----------
        x : numpy.ndarray, shape (p,)
            Coefficients ``a1..a_na, b..``.

        Returns
        -------
        numpy.ndarray, shape (n,)
            One error per regressor row, in the units of the line ([px] or [rad]).
        """
        return self.target - self._simulate(x)[0]

    def jacobian(self, x):
        """Derivatives of :meth:`residual` with respect to ``x``.

        Parameters
        ----------
        x : numpy.ndarray, shape (p,)
            Coefficients ``a1..a_na, b..``.

        Returns
        -------
        numpy.ndarray, shape (n, p)
            ``d residual / d x``: the lagged simulated outputs and the forcing
            columns, each filtered by ``1 / A(q)`` and negated.
        """
        yhat, a = self._simulate(x)
        n = len(yhat)
        jac = np.empty((n, self.p))
        lags = lagged_simulation(yhat, self.initial)   # measured before the first row
        for i in range(1, NA + 1):
            jac[:, i - 1] = -lazy.scipy_signal().lfilter([1.0], a, lags[:, i - 1])
        jac[:, NA:] = -lazy.scipy_signal().lfilter([1.0], a, self.forcing, axis=0)
        return jac

    def covariance_map(self):
        """d(beta)/d(x), the identity here (no change of basis).

        Returns
        -------
        numpy.ndarray, shape (p, p)
            The identity matrix.
        """
        return np.eye(self.p)


def _state(prob, x):
    """The fit at the solver's ``x``: ``C`` reflected inside, errors, Jacobian, optimality."""
    if prob.q:
        c = reflect_into_unit_circle(np.r_[1.0, x[prob.p:]])
        x = np.r_[x[:prob.p], c[1:]]
    eps, jac = prob.residual(x), prob.jacobian(x)
    return x, eps, jac, _optimality(eps, jac, prob.target)


def fit_pem(data: pd.DataFrame, delay: int = paper.DELAY, noise: str = "armax",
            noise_order: int = 2, max_nfev: int = 100) -> RobotModel:
    """Prediction-error estimate of the eq. (4) model, each line on its own.

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``, uniformly sampled; the
        inputs must excite the model (e.g. two independent PRBS).
    delay : int
        Input delay ``d`` [samples] (the paper: 8).
    noise : {"armax", "oe"}
        Noise model (see the module docstring): ``"armax"`` minimises the
        one-step prediction error with a moving-average noise model ``C(q)``
        of order ``noise_order``; ``"oe"`` minimises the simulation error.
    noise_order : int
        Order ``q`` of ``C(q)``, >= 1 (``"armax"`` only).
    max_nfev : int
        Most evaluations of the prediction errors per line, restarts included.

    Returns
    -------
    RobotModel
        ``method="pem-armax"`` or ``"pem-oe"``. ``.coefficients``: a1, a2, b1,
        b2 per line; ``.noise`` (ARMAX): ``c1..cq`` per line, every root of
        ``C`` inside the unit circle; ``.stderr``: from the Jacobian at the
        optimum, ``sqrt(diag(s^2 (J^T J)^-1))`` with ``s^2`` the error variance;
        ``.residuals``: the prediction errors (one-step for ARMAX, simulation
        for OE), NaN for the first ``max(2, d)`` rows; ``.info``: per line
        ``converged`` (True only when the fit passes the gradient test:
        ``decrement <= DECREMENT_TOL``), ``cost`` (``0.5 sum eps^2``),
        ``grad_norm`` (``||J^T eps||_inf``), ``decrement`` (the fraction of
        the cost a Gauss-Newton step would still remove), ``restarts`` (of
        the solver, tight, from where it had stopped short of the test; at
        most ``MAX_RESTARTS``), ``nfev`` (all runs), ``status`` and
        ``message`` (of :func:`scipy.optimize.least_squares`, last run),
        ``sigma``, the roots of ``C`` (``noise_roots``), the noise-coefficient
        standard errors, and ``start`` (the ELS estimate it started from).

    Raises
    ------
    ValueError
        Bad data, a delay not smaller than the data, too few samples, an
        unknown noise model, or regressors that the inputs do not excite.
    """
    least_squares = lazy.scipy_optimize().least_squares

    if noise not in NOISE_MODELS:
        raise ValueError(f"noise must be one of {list(NOISE_MODELS)}, got {noise!r}.")
    noise_order = check_count(noise_order, "noise_order", 1)
    max_nfev = check_count(max_nfev, "max_nfev", 1)
    q = noise_order if noise == "armax" else 0
    clean, delay, dt = prepare_fit(data, delay, NA + 2 + q)
    start = fit_els(clean, delay=delay, iterations=paper.ELS_ITERATIONS, noise_order=noise_order)
    problem = _ArmaxLine if noise == "armax" else _OutputErrorLine
    coefficients, stderr, noise_coef = {}, {}, {}
    residuals = pd.DataFrame(np.nan, index=data.index, columns=list(OUTPUTS))
    info = {"noise_model": noise, "start": "els", "converged": {}, "nfev": {}, "status": {},
            "message": {}, "restarts": {}, "cost": {}, "grad_norm": {}, "decrement": {},
            "sigma": {}, "noise_roots": {}, "noise_stderr": {}}
    for line in OUTPUTS:
        phi, target, rows = line_regressors(clean, line, delay, validated=True)
        prob = problem(phi, target, q)
        c0 = reflect_into_unit_circle(np.r_[1.0, start.noise[line].to_numpy()])[1:]
        x0 = prob.start(start.coefficients[line].to_numpy(), c0)
        solve = partial(least_squares, prob.residual, jac=prob.jacobian, method="lm",
                        x_scale="jac")
        sol = solve(x0, max_nfev=max_nfev, xtol=1e-12, ftol=1e-12, gtol=1e-12)
        nfev, restarts = int(sol.nfev), 0
        x, eps, jac, (cost, grad_norm, decrement, step) = _state(prob, sol.x)
        # Levenberg-Marquardt stops on a short step (xtol) or a small change of the cost (ftol)
        # also where its step bound has shrunk far from the minimum (a noise model near the
        # unit circle): restart it from there, tight, until the gradient test passes.
        while (decrement > DECREMENT_TOL and sol.status != 0 and nfev < max_nfev
               and restarts < MAX_RESTARTS):
            sol = solve(x, max_nfev=max_nfev - nfev, xtol=1e-15, ftol=1e-15, gtol=1e-15)
            nfev, restarts = nfev + int(sol.nfev), restarts + 1
            before = cost
            x, eps, jac, (cost, grad_norm, decrement, step) = _state(prob, sol.x)
            if not cost < before:                          # no progress: it will not move
                break
        # A converged fit is within DECREMENT_TOL of the minimum, not on it: up to two
        # Gauss-Newton steps (one evaluation each, kept while they lower the cost) take it
        # there to rounding, so its last digits do not depend on where the solver stopped.
        for _ in range(2):
            if not (decrement <= DECREMENT_TOL and nfev < max_nfev):
                break
            trial = _state(prob, x - step)
            nfev += 1
            if not trial[3][0] < cost:
                break
            x, eps, jac, (cost, grad_norm, decrement, step) = trial
        dof = len(eps) - len(x)
        sigma2 = float(eps @ eps) / dof
        cov = sigma2 * np.linalg.pinv(jac.T @ jac)
        tmap = prob.covariance_map()
        se = np.sqrt(np.clip(np.diag(tmap @ cov @ tmap.T), 0.0, None))
        coefficients[line] = prob.beta(x)
        stderr[line] = se[:prob.p]
        values = np.full(len(clean), np.nan)
        values[rows] = eps
        residuals[line] = values
        info["converged"][line] = bool(decrement <= DECREMENT_TOL)
        info["nfev"][line] = nfev
        info["status"][line] = int(sol.status)
        info["message"][line] = sol.message
        info["restarts"][line] = restarts
        info["cost"][line] = cost
        info["grad_norm"][line] = grad_norm
        info["decrement"][line] = decrement
        info["sigma"][line] = float(np.sqrt(sigma2))
        if q:
            noise_coef[line] = x[prob.p:]
            info["noise_roots"][line] = np.roots(np.r_[1.0, x[prob.p:]])
            info["noise_stderr"][line] = se[prob.p:]
    info["n_used"] = len(rows)
    info["rows"] = (int(rows[0]), int(rows[-1]))
    index = list(COEFFICIENT_NAMES)
    result = dict(coefficients=pd.DataFrame(coefficients, index=index), delay=delay, dt=dt,
                  stderr=pd.DataFrame(stderr, index=index), residuals=residuals,
                  method=f"pem-{noise}", info=info)
    if q:
        names = [f"c{j + 1}" for j in range(q)]
        result["noise"] = pd.DataFrame(noise_coef, index=names)
        info["noise_stderr"] = pd.DataFrame(info["noise_stderr"], index=names)
    else:
        del info["noise_roots"], info["noise_stderr"]
    return RobotModel(**result)
