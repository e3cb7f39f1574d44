"""Identification of the eq. (4) model: dead time, sampling time, LS and ELS, validation.

The order of the paper's section 3:

1. :func:`estimate_delay` reads the dead time off a step response (Fig. 4)
   and :func:`delay_samples` turns it into the delay ``d`` [samples].
2. :func:`sampling_time_check` is the sampling-time rule of Billings and
   Aguirre (1995), the paper's ref. [10].
3. :func:`fit_ls` and :func:`fit_els` estimate the twelve coefficients of
   eq. (4) by least squares and by extended least squares (the paper's
   method: 10 iterations, eq. 5). Both build their regressors with the one
   single-output ARX builder :func:`arx_regressors`.
4. :func:`fit_metrics`, :func:`validate` and :func:`residual_correlations`
   judge a model: one-step and free-run fit, residual whiteness and
   residual-input independence with their 95 % bands.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import linalg, signal

from .checks import DataError, check_delay, sampling_time, validate_data
from .model import COEFFICIENT_NAMES, OUTPUTS, RobotModel

#: Lagged outputs in every line of eq. (4).
NA = 2
#: ELS drops its noise terms when ``||e|| <= NOISE_TOL ||y||`` (noiseless data).
NOISE_TOL = 1e-10
#: Largest condition number accepted for the column-scaled regressors.
COND_LIMIT = 1e6
#: How the inputs of each line are multiplied (eq. 4).
INPUT_FACTOR = {"x": "cos(theta[k-1])", "y": "sin(theta[k-1])", "theta": "1"}
_EXCITE = ("excite both inputs independently, e.g. with paperlib.signals.prbs(n, amplitude, "
           "seed=...) using a different seed for u1 and u2")


# --------------------------------------------------------------------------- regressors
def arx_regressors(y, inputs, delay, factor=None, na=NA):
    """Regressor matrix of one single-output ARX line (eq. 4 when ``na = 2``).

    Row ``k`` (for ``k = max(na, delay) .. N-1``) holds::

        y[k-1], ..., y[k-na], u1[k-d] f[k], u2[k-d] f[k], ...

    and the target is ``y[k]``.

    Parameters
    ----------
    y : array_like, shape (N,)
        The output of the line.
    inputs : array_like, shape (N, m) or sequence of m arrays of length N
        The inputs [command units].
    delay : int
        Input delay ``d`` [samples], ``1 <= d < N``.
    factor : array_like, shape (N,), optional
        ``factor[k]`` multiplies the inputs of the equation for sample ``k``
        (``cos(theta[k-1])`` for the x line, ``sin(theta[k-1])`` for y);
        default 1 (a linear ARX line, theta).
    na : int
        Number of lagged outputs, at least 1.

    Returns
    -------
    phi : numpy.ndarray, shape (N - max(na, d), na + m)
        The regressors, Fortran-ordered (columns contiguous).
    target : numpy.ndarray, shape (N - max(na, d),)
        ``y[k]`` for the same rows.
    rows : numpy.ndarray of int
        The sample index ``k`` of each row.
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"y must be 1-D (one output line), got shape {y.shape}.")
    n = len(y)
    u = np.asarray(inputs, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    elif u.ndim == 2 and u.shape[0] != n and u.shape[1] == n:
        u = u.T                             # a sequence of input arrays
    if u.ndim != 2 or u.shape[0] != n:
        raise ValueError(f"inputs must have one row per sample of y ({n}), got shape {u.shape}; "
                         "pass an (N, m) array or a list of m arrays of length N.")
    if int(na) != na or na < 1:
        raise ValueError(f"na must be a whole number of lagged outputs >= 1, got {na!r}.")
    na = int(na)
    delay = check_delay(delay, n)
    first = max(na, delay)
    if first >= n:
        raise ValueError(f"{n} samples leave no row after the first {first}; use more data.")
    if factor is None:
        f = 1.0
    else:
        f = np.asarray(factor, dtype=float)
        if f.shape != (n,):
            raise ValueError(f"factor must have shape ({n},), got {f.shape}.")
        f = f[first:]
    m = u.shape[1]
    phi = np.empty((n - first, na + m), order="F")
    for j in range(1, na + 1):
        phi[:, j - 1] = y[first - j:n - j]
    for i in range(m):
        np.multiply(u[first - delay:n - delay, i], f, out=phi[:, na + i])
    return phi, y[first:].copy(), np.arange(first, n)


def line_regressors(data, line, delay=8):
    """Regressors of one line of eq. (4) from a dataset (see :func:`arx_regressors`).

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    line : {"x", "y", "theta"}
        Which equation.
    delay : int
        Input delay ``d`` [samples].

    Returns
    -------
    phi, target, rows
        Columns ``line[k-1], line[k-2], u1[k-d] f[k], u2[k-d] f[k]`` with
        ``f = cos(theta[k-1])``, ``sin(theta[k-1])`` or 1.
    """
    if line not in OUTPUTS:
        raise ValueError(f"line must be one of {list(OUTPUTS)}, got {line!r}.")
    clean = validate_data(data, min_samples=1)
    delay = check_delay(delay, len(clean))
    return _line_regressors(clean, line, delay)


def _line_regressors(clean, line, delay):
    theta = clean["theta"].to_numpy()
    factor = None
    if line != "theta":
        function = np.cos if line == "x" else np.sin
        factor = np.empty(len(theta))
        factor[0] = np.nan                   # never used: rows start at k >= 2
        function(theta[:-1], out=factor[1:])
    inputs = clean[["u1", "u2"]].to_numpy()
    return arx_regressors(clean[line].to_numpy(), inputs, delay, factor=factor, na=NA)


def _column_names(line, na=NA, q=0):
    f = INPUT_FACTOR[line]
    inputs = [f"u{i}[k-d]" + ("" if f == "1" else f"*{f}") for i in (1, 2)]
    return [f"{line}[k-{j}]" for j in range(1, na + 1)] + inputs + \
        [f"e[k-{j}]" for j in range(1, q + 1)]


# ------------------------------------------------------------------------------ solver
class _LineSolver:
    """Least squares of one line, with the fixed (process) block formed once.

    Written by hand because no library offers an extended least squares
    whose regressors are a fixed block plus a few lagged-residual columns
    that change each iteration: ``numpy.linalg.lstsq`` refactors the whole
    N x (p + q) matrix every iteration (about 0.15 s at N = 1e6), which
    would cost 10 iterations x 3 lines several seconds.

    The numerics, in order:

    * a change of basis makes the problem well conditioned: ``y[k-1]`` and
      ``y[k-2]`` (positions of hundreds of pixels, nearly equal) become
      ``y[k-1]`` and ``y[k-1] - y[k-2]`` (the velocity), and the target
      becomes ``y[k] - y[k-1]``. The residual and the fitted model are the
      same; the condition number of the column-scaled regressors drops from
      about 1e3-1e4 to about 2, so the normal equations lose nothing;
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
        a[:, 0] = phi[:, 0]
        for i in range(1, na):
            np.subtract(phi[:, i - 1], phi[:, i], out=a[:, i])
        a[:, na:p] = phi[:, na:]
        np.subtract(target, phi[:, 0], out=a[:, p])
        self.a = a
        self.gram = np.zeros((p + 1 + q, p + 1 + q))
        block = a[:, :p + 1]
        self.gram[:p + 1, :p + 1] = block.T @ block
        self.target_norm = float(np.sqrt(target @ target))
        self._residual = np.empty(n)
        self._column = np.empty(p + 1 + q)
        # beta = M^-1 gamma maps the coefficients of the changed basis back
        # to those of y[k-1], ..., y[k-na]:  y[k-j] = y[k-1] - sum_{i<j} dy[k-i].
        m = np.eye(p)
        m[0, :na] = 1.0
        for j in range(na):
            m[1:j + 1, j] = -1.0
        self.m_inv = np.linalg.inv(m)

    def set_noise(self, residual):
        """Write the lagged residuals e[k-1..k-q] (zero before the first row)."""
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
        """
        p = self.p
        idx = np.r_[np.arange(p), p + 1 + np.arange(q_active)]
        g = self.gram[np.ix_(idx, idx)]
        h = self.gram[idx, p]
        diag = np.diag(g).copy()
        if np.any(diag <= 0):
            raise _RankError(idx[diag <= 0], np.inf)
        s = 1.0 / np.sqrt(diag)
        gs = g * s[:, None] * s[None, :]
        eig, vec = np.linalg.eigh(gs)
        cond = float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else np.inf
        if cond > COND_LIMIT:
            weights = np.abs(vec[:, 0])
            raise _RankError(idx[weights > 0.1 * weights.max()], cond)
        factor = linalg.cho_factor(gs)
        gamma = s * linalg.cho_solve(factor, s * h)
        w = np.zeros(p + 1 + self.q)
        w[p] = 1.0
        w[idx] = -gamma
        residual = self._residual
        np.matmul(self.a, w, out=residual)          # r = target - A gamma
        if refine:
            # corrected semi-normal equations: d gamma = G^-1 A^T r on the original residual
            np.matmul(self.a.T, residual, out=self._column)
            gamma = gamma + s * linalg.cho_solve(factor, s * self._column[idx])
            w[idx] = -gamma
            np.matmul(self.a, w, out=residual)
        return gamma, residual, (factor, s), cond

    def process_coefficients(self, gamma):
        """Coefficients a1..a_na, b1, b2, ... of the original regressors."""
        g = np.array(gamma[:self.p], dtype=float)
        g[0] += 1.0                      # the target was y[k] - y[k-1]
        return self.m_inv @ g

    def stderr(self, residual, chol, q_active):
        """Standard errors sqrt(diag(sigma^2 (Phi^T Phi)^-1)), process and noise parts."""
        factor, s = chol
        k = self.p + q_active
        dof = self.n - k
        sigma2 = float(residual @ residual) / dof
        cov = sigma2 * linalg.cho_solve(factor, np.eye(k)) * s[:, None] * s[None, :]
        t = np.eye(k)
        t[:self.p, :self.p] = self.m_inv
        cov = t @ cov @ t.T
        return np.sqrt(np.clip(np.diag(cov), 0.0, None)), float(np.sqrt(sigma2))


class _RankError(Exception):
    def __init__(self, columns, cond):
        super().__init__()
        self.columns, self.cond = columns, cond


def _rank_message(line, err, q_active=0):
    names = _column_names(line, q=q_active)
    p = NA + 2
    # index p of the augmented array is the target: map back to column names
    labels = [names[c] if c < p else names[c - 1] for c in err.columns]
    if np.isinf(err.cond):
        what = f"column(s) {labels} are identically zero"
    else:
        what = f"columns {labels} are linearly dependent (condition number {err.cond:.3g})"
    return (f"the regressors of the {line} line are rank-deficient: {what}, so the inputs "
            f"do not excite the model; {_EXCITE}.")


# ------------------------------------------------------------------------------ fitting
def _prepare(data, delay, n_params):
    clean = validate_data(data, min_samples=1)
    delay = check_delay(delay, len(clean))
    needed = max(NA, delay) + n_params + 1
    if len(clean) < needed:
        raise DataError(
            f"data has {len(clean)} samples, fewer than the {needed} the model needs "
            f"(max(2, delay={delay}) samples of history plus {n_params} parameters plus one "
            "for the noise variance); record a longer experiment.")
    return clean, delay, sampling_time(clean)


def _check_count(value, name, minimum):
    if isinstance(value, bool) or int(value) != value or value < minimum:
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}.")
    return int(value)


def fit_ls(data, delay=8):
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
        Bad data (see :func:`paperlib.checks.validate_data`), a delay not
        smaller than the data, too few samples, or rank-deficient
        regressors (inputs that do not excite the model).
    """
    return _fit(data, delay, iterations=0, noise_order=0, method="ls")


def fit_els(data, delay=8, iterations=10, noise_order=2):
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
        ELS iterations after the initial least squares, >= 0.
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
    iterations = _check_count(iterations, "iterations", 0)
    noise_order = _check_count(noise_order, "noise_order", 1)
    return _fit(data, delay, iterations, noise_order, method="els")


def _fit(data, delay, iterations, noise_order, method):
    n_params = NA + 2 + (noise_order if iterations > 0 else 0)
    clean, delay, dt = _prepare(data, delay, n_params)
    q = noise_order if iterations > 0 else 0
    coefficients, stderr, noise = {}, {}, {}
    residuals = pd.DataFrame(np.nan, index=data.index, columns=list(OUTPUTS))
    history, buffer = [], None
    info = {"n_used": None, "rows": None, "condition": {}, "sigma": {},
            "iterations": {}, "noise_dropped": {}, "noise_stderr": {}}
    for line in OUTPUTS:
        phi, target, rows = _line_regressors(clean, line, delay)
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
    return RobotModel(**result)


# ----------------------------------------------------------------------------- dead time
def delay_samples(dead_time, dt):
    """A dead time [s] as a whole number of samples of ``dt`` [s] (rounded, at least 1).

    The paper: 215 ms at 27 ms gives ``d = 8``.
    """
    if not (np.isfinite(dead_time) and dead_time >= 0):
        raise ValueError(f"dead_time must be a finite time >= 0 s, got {dead_time!r}.")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive sampling time in seconds, got {dt!r}.")
    return max(1, int(np.round(dead_time / dt)))


def _step_responses(length, poles, response):
    """Unit-step responses at m = 1..length samples after the onset, one row per pole."""
    m = np.arange(1, length + 1)
    p = poles[:, None]
    lag = (1.0 - p ** m) / (1.0 - p)          # 1 / (1 - p z^-1): 1, 1 + p, ...
    return np.cumsum(lag, axis=1) if response == "integrating" else lag


def estimate_delay(t, u, y, threshold=None, window=20, response="integrating", drift=False):
    """Dead time [s] of a step response: from the input step to the start of the output's answer.

    Method: the step time is the first sample at which ``u`` differs from
    its first value. The output's pre-step samples give a baseline (their
    mean, or a fitted line if ``drift``) and a noise level ``s`` (their
    standard deviation). The answer is first *detected* where ``y`` leaves
    the band baseline +- ``threshold`` (default ``4 s``, at least 1e-9 of
    the largest deviation) for three samples in a row. Because an
    integrating position starts slowly, the detection comes late; the
    onset is then *fitted*: for every candidate onset ``k0`` up to the
    detection, the deviation over the window from the step to ``window``
    samples past the detection is fitted (least squares) by zero before
    ``k0`` and the step response of an integrator with a first-order lag
    after it (``response="integrating"``, the form of eq. 4 with
    ``a1 + a2 = 1``; its pole is searched on a grid 0..0.975), or of a
    first-order lag alone (``response="lag"``). The best ``k0`` is the
    first sample of the answer, so on a model with delay ``d`` the result
    is ``d dt``. It is within one sample on clean data and on simulated
    steps with moderate noise.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time stamps [s], uniformly spaced.
    u : array_like, shape (N,) or (N, m)
        The input(s) [command units]; the first change of any column is the step.
    y : array_like or pandas.DataFrame, shape (N,) or (N, c)
        The output (or several, e.g. columns ``x, y, theta``). With several
        outputs, the onset of the one that answers most clearly (largest
        deviation relative to its band) is used: a weak answer buried in
        noise gives a poorer onset; outputs that never leave their band are
        ignored.
    threshold : float, optional
        Half-width of the pre-step band, in the output's units (the same
        for every output); default ``4 s``.
    window : int
        Samples past the detection used to fit the onset.
    response : {"integrating", "lag"}
        Shape fitted at the onset.
    drift : bool
        Fit a line to the pre-step samples (an output already moving).

    Returns
    -------
    float
        Dead time [s]: ``t[onset] - t[step]``.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 3:
        raise ValueError(f"t must be a 1-D array of at least 3 time stamps, got shape {t.shape}.")
    n = len(t)
    u = np.asarray(u, dtype=float)
    u = u[:, None] if u.ndim == 1 else u
    y_arr = np.asarray(y, dtype=float)
    y_arr = y_arr[:, None] if y_arr.ndim == 1 else y_arr
    if u.ndim != 2 or u.shape[0] != n or y_arr.ndim != 2 or y_arr.shape[0] != n:
        raise ValueError(f"t, u and y must have the same number of samples ({n}); got u of "
                         f"shape {u.shape} and y of shape {y_arr.shape}.")
    for name, values in (("t", t), ("u", u), ("y", y_arr)):
        if not np.isfinite(values).all():
            raise ValueError(f"{name} contains NaN or inf; drop or interpolate those samples.")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if dt <= 0 or np.any(np.abs(steps - dt) > 1e-3 * dt):
        raise ValueError("t is not uniformly spaced; resample to a constant sampling time first.")
    if response not in ("integrating", "lag"):
        raise ValueError(f"response must be 'integrating' or 'lag', got {response!r}.")
    window = _check_count(window, "window", 1)
    if threshold is not None and not (np.isfinite(threshold) and threshold > 0):
        raise ValueError(f"threshold must be a positive band half-width, got {threshold!r}.")
    changed = np.flatnonzero(np.any(u != u[0], axis=1))
    if len(changed) == 0:
        raise ValueError("u never changes: estimate_delay needs a record with a step in u.")
    start = int(changed[0])
    need = 3 if threshold is None else 1
    if start < need + (1 if drift else 0):
        raise ValueError(f"the step comes at sample {start}, leaving too few pre-step samples "
                         "to set the output's baseline and noise band; record some samples "
                         "before the step (or give threshold).")
    found = [_onset(y_arr[:, j], start, threshold, window, response, drift)
             for j in range(y_arr.shape[1])]
    found = [f for f in found if f is not None]
    if not found:
        raise ValueError("the output never leaves its pre-step band after the step; use a "
                         "larger step, a longer record, or a smaller threshold.")
    onset, _ = max(found, key=lambda f: f[1])          # the clearest answer
    return float(t[onset] - t[start])


def _onset(y, start, threshold, window, response, drift):
    """First sample of the answer of one output to a step at ``start``, and its clarity.

    Returns ``(onset, largest deviation / band)``, or None if the output never
    leaves its band.
    """
    k_pre = np.arange(start)
    pre = y[:start]
    if drift:
        slope, intercept = np.polyfit(k_pre, pre, 1)
        baseline = intercept + slope * np.arange(len(y))
        dof = max(start - 2, 1)
    else:
        baseline = np.full(len(y), pre.mean())
        dof = max(start - 1, 1)
    dev = y - baseline
    noise = np.sqrt(np.sum((pre - baseline[:start]) ** 2) / dof)
    largest = np.max(np.abs(dev[start:]))
    if largest == 0:
        return None
    band = max(4.0 * noise if threshold is None else threshold, 1e-9 * largest)
    outside = np.abs(dev[start:]) > band
    persist = min(3, len(outside))
    run = np.lib.stride_tricks.sliding_window_view(outside, persist).all(axis=1)
    if not run.any():
        return None
    detected = start + int(np.argmax(run))
    # candidate onsets: the detection and up to 2 windows before it (not before the step)
    first = max(start, detected - 2 * window)
    end = min(len(y), detected + window + 1)
    segment = dev[first:end]
    length = len(segment)
    poles = np.linspace(0.0, 0.975, 40)
    shapes = _step_responses(length, poles, response)             # (poles, length)
    candidates = np.arange(first, detected + 1)
    offsets = candidates - first
    # basis[c, p, i]: response of pole p at window sample i for onset candidates[c]
    i = np.arange(length)
    lagged = i[None, :] - offsets[:, None]                        # samples since onset - 1
    basis = np.where(lagged[:, None, :] >= 0,
                     shapes[:, np.clip(lagged, 0, None)].transpose(1, 0, 2), 0.0)
    energy = np.einsum("cpi,cpi->cp", basis, basis)
    projection = np.einsum("cpi,i->cp", basis, segment)
    # least squares gain per (candidate, pole): loss = |seg|^2 - proj^2 / energy
    loss = segment @ segment - projection ** 2 / energy
    best = np.unravel_index(np.argmin(loss), loss.shape)
    return int(candidates[best[0]]), largest / band


# ------------------------------------------------------------------------- sampling time
@dataclass(frozen=True)
class SamplingTimeCheck:
    """Result of :func:`sampling_time_check` (Billings and Aguirre, 1995).

    Attributes
    ----------
    tau_linear, tau_squared : float
        Lag [s] of the first minimum of the autocorrelation of ``y - mean(y)``
        and of ``y'^2 - mean(y'^2)`` (``y' = y - mean(y)``).
    tau_m : float
        The smaller of the two [s].
    T_min, T_max : float
        The recommended range of the sampling time, ``tau_m/20 .. tau_m/10`` [s].
    lags : numpy.ndarray
        Lags [s] of the two curves.
    r_linear, r_squared : numpy.ndarray
        The two autocorrelations, normalised to 1 at lag 0.
    """

    tau_linear: float
    tau_squared: float
    tau_m: float
    T_min: float
    T_max: float
    lags: np.ndarray
    r_linear: np.ndarray
    r_squared: np.ndarray

    def accepts(self, T):
        """True if a sampling time ``T`` [s] lies in ``[T_min, T_max]``."""
        return bool(self.T_min <= T <= self.T_max)


def _autocorrelation(x, max_lag):
    """Biased autocorrelation of a zero-mean signal, normalised to 1 at lag 0 (FFT)."""
    full = signal.correlate(x, x, mode="full", method="fft")
    middle = len(x) - 1
    r = full[middle:middle + max_lag + 1]
    return r / r[0]


def _first_minimum(r):
    """Index of the first local minimum of ``r`` after lag 0 (None if none)."""
    d = np.diff(r)
    rising = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    return int(rising[0]) + 1 if len(rising) else None


def sampling_time_check(y, dt_fast, max_lag=None):
    """The sampling-time rule of Billings and Aguirre (1995), the paper's ref. [10].

    Sample the output fast (``dt_fast``), find the first minimum of the
    autocorrelation of ``y' = y - mean(y)`` and of ``y'^2 - mean(y'^2)``;
    ``tau_m`` is the smaller of the two lags, and a good sampling time lies
    between ``tau_m/20`` and ``tau_m/10``.

    Parameters
    ----------
    y : array_like, shape (N,)
        One output, sampled every ``dt_fast``.
    dt_fast : float
        Its sampling time [s].
    max_lag : int, optional
        Longest lag searched [samples]; default ``N // 2``.

    Returns
    -------
    SamplingTimeCheck
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or len(y) < 8:
        raise ValueError(f"y must be a 1-D record of at least 8 samples, got shape {y.shape}.")
    if not np.isfinite(y).all():
        raise ValueError("y contains NaN or inf; drop or interpolate those samples.")
    if not (np.isfinite(dt_fast) and dt_fast > 0):
        raise ValueError(f"dt_fast must be a positive sampling time in seconds, got {dt_fast!r}.")
    n = len(y)
    max_lag = n // 2 if max_lag is None else _check_count(max_lag, "max_lag", 2)
    max_lag = min(max_lag, n - 1)
    linear = y - y.mean()
    squared = linear ** 2
    squared = squared - squared.mean()
    scale = np.max(np.abs(y)) if np.any(y) else 1.0
    if np.sqrt(np.mean(linear ** 2)) <= 1e-12 * scale:
        raise ValueError("y is constant: its autocorrelation is undefined; record an output "
                         "that moves (e.g. the response to a PRBS).")
    r_lin = _autocorrelation(linear, max_lag)
    r_sq = _autocorrelation(squared, max_lag) if np.any(squared) else np.full(max_lag + 1, np.nan)
    k_lin, k_sq = _first_minimum(r_lin), _first_minimum(r_sq)
    if k_lin is None and k_sq is None:
        raise ValueError(f"neither autocorrelation has a minimum within {max_lag} lags; "
                         "record a longer experiment or pass a larger max_lag.")
    tau_lin = np.nan if k_lin is None else k_lin * dt_fast
    tau_sq = np.nan if k_sq is None else k_sq * dt_fast
    tau_m = float(np.nanmin([tau_lin, tau_sq]))
    return SamplingTimeCheck(float(tau_lin), float(tau_sq), tau_m, tau_m / 20, tau_m / 10,
                             np.arange(max_lag + 1) * dt_fast, r_lin, r_sq)


# ---------------------------------------------------------------------------- validation
def _as_frame(values, name):
    if isinstance(values, pd.DataFrame):
        return values
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 1-D or 2-D, got shape {arr.shape}.")
    return pd.DataFrame(arr)


def fit_metrics(measured, predicted):
    """RMSE and normalised fit [%] of a prediction, per output.

    ``fit = 100 (1 - ||y - yhat|| / ||y - mean(y)||)``: 100 % is perfect,
    0 % is no better than the mean. Rows where either is NaN (no
    prediction yet) are left out.

    Parameters
    ----------
    measured, predicted : pandas.DataFrame or array_like
        Same shape; with DataFrames, the columns of ``predicted`` found in
        ``measured`` (e.g. ``x, y, theta``) are compared, rows by index.

    Returns
    -------
    pandas.DataFrame
        Index: the outputs; columns ``rmse`` (units of the output) and ``fit_percent``.
    """
    measured, predicted = _as_frame(measured, "measured"), _as_frame(predicted, "predicted")
    if isinstance(measured.columns, pd.RangeIndex) != isinstance(predicted.columns,
                                                                 pd.RangeIndex):
        raise ValueError("measured and predicted must both be arrays or both DataFrames.")
    columns = [c for c in predicted.columns if c in measured.columns and c != "t"]
    if not columns:
        raise ValueError("measured and predicted share no output column; name them alike "
                         "(e.g. x, y, theta).")
    if len(measured) != len(predicted):
        raise ValueError(f"measured has {len(measured)} rows, predicted {len(predicted)}; "
                         "compare records of the same length.")
    out = {}
    for c in columns:
        y = measured[c].to_numpy(dtype=float)
        yhat = predicted[c].to_numpy(dtype=float)
        ok = np.isfinite(y) & np.isfinite(yhat)
        if ok.sum() < 2:
            raise ValueError(f"output {c!r} has fewer than 2 rows with both a measurement "
                             "and a prediction.")
        err = y[ok] - yhat[ok]
        spread = np.linalg.norm(y[ok] - y[ok].mean())
        fit = 100.0 * (1.0 - np.linalg.norm(err) / spread) if spread > 0 else np.nan
        out[c] = (float(np.sqrt(np.mean(err ** 2))), float(fit))
    return pd.DataFrame.from_dict(out, orient="index", columns=["rmse", "fit_percent"])


def validate(model, data):
    """One-step-ahead and free-run fit of a model on a record.

    The one-step prediction is ``model.predict(data, 1)``; the free run is
    ``model.simulate`` from the recorded inputs, started at the measured
    first sample (so the record should start with the robot at rest).

    Parameters
    ----------
    model : RobotModel
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``, sampled at ``model.dt``.

    Returns
    -------
    pandas.DataFrame
        Index ``x, y, theta``; columns ``one_step_rmse``,
        ``one_step_fit_percent``, ``free_run_rmse``, ``free_run_fit_percent``
        (RMSE in px or rad).
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    one_step = model.predict(data, 1)
    clean = validate_data(data)
    first = clean.iloc[0]
    free = model.simulate(clean["u1"], clean["u2"],
                          initial={c: first[c] for c in OUTPUTS})
    free.index = data.index
    measured = data[list(OUTPUTS)]
    a = fit_metrics(measured, one_step[list(OUTPUTS)]).add_prefix("one_step_")
    b = fit_metrics(measured, free[list(OUTPUTS)]).add_prefix("free_run_")
    return pd.concat([a, b], axis=1).loc[list(OUTPUTS)]


@dataclass(frozen=True)
class ResidualCorrelations:
    """Result of :func:`residual_correlations`.

    Attributes
    ----------
    auto : pandas.DataFrame
        Index ``lag`` 0..max_lag [samples]; one column per residual.
    cross : pandas.DataFrame
        Index ``lag`` -max_lag..max_lag; columns ``(residual, input)``;
        ``cross.loc[tau] = corr(e[k], u[k - tau])`` (positive lags: the
        input leads).
    band : float
        The 95 % band ``1.96 / sqrt(N)`` of a white, independent residual.
    n : int
        Samples used.
    """

    auto: pd.DataFrame
    cross: pd.DataFrame
    band: float
    n: int

    def outside_band(self):
        """Fraction of lags (lag 0 of ``auto`` excluded) outside the band, per column."""
        auto = (self.auto.iloc[1:].abs() > self.band).mean()
        cross = (self.cross.abs() > self.band).mean()
        return auto, cross


def residual_correlations(residuals, u, max_lag=20):
    """Residual autocorrelation and residual-input cross-correlation with 95 % bands.

    A good model leaves residuals that are white (autocorrelation inside
    +-1.96/sqrt(N) at every lag but 0) and independent of the inputs
    (cross-correlation inside the band at every lag). Rows where a
    residual is NaN (the first rows of a fit) are dropped.

    Parameters
    ----------
    residuals : pandas.DataFrame or array_like, shape (N,) or (N, c)
        E.g. ``model.residuals`` (columns ``x, y, theta``).
    u : pandas.DataFrame or array_like, shape (N,) or (N, m)
        The inputs, e.g. ``data[["u1", "u2"]]``, row-aligned with ``residuals``.
    max_lag : int
        Largest lag [samples].

    Returns
    -------
    ResidualCorrelations
    """
    e = _as_frame(residuals, "residuals")
    v = _as_frame(u, "u")
    if len(e) != len(v):
        raise ValueError(f"residuals have {len(e)} rows and u {len(v)}; pass row-aligned data.")
    max_lag = _check_count(max_lag, "max_lag", 1)
    e_val, v_val = e.to_numpy(dtype=float), v.to_numpy(dtype=float)
    ok = np.isfinite(e_val).all(axis=1) & np.isfinite(v_val).all(axis=1)
    e_val, v_val = e_val[ok], v_val[ok]
    n = len(e_val)
    if n <= max_lag + 1:
        raise ValueError(f"{n} usable rows are not more than max_lag + 1 = {max_lag + 1}; "
                         "use a smaller max_lag or more data.")
    e_val = e_val - e_val.mean(axis=0)
    v_val = v_val - v_val.mean(axis=0)
    e_norm = np.sqrt(np.sum(e_val ** 2, axis=0))
    v_norm = np.sqrt(np.sum(v_val ** 2, axis=0))
    if np.any(e_norm == 0) or np.any(v_norm == 0):
        raise ValueError("a residual or input column is constant; correlations are undefined.")
    middle = n - 1
    auto = {}
    for i, name in enumerate(e.columns):
        full = signal.correlate(e_val[:, i], e_val[:, i], mode="full", method="fft")
        auto[name] = full[middle:middle + max_lag + 1] / e_norm[i] ** 2
    cross = {}
    lags = np.arange(-max_lag, max_lag + 1)
    for i, ename in enumerate(e.columns):
        for j, uname in enumerate(v.columns):
            # correlate(a, b)[middle + tau] = sum_k a[k + tau] b[k] = sum_k e[k] u[k - tau]
            full = signal.correlate(e_val[:, i], v_val[:, j], mode="full", method="fft")
            cross[(ename, uname)] = full[middle + lags] / (e_norm[i] * v_norm[j])
    auto_df = pd.DataFrame(auto, index=pd.Index(np.arange(max_lag + 1), name="lag"))
    cross_df = pd.DataFrame(cross, index=pd.Index(lags, name="lag"))
    cross_df.columns = pd.MultiIndex.from_tuples(cross_df.columns, names=["residual", "input"])
    return ResidualCorrelations(auto_df, cross_df, 1.96 / np.sqrt(n), n)
