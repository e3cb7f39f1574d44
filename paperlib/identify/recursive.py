"""Recursive least squares (RLS) and recursive extended least squares (RELS) of eq. (4).

The three lines of eq. (4) share one regressor structure (each line's own two
output lags, both inputs delayed by ``d`` and multiplied by the line's factor),
so the recursion runs on all of them at once: estimates of shape ``(L, p)``
and covariances of shape ``(L, p, p)``, ``L = 3`` lines times the number of
records. The regressors come from the one builder,
:func:`paperlib.identify.regressors.line_regressors`, and the recursion runs
in its velocity basis (:func:`~paperlib.identify.regressors.velocity_regressors`),
where the column-scaled regressors are well conditioned; estimates, the
trajectory and the covariance are mapped back to ``a1, a2, b1, b2``. RLS is
equivariant under such a change of basis: with the prior mapped alike, the
estimates are those of the textbook recursion on the original regressors
(up to rounding).

The recursion is written by hand: no well-kept library runs RLS batched over
several lines with exponential forgetting and a wind-up remedy (``padasip``'s
``FilterRLS`` has the forgetting, for one line at a time in a Python loop, and no
wind-up remedy).

Wind-up remedy: *constant-trace* RLS (Åström and Wittenmark, *Adaptive
Control*, 2nd ed., Addison-Wesley 1995, on estimator wind-up in its chapter on
practical issues of implementation):
with forgetting ``lambda < 1`` and regressors that stop exciting, ``P`` grows
like ``lambda^-k`` in the unexcited directions; after each update the
covariance is scaled down, ``P <- P * trace_limit / trace(P)``, whenever its
trace exceeds ``trace_limit``. (Their constant-trace algorithm rescales ``P`` to a
constant trace at every step; this form only bounds it, so a well-excited
estimator runs as plain RLS.)
"""

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..model import COEFFICIENT_NAMES, OUTPUTS, RobotModel
from .common import NA, check_count, prepare_fit
from .regressors import line_regressors, to_velocity, velocity_map, velocity_regressors

#: Default prior weight: ``P0 = PRIOR_SCALE * diag(1 / mean(psi_j^2))`` (velocity basis).
#: The prior biases the final estimate (at forgetting 1) away from least squares by about
#: ``1 / (PRIOR_SCALE N)``; rounding in the first updates grows with ``PRIOR_SCALE``. On the
#: 3,600-sample PRBS record max |RLS - fit_ls| is 8e-8, 8e-10, 1.5e-10, 1.2e-8, 1.4e-6 for
#: 1e4, 1e6, 1e8, 1e10, 1e12: 1e8 is the minimum.
PRIOR_SCALE = 1e8
#: Default ``trace_limit`` of the constant-trace remedy, in units of ``(1 - lambda) trace(D)``,
#: ``D = diag(1 / mean(psi_j^2))`` (the steady-state ``P`` of whitened, uncorrelated regressors
#: is about ``(1 - lambda) D``).
TRACE_FACTOR = 10.0
WINDUP_REMEDIES = (None, "constant_trace")

__all__ = ["PRIOR_SCALE", "TRACE_FACTOR", "WINDUP_REMEDIES", "RecursiveFit",
           "check_forgetting", "fit_rels", "fit_rls", "rls_recursion"]


@dataclass(frozen=True, eq=False)
class RecursiveFit:
    """The result of :func:`fit_rls` or :func:`fit_rels` on one record.

    Parameters
    ----------
    coefficients : pandas.DataFrame
        Final estimate, index ``a1, a2, b1, b2``, columns ``x, y, theta``
        (as :attr:`paperlib.model.RobotModel.coefficients`; dimensionless, ``b`` in
        [px/command unit] for x, y and [rad/command unit] for theta).
    trajectory : pandas.DataFrame
        Estimate after each sample: index the time ``t`` [s] of the rows used,
        columns MultiIndex ``(line, coefficient)`` (``c1..cq`` too for RELS).
    stderr : pandas.DataFrame
        ``sqrt(sigma^2 diag(P_N))``: the final covariance ``P_N`` (original basis)
        scaled by the residual variance ``sigma^2 = sum(eps_k^2) / (n - p)`` of the
        a-posteriori residuals ``eps_k = y_k - phi_k^T theta_k``; same layout as
        ``coefficients``.
    errors : pandas.DataFrame
        One-step prediction errors ``y_k - phi_k^T theta_{k-1}`` [px, px, rad], index as
        ``trajectory``, columns ``x, y, theta``.
    delay, dt : int, float
        Delay ``d`` [samples] and sampling time [s].
    method : str
        ``"rls"`` or ``"rels"``.
    noise : pandas.DataFrame, optional
        RELS: final ``c1..cq`` per line.
    covariance : numpy.ndarray
        Final ``P_N`` (unscaled), shape ``(3, p, p)``, original basis, lines ``x, y, theta``.
    trace : pandas.DataFrame
        ``trace(P_k)`` of the recursion (velocity basis, where the remedy acts), per line;
        recorded when wind-up can happen (``forgetting < 1``) or a remedy is on, else ``None``.
    info : dict
        Forgetting factor, prior, remedy and its limit, rows used.
    """

    coefficients: pd.DataFrame
    trajectory: pd.DataFrame
    stderr: pd.DataFrame
    errors: pd.DataFrame
    delay: int
    dt: float
    method: str
    noise: pd.DataFrame | None = None
    covariance: np.ndarray | None = None
    trace: pd.DataFrame | None = None
    info: dict = field(default_factory=dict)

    def to_model(self) -> RobotModel:
        """The final estimate as a :class:`~paperlib.model.RobotModel`.

        Returns
        -------
        RobotModel
            ``method`` ``"rls"`` or ``"rels"``, with ``stderr`` and ``noise``.
        """
        return RobotModel(coefficients=self.coefficients, delay=self.delay, dt=self.dt,
                          stderr=self.stderr, noise=self.noise, method=self.method,
                          info=dict(self.info))


def rls_recursion(psi: np.ndarray, target: np.ndarray, theta0: np.ndarray, p0: np.ndarray,
                  forgetting: float = 1.0, trace_limit: ArrayLike | None = None,
                  noise_order: int = 0, track_trace: bool = True) -> dict[str, np.ndarray]:
    """The batched RLS recursion over ``L`` independent lines (the kernel of the estimators).

    For each sample ``k`` and every line at once::

        e_k = y_k - phi_k^T theta_{k-1}                (one-step prediction error)
        K_k = P_{k-1} phi_k / (lambda + phi_k^T P_{k-1} phi_k)
        theta_k = theta_{k-1} + K_k e_k
        P_k = (P_{k-1} - K_k phi_k^T P_{k-1}) / lambda
        P_k <- P_k * min(1, trace_limit / trace(P_k))  (constant trace, if a limit is given)

    With ``noise_order = q > 0`` (recursive extended least squares) the last ``q``
    columns of ``psi`` are overwritten with the lagged a-posteriori residuals
    ``eps_{k-1} .. eps_{k-q}`` (zero before the first row),
    ``eps_k = y_k - phi_k^T theta_k = e_k lambda / (lambda + phi_k^T P_{k-1} phi_k)``.

    Parameters
    ----------
    psi : numpy.ndarray, shape (N, L, p)
        Regressors (any units), per sample and line; modified in place when ``q > 0``.
    target : numpy.ndarray, shape (N, L)
        ``y_k`` per sample and line.
    theta0 : numpy.ndarray, shape (L, p)
        Initial estimate.
    p0 : numpy.ndarray, shape (L, p, p)
        Initial covariance, symmetric positive definite.
    forgetting : float
        ``lambda`` in ``(0, 1]`` (dimensionless; memory about ``1 / (1 - lambda)`` samples).
    trace_limit : array_like, shape (L,), optional
        Upper bound of ``trace(P_k)`` (constant-trace remedy); ``None``: no remedy.
    noise_order : int
        ``q``: lagged residual columns at the end of ``psi``.
    track_trace : bool
        Record ``trace(P_k)`` (always done when ``trace_limit`` is given).

    Returns
    -------
    dict
        ``theta`` (L, p) and ``covariance`` (L, p, p) final; ``trajectory`` (N, L, p);
        ``errors`` and ``residuals`` (N, L): prediction errors ``e_k`` and a-posteriori
        residuals ``eps_k``; ``trace`` (N, L): ``trace(P_k)`` (``None`` when not tracked).
    """
    n, lines, p = psi.shape
    lam = float(forgetting)
    limit = None if trace_limit is None else np.broadcast_to(
        np.asarray(trace_limit, dtype=float), (lines,))
    q = int(noise_order)
    # w = [P | theta], (L, p, p + 1): one matrix product gives phi^T P and phi^T theta, and
    # one rank-one update gives P_k and theta_k: W_k = W - g (phi^T W - [0, y]), g = P phi / den
    w = np.empty((lines, p, p + 1))
    cov0 = np.array(p0, dtype=float).reshape(lines, p, p)
    w[:, :, :p] = 0.5 * (cov0 + cov0.transpose(0, 2, 1))
    w[:, :, p] = np.asarray(theta0, dtype=float).reshape(lines, p)
    cov, theta = w[:, :, :p], w[:, :, p]
    diag = w.reshape(lines, p * (p + 1))[:, ::p + 2]          # view of diag(P)
    trajectory = np.empty((n, lines, p))
    errors = np.empty((n, lines))                             # -e_k during the loop
    denoms = np.empty((n, lines, 1, 1))
    traces = np.empty((n, lines))
    if q:
        psi[:, :, p - q:] = 0.0
    row = np.empty((lines, 1, p + 1))
    outer = np.empty((lines, p, p + 1))
    gain = np.empty((lines, p, 1))
    # fixed views of the buffers, made once: the loop allocates no new buffer
    row_p, row_y, row_col = row[:, 0, :p], row[:, 0, p], row[:, :, :p].transpose(0, 2, 1)
    phi_rows = psi[:, :, None, :]
    matmul, vecdot, divide, subtract, multiply = (np.matmul, np.vecdot, np.divide,
                                                  np.subtract, np.multiply)
    track = bool(track_trace) or limit is not None
    for k in range(n):
        phi, y, den, minus_e = psi[k], target[k], denoms[k], errors[k]
        matmul(phi_rows[k], w, out=row)                       # [phi^T P, phi^T theta]
        vecdot(row_p, phi, out=den[:, 0, 0])                  # phi^T P phi
        den += lam
        divide(row_col, den, out=gain)                        # K_k = P phi / den
        subtract(row_y, y, out=minus_e)                       # -e_k
        row_y -= y
        multiply(gain, row, out=outer)
        w -= outer
        if lam != 1.0:
            cov /= lam
        if k % 32 == 31:                                      # keep P symmetric to rounding
            cov[...] = 0.5 * (cov + cov.transpose(0, 2, 1))
        trajectory[k] = theta
        if track:
            tr = diag.sum(axis=1, out=traces[k])
            if limit is not None and (tr > limit).any():
                scale = np.minimum(1.0, limit / tr)
                cov *= scale[:, None, None]
                traces[k] = tr * scale
        if q and k + 1 < n:                                   # lagged a-posteriori residuals
            nxt = psi[k + 1]
            nxt[:, p - q + 1:] = phi[:, p - q:p - 1]
            nxt[:, p - q] = minus_e * (-lam / den[:, 0, 0])
    errors = -errors
    residuals = errors * (lam / denoms[:, :, 0, 0])           # eps_k = e_k lam / den_k
    return {"theta": theta.copy(), "covariance": cov.copy(), "trajectory": trajectory,
            "errors": errors, "residuals": residuals, "trace": traces if track else None}


def fit_rls(data: pd.DataFrame | Sequence[pd.DataFrame], delay: int = paper.DELAY,
            forgetting: float = 1.0, initial_covariance: float | ArrayLike | None = None,
            initial_estimate: pd.DataFrame | ArrayLike | None = None,
            windup: str | None = None,
            trace_limit: float | None = None) -> RecursiveFit | list[RecursiveFit]:
    """Recursive least squares with exponential forgetting of the eq. (4) model, three lines.

    Parameters
    ----------
    data : pandas.DataFrame or sequence of DataFrames
        The data schema ``t, u1, u2, x, y, theta`` (checked as by :func:`fit_ls`).
        A sequence of records of equal length runs batched (``3 x`` records lines
        in one recursion) and gives a list of results.
    delay : int
        Input delay ``d`` [samples] (the paper: 8).
    forgetting : float
        Forgetting factor ``lambda`` in ``(0, 1]``; 1: no forgetting (then the
        final estimate is the least-squares one, up to the weight of the prior).
    initial_covariance : float or array_like, optional
        ``P0`` in the basis ``a1, a2, b1, b2``: a positive number (``P0 = value * I``),
        a ``(4, 4)`` or ``(3, 4, 4)`` symmetric positive definite array (per line
        ``x, y, theta``). Default: scaled to the data, ``PRIOR_SCALE *
        diag(1 / mean(psi_j^2))`` on the velocity-basis regressors ``psi`` of each line
        (a prior of weight ``1 / PRIOR_SCALE`` samples).
    initial_estimate : pandas.DataFrame or array_like, optional
        ``theta0``: a table like ``coefficients`` or an array ``(4,)`` / ``(3, 4)``;
        default zero.
    windup : {None, "constant_trace"}
        Wind-up remedy (module docstring; Åström and Wittenmark 1995, constant trace).
    trace_limit : float, optional
        ``trace(P)`` bound of the remedy (velocity basis); default ``TRACE_FACTOR *
        (1 - lambda) * trace(D)`` (``trace(P0)`` when ``lambda = 1``), capped at
        ``trace(P0)``.

    Returns
    -------
    RecursiveFit
        ``method="rls"`` (a list of them for a sequence of records).

    Raises
    ------
    ValueError
        Bad data (as :func:`fit_ls`), a bad delay, a forgetting factor outside
        ``(0, 1]``, a non-positive-definite or wrongly shaped ``initial_covariance``,
        an unknown ``windup``, records of unequal length.
    """
    return _fit(data, delay, forgetting, initial_covariance, initial_estimate, windup,
                trace_limit, 0, "rls")


def fit_rels(data: pd.DataFrame | Sequence[pd.DataFrame], delay: int = paper.DELAY,
             forgetting: float = 1.0, initial_covariance: float | ArrayLike | None = None,
             initial_estimate: pd.DataFrame | ArrayLike | None = None,
             windup: str | None = None, trace_limit: float | None = None,
             noise_order: int = 2) -> RecursiveFit | list[RecursiveFit]:
    """Recursive extended least squares of the eq. (4) model: MA noise as in :func:`fit_els`.

    The equation error of each line is ``e[k] + c1 e[k-1] + ... + cq e[k-q]``; the
    regressors are those of :func:`fit_rls` plus the lagged a-posteriori residuals
    ``eps[k-1] .. eps[k-q]`` of the recursion itself (zero before the first row;
    Ljung and Söderström, *Theory and Practice of Recursive Identification*, 1983).
    Unlike :func:`fit_els` it is one pass, not iterated, so the two agree only
    asymptotically.

    Parameters
    ----------
    data, delay, forgetting, windup, trace_limit
        As :func:`fit_rls`.
    initial_covariance : float or array_like, optional
        As :func:`fit_rls`, ``(4 + q)``-square when an array; the default scales the
        noise columns by ``1 / mean((y[k] - y[k-1])^2)``.
    initial_estimate : pandas.DataFrame or array_like, optional
        ``a1, a2, b1, b2`` (the noise coefficients start at zero); default zero.
    noise_order : int
        ``q`` >= 1.

    Returns
    -------
    RecursiveFit
        ``method="rels"``, ``noise``: index ``c1..cq``, columns ``x, y, theta``.

    Raises
    ------
    ValueError
        As :func:`fit_rls`, or ``noise_order < 1``.
    """
    noise_order = check_count(noise_order, "noise_order", 1)
    return _fit(data, delay, forgetting, initial_covariance, initial_estimate, windup,
                trace_limit, noise_order, "rels")


def check_forgetting(forgetting: float) -> float:
    """A forgetting factor as a float, or a clear ValueError.

    Parameters
    ----------
    forgetting : float
        ``lambda`` in ``(0, 1]`` [-].

    Returns
    -------
    float
        ``lambda``.
    """
    if isinstance(forgetting, bool) or not np.isscalar(forgetting):
        raise ValueError(f"forgetting must be a number in (0, 1], got {forgetting!r}.")
    lam = float(forgetting)
    if not (np.isfinite(lam) and 0.0 < lam <= 1.0):
        raise ValueError(f"forgetting must be in (0, 1] (1: no forgetting), got {forgetting!r}.")
    return lam


def _prior_covariance(value, p: int) -> np.ndarray | None:
    """``P0`` per line in the original basis, shape (3, p, p); ``None`` for the default."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        if not (np.isfinite(arr) and arr > 0):
            raise ValueError(f"initial_covariance must be a positive number or a positive "
                             f"definite array, got {value!r}.")
        return np.broadcast_to(float(arr) * np.eye(p), (len(OUTPUTS), p, p)).copy()
    if arr.shape not in ((p, p), (len(OUTPUTS), p, p)):
        raise ValueError(f"initial_covariance must be a number or an array of shape ({p}, {p}) "
                         f"or ({len(OUTPUTS)}, {p}, {p}), got shape {arr.shape}.")
    arr = np.broadcast_to(arr, (len(OUTPUTS), p, p)).copy()
    if (not np.isfinite(arr).all() or not np.allclose(arr, arr.transpose(0, 2, 1))
            or np.linalg.eigvalsh(arr).min() <= 0):
        raise ValueError("initial_covariance must be symmetric positive definite.")
    return arr


def _prior_estimate(value, p: int) -> np.ndarray:
    """``theta0`` of the process part per line, shape (3, 4), original basis."""
    n4 = len(COEFFICIENT_NAMES)
    if value is None:
        return np.zeros((len(OUTPUTS), n4))
    if isinstance(value, pd.DataFrame):
        try:
            value = value.loc[list(COEFFICIENT_NAMES), list(OUTPUTS)].to_numpy(float).T
        except KeyError:
            raise ValueError("initial_estimate must have index a1, a2, b1, b2 and columns "
                             "x, y, theta.") from None
    arr = np.asarray(value, dtype=float)
    if arr.shape not in ((n4,), (len(OUTPUTS), n4)) or not np.isfinite(arr).all():
        raise ValueError(f"initial_estimate must be finite, shape ({n4},) or "
                         f"({len(OUTPUTS)}, {n4}), got shape {arr.shape}.")
    return np.broadcast_to(arr, (len(OUTPUTS), n4)).copy()


def _basis_map(p: int) -> np.ndarray:
    """``T`` with ``beta = T (gamma + e_1)`` for the process block, identity on noise terms."""
    t = np.eye(p)
    t[:NA + 2, :NA + 2] = velocity_map(NA + 2, NA)
    return t


def _fit(data, delay, forgetting, initial_covariance, initial_estimate, windup, trace_limit,
         q, method):
    lam = check_forgetting(forgetting)
    if windup not in WINDUP_REMEDIES:
        raise ValueError(f"windup must be one of {list(WINDUP_REMEDIES)}, got {windup!r}.")
    if trace_limit is not None and not (np.isscalar(trace_limit) and np.isfinite(trace_limit)
                                        and float(trace_limit) > 0):
        raise ValueError(f"trace_limit must be a positive number, got {trace_limit!r}.")
    if trace_limit is not None and windup is None:
        raise ValueError("trace_limit needs windup='constant_trace'.")
    batched = not isinstance(data, pd.DataFrame)
    records = list(data) if batched else [data]
    if not records:
        raise ValueError("data must be a DataFrame or a non-empty sequence of DataFrames.")
    p = NA + 2 + q
    prepared, blocks = [], []
    for record in records:
        if not isinstance(record, pd.DataFrame):
            raise ValueError(f"data must be a DataFrame (or a sequence of them), got "
                             f"{type(record).__name__}.")
        clean, d, dt = prepare_fit(record, delay, p)
        psi = np.zeros((len(clean) - max(NA, d), len(OUTPUTS), p))
        target = np.empty(psi.shape[:2])
        for j, line in enumerate(OUTPUTS):
            phi, y, rows = line_regressors(clean, line, d, validated=True)
            basis, dy = velocity_regressors(phi, y, na=NA)
            psi[:, j, :NA + 2] = basis
            target[:, j] = dy
        prepared.append((clean, d, dt, rows))
        blocks.append((psi, target))
    if len({len(b[1]) for b in blocks}) > 1:
        raise ValueError("records run batched must have the same length (and delay); got "
                         f"{sorted({len(r) for r in records})} samples.")
    t_map = _basis_map(p)
    t_inv = np.linalg.inv(t_map)
    gamma0, cov0, limits = [], [], []
    theta0 = _prior_estimate(initial_estimate, p)
    for psi, target in blocks:
        mean_sq = np.mean(psi[:, :, :NA + 2] ** 2, axis=0)               # (3, 4)
        noise_sq = np.mean(target ** 2, axis=0)[:, None] * np.ones((1, q))
        dscale = 1.0 / np.maximum(np.concatenate([mean_sq, noise_sq], axis=1), 1e-300)
        given = _prior_covariance(initial_covariance, p)
        if given is None:
            cov = PRIOR_SCALE * dscale[:, :, None] * np.eye(p)
        else:
            cov = t_inv @ given @ t_inv.T                            # into the velocity basis
        g0 = np.zeros((len(OUTPUTS), p))
        g0[:, :NA + 2] = np.array([to_velocity(b, NA) for b in theta0])
        tr0 = np.trace(cov, axis1=1, axis2=2)
        if windup is None:
            limit = None
        elif trace_limit is not None:
            limit = np.full(len(OUTPUTS), float(trace_limit))
        else:
            limit = tr0 if lam == 1.0 else np.minimum(
                tr0, TRACE_FACTOR * (1.0 - lam) * dscale.sum(axis=1))
        gamma0.append(g0)
        cov0.append(cov)
        limits.append(limit)
    psi = np.concatenate([b[0] for b in blocks], axis=1)
    target = np.concatenate([b[1] for b in blocks], axis=1)
    out = rls_recursion(psi, target, np.concatenate(gamma0), np.concatenate(cov0), lam,
                        None if windup is None else np.concatenate(limits), q,
                        track_trace=lam < 1.0 or windup is not None)
    results = []
    for r, (clean, d, dt, rows) in enumerate(prepared):
        sl = slice(3 * r, 3 * r + 3)
        results.append(_result(out, sl, clean, d, dt, rows, t_map, p, q, lam, method,
                               dict(windup=windup, trace_limit=limits[r],
                                    default_prior=initial_covariance is None)))
    return results if batched else results[0]


def _to_original(gamma: np.ndarray, t_map: np.ndarray) -> np.ndarray:
    """``beta = T (gamma + e_1)`` on the last axis (process block shifted by the 1)."""
    g = np.array(gamma, dtype=float)
    g[..., 0] += 1.0
    return g @ t_map.T


def _result(out, sl, clean, d, dt, rows, t_map, p, q, lam, method, extra):
    names = list(COEFFICIENT_NAMES) + [f"c{j + 1}" for j in range(q)]
    index = pd.Index(clean["t"].to_numpy()[rows], name="t")
    beta = _to_original(out["theta"][sl], t_map)                       # (3, p)
    traj = _to_original(out["trajectory"][:, sl], t_map)               # (n, 3, p)
    cov = t_map @ out["covariance"][sl] @ t_map.T
    eps = out["residuals"][:, sl]
    sigma2 = (eps ** 2).sum(axis=0) / (len(rows) - p)
    se = np.sqrt(np.clip(sigma2[:, None] * np.diagonal(cov, axis1=1, axis2=2), 0.0, None))
    columns = pd.MultiIndex.from_product([list(OUTPUTS), names], names=["line", "coefficient"])
    n4 = len(COEFFICIENT_NAMES)
    info = {"forgetting": lam, "n_used": len(rows), "rows": (int(rows[0]), int(rows[-1])),
            "sigma": dict(zip(OUTPUTS, np.sqrt(sigma2), strict=True)),
            "prior_scale": PRIOR_SCALE if extra.pop("default_prior") else None, **extra}
    return RecursiveFit(
        coefficients=pd.DataFrame(beta[:, :n4].T, index=list(COEFFICIENT_NAMES),
                                  columns=list(OUTPUTS)),
        trajectory=pd.DataFrame(traj.reshape(len(rows), -1), index=index, columns=columns),
        stderr=pd.DataFrame(se[:, :n4].T, index=list(COEFFICIENT_NAMES), columns=list(OUTPUTS)),
        errors=pd.DataFrame(out["errors"][:, sl], index=index, columns=list(OUTPUTS)),
        delay=d, dt=dt, method=method,
        noise=(pd.DataFrame(beta[:, n4:].T, index=names[n4:], columns=list(OUTPUTS))
               if q else None),
        covariance=cov,
        trace=(None if out["trace"] is None
               else pd.DataFrame(out["trace"][:, sl], index=index, columns=list(OUTPUTS))),
        info=info)
