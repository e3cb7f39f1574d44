"""Instrumental variables for the eq. (4) lines, instruments from an auxiliary model.

Least squares on ``y_k = phi_k^T beta + v_k`` is biased when ``v`` is
correlated with the regressors, which is the case when the camera's noise
sits on ``y_{k-1}``, ``y_{k-2}`` and ``v = A(q) n`` (notebook 03). An
instrument ``z_k`` correlated with ``phi_k`` but not with ``v_k`` gives the
consistent estimate ``beta = (Z^T Phi)^-1 Z^T y``.

The variant here is the basic IV with *auxiliary-model* instruments
(Wong and Polak, 1967; Young, 1970; Söderström and Stoica, *System
Identification*, 1989, section 8.2): fit least squares, simulate that model
without noise from the inputs alone (for the x and y lines, on the measured
heading inside ``cos``/``sin``, which is noisy but not correlated with the
position noise), and use the simulated outputs in place of the measured
ones: ``z_k = [yhat_{k-1}, yhat_{k-2}, u1_{k-d} f_k, u2_{k-d} f_k]``. With
``passes > 1`` the instruments are rebuilt from the previous IV estimate.
There is no prefilter (no refined IV): the estimate is consistent, not
efficient.
"""

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..model import COEFFICIENT_NAMES, OUTPUTS, RobotModel
from .common import NA, check_count, prepare_fit
from .least_squares import fit_ls
from .pem import lagged_simulation, simulate_line
from .regressors import from_velocity, line_regressors, velocity_map, velocity_regressors

__all__ = ["IV_COND_LIMIT", "fit_iv", "iv_instruments"]

#: Largest condition number accepted for the scaled instrument cross-product matrix.
IV_COND_LIMIT = 1e8


def iv_instruments(phi: np.ndarray, target: np.ndarray, beta: ArrayLike) -> np.ndarray:
    """Instruments of one line from a noise-free simulation of the model ``beta``.

    Parameters
    ----------
    phi : numpy.ndarray, shape (n, 4)
        The regressors of the line (:func:`paperlib.identify.line_regressors`).
    target : numpy.ndarray, shape (n,)
        The measured output on the same rows [px or rad] (not used: the
        instruments depend on the inputs and the first outputs only).
    beta : array_like
        ``a1, a2, b1, b2`` of the auxiliary model (dimensionless).

    Returns
    -------
    numpy.ndarray, shape (n, 4)
        ``yhat[k-1], yhat[k-2]`` (the simulation of
        :func:`paperlib.identify.pem.simulate_line`, started from the measured
        first outputs) and the input columns of ``phi`` unchanged.
    """
    z = phi.copy()
    z[:, :NA] = lagged_simulation(simulate_line(phi, beta), phi[0, :NA])
    return z


def _solve_iv(z, phi, target):
    """``beta = (Z^T Phi)^-1 Z^T y`` in the velocity basis of least squares, with scaling."""
    basis, velocity = velocity_regressors(phi, target)
    zb = velocity_regressors(z)
    s_phi = 1.0 / np.linalg.norm(basis, axis=0)
    s_z = 1.0 / np.linalg.norm(zb, axis=0)
    m = (zb * s_z).T @ (basis * s_phi)
    cond = np.linalg.cond(m)
    if not np.isfinite(cond) or cond > IV_COND_LIMIT:
        raise ValueError(f"the instrument matrix Z^T Phi is singular (condition number "
                         f"{cond:.3g}): the instruments are not correlated with the regressors; "
                         "excite both inputs independently (e.g. two PRBS with different seeds).")
    gamma = s_phi * np.linalg.solve(m, (zb * s_z).T @ velocity)
    beta = from_velocity(gamma, offset_first=False)
    return beta, m, s_phi, s_z, zb, cond


def fit_iv(data: pd.DataFrame, delay: int = paper.DELAY, passes: int = 1) -> RobotModel:
    """Instrumental-variable estimate of the eq. (4) model (auxiliary-model instruments).

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``, uniformly sampled.
    delay : int
        Input delay ``d`` [samples] (the paper: 8).
    passes : int
        IV solves, >= 1: the first uses instruments simulated from the least
        squares model, each further one from the previous IV estimate.

    Returns
    -------
    RobotModel
        ``method="iv"``. ``.stderr``: from the asymptotic covariance
        ``s^2 (Z^T Phi)^-1 Z^T Z (Phi^T Z)^-1``; ``.residuals``: the equation
        errors ``y - Phi beta``; ``.info``: ``variant``, ``passes``, rows used,
        the condition number of ``Z^T Phi`` and the residual standard
        deviation per line.

    Raises
    ------
    ValueError
        Bad data, a delay not smaller than the data, too few samples, or
        inputs that do not excite the model.
    """
    passes = check_count(passes, "passes", 1)
    clean, delay, dt = prepare_fit(data, delay, NA + 2)
    ls = fit_ls(clean, delay=delay)
    coefficients, stderr = {}, {}
    residuals = pd.DataFrame(np.nan, index=data.index, columns=list(OUTPUTS))
    info = {"variant": "basic IV, instruments simulated from an auxiliary model "
                       "(least squares first), no prefilter",
            "passes": passes, "condition": {}, "sigma": {}}
    for line in OUTPUTS:
        phi, target, rows = line_regressors(clean, line, delay, validated=True)
        beta = ls.coefficients[line].to_numpy()
        for _ in range(passes):
            z = iv_instruments(phi, target, beta)
            beta, m, s_phi, s_z, zb, cond = _solve_iv(z, phi, target)
        eps = target - phi @ beta
        dof = len(eps) - len(beta)
        sigma2 = float(eps @ eps) / dof
        # covariance in the scaled velocity basis, then back to (a1, a2, b1, b2)
        m_inv = np.linalg.inv(m)
        zz = (zb * s_z).T @ (zb * s_z)
        cov_g = sigma2 * (s_phi[:, None] * (m_inv @ zz @ m_inv.T) * s_phi[None, :])
        to_beta = velocity_map(len(beta))
        cov = to_beta @ cov_g @ to_beta.T
        coefficients[line] = beta
        stderr[line] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        values = np.full(len(clean), np.nan)
        values[rows] = eps
        residuals[line] = values
        info["condition"][line] = float(cond)
        info["sigma"][line] = float(np.sqrt(sigma2))
    info["n_used"] = len(rows)
    index = list(COEFFICIENT_NAMES)
    return RobotModel(pd.DataFrame(coefficients, index=index), delay, dt,
                      stderr=pd.DataFrame(stderr, index=index), residuals=residuals,
                      method="iv", info=info)
