"""Least squares and extended least squares (the paper's estimator) of eq. (4)."""

import numpy as np
import pandas as pd

from .. import lazy, paper
from ..model import COEFFICIENT_NAMES, OUTPUTS, RobotModel
from .common import EXCITE, NA, check_count, column_names, prepare_fit
from .regressors import from_velocity, line_regressors, velocity_map, velocity_regressors

#: ELS drops its noise terms when ``||e|| <= NOISE_TOL ||y||`` (noiseless data).
NOISE_TOL = 1e-10
#: Largest condition number accepted for the column-scaled regressors.
COND_LIMIT = 1e6

__all__ = ["COND_LIMIT", "NOISE_TOL", "fit_els", "fit_ls", "spr_margin", "spr_margin_history"]


class _LineSolver:
    """Least squares of one line, with the fixed (process) block formed once.

    Written by hand because no library offers an extended least squares
    whose regressors are a fixed block plus a few lagged-residual columns
    that change each iteration: ``numpy.linalg.lstsq`` refactors the whole
    N x (p + q) matrix every iteration (about 0.15 s at N = 1e6), which
    would cost 10 iterations x 3 lines several seconds.

    The numerics, in order:

    * the velocity basis of :mod:`paperlib.identify.regressors` makes the
      problem well conditioned (:func:`velocity_regressors`): the condition
      number of the column-scaled regressors drops from about 1e3-1e4 to
      about 2, so the normal equations lose nothing;
    * the Gram matrix ``A^T A`` of the N x (p + 1 + q) array
      ``A = [process | target | noise]`` is formed with BLAS, the process
      block once and, per iteration, only the q new columns (one
      N x (p + 1 + q) by N x q product);
    * the small system is solved by Cholesky after symmetric scaling to a
      unit diagonal, then one step of iterative refinement on the *original*
      residual (corrected semi-normal equations).
    """

    def __init__(self, phi, target, line, na=NA, q=0, buffer=None):
        n, p = phi.shape
        self.n, self.p, self.q, self.na, self.line = n, p, q, na, line
        shape = (n, p + 1 + q)
        if buffer is not None and buffer.shape == shape and buffer.flags.f_contiguous:
            a = buffer                      # reused across lines: no new pages to fault in
            a[:, p + 1:] = 0.0
        else:
            a = np.zeros(shape, order="F")
        velocity_regressors(phi, target, na=na, out=a)     # columns 0..p of a
        self.a = a
        self.gram = np.zeros((p + 1 + q, p + 1 + q))
        block = a[:, :p + 1]
        self.gram[:p + 1, :p + 1] = block.T @ block
        self.target_norm = float(np.sqrt(target @ target))
        self._residual = np.empty(n)
        self._column = np.empty(p + 1 + q)
        # maps the coefficients (and covariances) of the velocity basis back to y[k-1..k-na]
        self.m_inv = velocity_map(p, na)

    def set_noise(self, residual):
        """Write the lagged residuals e[k-1..k-q] (zero before the first row).

        Also updates the matching rows and columns of the Gram matrix in place.

        Parameters
        ----------
        residual : numpy.ndarray
            Residual of the previous iteration, shape ``(n,)``, in the units of the
            line ([px] for x and y, [rad] for theta).
        """
        p, q, a = self.p, self.q, self.a
        for j in range(1, q + 1):
            a[j:, p + j] = residual[:-j]
            # one matrix-vector product per new column (BLAS gemv)
            np.matmul(a.T, a[:, p + j], out=self._column)
            self.gram[:, p + j] = self._column
            self.gram[p + j, :] = self._column

    def solve(self, q_active, refine=True):
        """Solve with the process columns and the first ``q_active`` noise columns.

        Returns (coefficients in the changed basis, residual, Cholesky
        factor and scale, condition number); raises :class:`_RankError`
        when the scaled regressors are numerically rank-deficient. The
        residual is written into a buffer the next call reuses.

        Parameters
        ----------
        q_active : int
            Number of lagged-residual (noise) columns to include, ``0 <= q_active <= q``.
        refine : bool, default True
            Apply one step of iterative refinement (corrected semi-normal equations).

        Returns
        -------
        gamma : numpy.ndarray
            Coefficients, shape ``(p + q_active,)``: the ``p`` process coefficients in
            the velocity basis, then the noise coefficients ``c1..c_q_active``.
        residual : numpy.ndarray
            Equation error ``target - A gamma``, shape ``(n,)`` (a reused buffer).
        chol : tuple
            ``(factor, s)``: the :func:`scipy.linalg.cho_factor` result of the scaled
            Gram matrix and the scale vector ``s`` (shape ``(p + q_active,)``).
        cond : float
            Condition number of the column-scaled regressors (dimensionless).
        """
        p = self.p
        idx = np.r_[np.arange(p), p + 1 + np.arange(q_active)]
        g = self.gram[np.ix_(idx, idx)]
        h = self.gram[idx, p]
        diag = np.diag(g).copy()
        if np.any(diag <= 0):
            raise _RankError(idx[diag <= 0], np.inf, zero=True)
        s = 1.0 / np.sqrt(diag)
        gs = g * s[:, None] * s[None, :]
        eig, vec = np.linalg.eigh(gs)
        cond = float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else np.inf
        if cond > COND_LIMIT:
            weights = np.abs(vec[:, 0])
            raise _RankError(idx[weights > 0.1 * weights.max()], cond)
        factor = lazy.scipy_linalg().cho_factor(gs)
        gamma = s * lazy.scipy_linalg().cho_solve(factor, s * h)
        w = np.zeros(p + 1 + self.q)
        w[p] = 1.0
        w[idx] = -gamma
        residual = self._residual
        np.matmul(self.a, w, out=residual)          # r = target - A gamma
        if refine:
            # corrected semi-normal equations: d gamma = G^-1 A^T r on the original residual
            np.matmul(self.a.T, residual, out=self._column)
            gamma = gamma + s * lazy.scipy_linalg().cho_solve(factor, s * self._column[idx])
            w[idx] = -gamma
            np.matmul(self.a, w, out=residual)
        return gamma, residual, (factor, s), cond

    def process_coefficients(self, gamma):
        """Coefficients a1..a_na, b1, b2, ... of the original regressors.

        Parameters
        ----------
        gamma : numpy.ndarray
            Coefficients from :meth:`solve`; only the first ``p`` (process) are used.

        Returns
        -------
        numpy.ndarray
            The ``p`` process coefficients mapped back from the velocity basis to
            ``y[k-1..k-na]`` and the inputs.
        """
        return from_velocity(gamma[:self.p], self.na)

    def stderr(self, residual, chol, q_active):
        """Standard errors sqrt(diag(sigma^2 (Phi^T Phi)^-1)), process and noise parts.

        Parameters
        ----------
        residual : numpy.ndarray
            Equation error from :meth:`solve`, shape ``(n,)``.
        chol : tuple
            ``(factor, s)`` from :meth:`solve`.
        q_active : int
            Number of noise columns used in that solve.

        Returns
        -------
        stderr : numpy.ndarray
            Standard errors, shape ``(p + q_active,)``, of the process coefficients
            (in the original basis) then the noise coefficients.
        sigma : float
            Residual standard deviation ``sqrt(||e||^2 / (n - p - q_active))``, in the
            units of the line ([px] or [rad]).
        """
        factor, s = chol
        k = self.p + q_active
        dof = self.n - k
        sigma2 = float(residual @ residual) / dof
        cov = sigma2 * lazy.scipy_linalg().cho_solve(factor, np.eye(k)) * s[:, None] * s[None, :]
        t = np.eye(k)
        t[:self.p, :self.p] = self.m_inv
        cov = t @ cov @ t.T
        self.covariance = cov              # kept for the noise block (spr_margin's stderr)
        return np.sqrt(np.clip(np.diag(cov), 0.0, None)), float(np.sqrt(sigma2))


class _RankError(Exception):
    def __init__(self, columns, cond, zero=False):
        super().__init__()
        self.columns, self.cond, self.zero = columns, cond, zero


def _rank_message(line, err, q_active=0):
    names = column_names(line, q=q_active)
    p = NA + 2
    # index p of the augmented array is the target: map back to column names
    labels = [names[c] if c < p else names[c - 1] for c in err.columns]
    if err.zero:
        what = f"column(s) {labels} are identically zero"
    else:
        what = f"columns {labels} are linearly dependent (condition number {err.cond:.3g})"
    return (f"the regressors of the {line} line are rank-deficient: {what}, so the inputs "
            f"do not excite the model; {EXCITE}.")


def fit_ls(data: pd.DataFrame, delay: int = paper.DELAY) -> RobotModel:
    """Least-squares estimate of the eq. (4) model, each line on its own.

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``, uniformly sampled; the
        inputs must excite the model (e.g. two independent PRBS).
    delay : int
        Input delay ``d`` [samples] (the paper: 8).

    Returns
    -------
    RobotModel
        ``method="ls"``, ``dt`` from the data. ``.stderr``: standard errors
        ``sqrt(diag(sigma^2 (Phi^T Phi)^-1))`` (same layout as
        ``.coefficients``); ``.residuals``: equation errors, columns
        ``x, y, theta`` on the index of ``data`` (NaN for the first
        ``max(2, d)`` rows); ``.info``: rows used, condition number of the
        column-scaled regressors, residual standard deviation per line.

    Raises
    ------
    ValueError
        Bad data (see :func:`paperlib.datasets.schema.validate_data`), a delay not
        smaller than the data, too few samples, or rank-deficient
        regressors (inputs that do not excite the model).
    """
    return _fit(data, delay, iterations=0, noise_order=0, method="ls")


def fit_els(data: pd.DataFrame, delay: int = paper.DELAY, iterations: int = paper.ELS_ITERATIONS,
            noise_order: int = 2) -> RobotModel:
    """Extended least squares (the paper's estimator) of the eq. (4) model.

    Each line gets a moving-average noise model: the equation error is
    ``e[k] + c1 e[k-1] + ... + cq e[k-q]``. Iteration 0 is least squares;
    each of the ``iterations`` further ones appends the residuals of the
    previous iteration, lagged by 1..q samples (zero before the first row),
    as regressors, re-estimates all coefficients and recomputes the
    residuals. So ``iterations=10`` (the paper's 10 iterations) means
    11 solves per line: LS, then 10 ELS re-estimations; ``iterations=0``
    is LS. On noiseless data the residuals are zero to rounding and their
    columns would make the regressors singular: then the noise terms are
    dropped, the result is the LS one, and ``info["noise_dropped"]`` says so.

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    delay : int
        Input delay ``d`` [samples] (the paper: 8).
    iterations : int
        ELS iterations after the initial least squares, >= 0 (the paper: 10).
    noise_order : int
        Order ``q`` of the moving-average noise model, >= 1.

    Returns
    -------
    RobotModel
        ``method="els"``. ``.coefficients``: the process part (a1, a2, b1,
        b2); ``.noise``: index ``c1..cq``, columns ``x, y, theta``;
        ``.stderr``: standard errors of the process coefficients from the
        final regressors (noise columns included); ``.residuals``: the final
        residuals; ``.history``: tidy DataFrame ``iteration, line,
        coefficient, value`` (iteration 0 = LS, no ``c`` rows there);
        ``.info``: rows used, condition numbers, residual standard deviation,
        iterations done and dropped noise terms per line, and the standard
        errors of the noise coefficients.
    """
    iterations = check_count(iterations, "iterations", 0)
    noise_order = check_count(noise_order, "noise_order", 1)
    return _fit(data, delay, iterations, noise_order, method="els")


def _fit(data: pd.DataFrame, delay: int, iterations: int, noise_order: int,
         method: str) -> RobotModel:
    n_params = NA + 2 + (noise_order if iterations > 0 else 0)
    clean, delay, dt = prepare_fit(data, delay, n_params)
    q = noise_order if iterations > 0 else 0
    coefficients, stderr, noise = {}, {}, {}
    residuals = pd.DataFrame(np.nan, index=data.index, columns=list(OUTPUTS))
    history, buffer = [], None
    info = {"n_used": None, "rows": None, "condition": {}, "sigma": {},
            "iterations": {}, "noise_dropped": {}, "noise_stderr": {},
            "noise_covariance": {}}
    for line in OUTPUTS:
        phi, target, rows = line_regressors(clean, line, delay, validated=True)
        solver = _LineSolver(phi, target, line, q=q, buffer=buffer)
        buffer = solver.a
        try:
            gamma, residual, chol, cond = solver.solve(0)
        except _RankError as err:
            raise ValueError(_rank_message(line, err)) from None
        beta = solver.process_coefficients(gamma)
        history += [(0, line, name, v) for name, v in zip(COEFFICIENT_NAMES, beta, strict=True)]
        q_active, done, dropped, c = 0, 0, None, np.zeros(q)
        if q and np.sqrt(residual @ residual) <= NOISE_TOL * solver.target_norm:
            dropped = (f"residuals are negligible (||e|| <= {NOISE_TOL:g} ||{line}||, "
                       "noiseless data): noise terms dropped, LS result kept")
        elif q:
            for it in range(1, iterations + 1):
                solver.set_noise(residual)
                try:
                    sol = solver.solve(q, refine=(it == iterations))
                except _RankError:
                    dropped = (f"lagged residuals made the regressors rank-deficient at "
                               f"iteration {it}: stopped, estimate of iteration {it - 1} kept")
                    break
                gamma, residual, chol, cond = sol
                q_active, done = q, it
                beta = solver.process_coefficients(gamma)
                c = gamma[solver.p:]
                history += [(it, line, name, v)
                            for name, v in zip(COEFFICIENT_NAMES, beta, strict=True)]
                history += [(it, line, f"c{j + 1}", v) for j, v in enumerate(c)]
        se, sigma = solver.stderr(residual, chol, q_active)
        coefficients[line], stderr[line] = beta, se[:solver.p]
        noise[line] = c
        values = np.full(len(clean), np.nan)
        values[rows] = residual
        residuals[line] = values
        info["condition"][line] = float(cond)
        info["sigma"][line] = sigma
        info["iterations"][line] = done
        info["noise_dropped"][line] = dropped
        info["noise_stderr"][line] = se[solver.p:] if q_active else np.full(q, np.nan)
        info["noise_covariance"][line] = (solver.covariance[solver.p:, solver.p:] if q_active
                                          else np.full((q, q), np.nan))
        info["n_used"], info["rows"] = len(rows), (int(rows[0]), int(rows[-1]))
    index = list(COEFFICIENT_NAMES)
    result = dict(
        coefficients=pd.DataFrame(coefficients, index=index),
        delay=delay, dt=dt, stderr=pd.DataFrame(stderr, index=index),
        residuals=residuals, method=method, info=info)
    if method == "els":
        names = [f"c{j + 1}" for j in range(noise_order)]
        result["noise"] = pd.DataFrame(
            {line: (noise[line] if len(noise[line]) else np.zeros(noise_order))
             for line in OUTPUTS}, index=names)
        info["noise_stderr"] = pd.DataFrame(
            {line: (v if len(v) else np.full(noise_order, np.nan))
             for line, v in info["noise_stderr"].items()}, index=names)
        result["history"] = pd.DataFrame(history,
                                         columns=["iteration", "line", "coefficient", "value"])
        info["iteration_convention"] = ("iteration 0 is least squares; iterations 1..n each "
                                        "re-estimate with the lagged residuals of the previous one")
    else:
        del info["iterations"], info["noise_dropped"], info["noise_stderr"]
        del info["noise_covariance"]
    return RobotModel(**result)


def spr_margin(noise: pd.DataFrame | RobotModel, n_grid: int = 4096) -> pd.DataFrame:
    """The convergence condition of extended least squares, per line: ``min Re(1/C) - 1/2``.

    Extended least squares is a pseudo-linear regression. Its textbook
    convergence condition (Ljung, 1977; Ljung and Söderström, *Theory and
    Practice of Recursive Identification*, 1983) is that ``1/C(e^jw) - 1/2``
    be strictly positive real: ``Re(1/C(e^jw)) > 1/2`` at every frequency.
    A negative margin means the condition fails, and the iterations need not
    settle; a margin near zero means they settle slowly.

    Parameters
    ----------
    noise : pandas.DataFrame or RobotModel
        The moving-average coefficients ``c1..cq`` per line (a model's
        ``.noise``), or a model that has them.
    n_grid : int
        Frequencies on ``[0, pi]`` [rad/sample].

    Returns
    -------
    pandas.DataFrame
        Index: the lines; columns ``margin`` (the minimum of
        ``Re(1/C) - 1/2``), ``omega`` [rad/sample], where it is reached, and
        ``stderr``: the margin's standard error by the delta method from the
        covariance of the estimated ``c1..cq`` (``fit_els`` keeps it in
        ``info["noise_covariance"]``; NaN for a bare table). The margin is that
        of the *estimated* C: a margin within about two standard errors of 0 does
        not tell on which side the true C lies.

    Notes
    -----
    At the minimising frequency the derivative of the minimum is the partial
    derivative (envelope theorem): ``d Re(1/C) / d c_k = Re(-e^{-jk w} / C(e^{jw})^2)``,
    and ``stderr = sqrt(g^T Cov(c) g)``.
    """
    table = getattr(noise, "noise", noise)
    if not isinstance(table, pd.DataFrame):
        raise ValueError("noise must be a DataFrame of c1..cq per line or a model with .noise "
                         "(fit_els or fit_pem with noise='armax').")
    n_grid = check_count(n_grid, "n_grid", 8)
    omega = np.linspace(0.0, np.pi, n_grid)
    values = _inverse_c_real(table.to_numpy(dtype=float).T, omega) - 0.5
    i = np.argmin(values, axis=1)
    stderr = np.full(len(i), np.nan)
    covariance = noise.info.get("noise_covariance") if isinstance(noise, RobotModel) else None
    if covariance is not None:
        c = table.to_numpy(dtype=float).T
        k = np.arange(1, c.shape[1] + 1)
        for j, line in enumerate(table.columns):
            z = np.exp(-1j * k * omega[i[j]])                  # e^{-jkw*}
            grad = (-z / (1.0 + c[j] @ z) ** 2).real
            cov = np.asarray(covariance[line], dtype=float)
            stderr[j] = float(np.sqrt(grad @ cov @ grad))
    return pd.DataFrame({"margin": values[np.arange(len(i)), i], "omega": omega[i],
                         "stderr": stderr}, index=table.columns)


def _inverse_c_real(c: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Re(1 / C(e^jw)) for each row ``c1..cq`` of ``c`` (one row per polynomial) on ``omega``.

    One matrix product for all polynomials and frequencies (scipy's ``freqz`` takes one
    polynomial at a time).
    """
    c = np.atleast_2d(c)
    powers = np.exp(-1j * np.outer(np.arange(1, c.shape[1] + 1), omega))   # e^{-jkw}
    return (1.0 / (1.0 + c @ powers)).real


def spr_margin_history(history: pd.DataFrame | RobotModel, n_grid: int = 4096) -> pd.DataFrame:
    """The ELS convergence margin of every iteration: :func:`spr_margin` of its ``c1..cq``.

    Parameters
    ----------
    history : pandas.DataFrame or RobotModel
        ``fit_els(...).history`` (columns ``iteration, line, coefficient,
        value``), or the fitted model itself (its ``.history`` is used); the
        iterations with noise coefficients (1..n) are used.
    n_grid : int
        Frequencies on ``[0, pi]`` [rad/sample].

    Returns
    -------
    pandas.DataFrame
        Index ``iteration``; one column per line: ``min Re(1/C) - 1/2`` of
        the noise model fitted at that iteration (negative: the condition
        fails).
    """
    needed = {"iteration", "line", "coefficient", "value"}
    if not isinstance(history, pd.DataFrame) and hasattr(history, "history"):
        if history.history is None:
            raise ValueError("this model keeps no iteration history: pass a model from "
                             "fit_els(...) (or its .history).")
        history = history.history                    # a fitted model: use its iterations
    if not isinstance(history, pd.DataFrame) or not needed <= set(history.columns):
        raise ValueError(f"history must be a DataFrame with columns {sorted(needed)} "
                         "(fit_els(...).history).")
    noise = history[history["coefficient"].astype(str).str.fullmatch(r"c\d+")]
    if noise.empty:
        raise ValueError("history has no noise coefficients c1..cq: fit with iterations >= 1 "
                         "(iteration 0 is least squares, which has none).")
    lines = list(dict.fromkeys(noise["line"]))
    n_grid = check_count(n_grid, "n_grid", 8)
    wide = noise.pivot(index=["iteration", "line"], columns="coefficient", values="value")
    order = sorted(wide.columns, key=lambda name: int(name[1:]))
    values = _inverse_c_real(wide[order].to_numpy(dtype=float), np.linspace(0.0, np.pi, n_grid))
    margins = pd.Series(values.min(axis=1) - 0.5, index=wide.index)
    out = margins.unstack("line")[lines]
    out.columns.name = None
    return out
