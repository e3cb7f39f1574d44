"""The theta line in the loop's one signal ``u``: what closed-loop data can identify.

In the orientation loop both wheels are driven by one signal, ``u1 = w1 u`` and
``u2 = w2 u`` (eq. 6), so the two input columns of eq. (4) are proportional and
``b1``, ``b2`` cannot be told apart (:func:`paperlib.identify.fit_ls` refuses the
rank-deficient regressors); what the loop's data carry is the channel gain
``g = b1 w1 + b2 w2``. With the integrator of eq. (5) kept (``a1 + a2 = 1``,
``a1 = 1 + p``, ``a2 = -p``) the theta line reads, in its velocity form::

    dtheta_k = p dtheta_{k-1} + g u_{k-d}        dtheta_k = theta_k - theta_{k-1}

:func:`channel_row` is that one equation, elementwise; :func:`fit_channel` is its
least-squares fit on a record (``p`` free or held), and
:class:`paperlib.orientation.AdaptiveGain` its recursive fit inside the loop.
:func:`applied_signal` is the ``u`` the robot really received: the transmitter
sends whole command units.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import paper

__all__ = ["applied_signal", "channel_row", "fit_channel"]


def applied_signal(u: ArrayLike, weights: tuple[float, float], inputs: tuple[float, float],
                   command_limits: tuple[float, float] = (paper.COMMAND_MIN,
                                                          paper.COMMAND_MAX)) -> np.ndarray:
    """The loop signal the robot received: whole commands, mapped back into ``u`` units.

    The transmitter rounds ``u1 = w1 u`` and ``u2 = w2 u`` to whole command units
    (half to even) within the command range; on the theta line they act as
    ``b1 q1 + b2 q2``, which is ``g u_applied`` with ``g = b1 w1 + b2 w2``.

    Parameters
    ----------
    u : array_like
        The loop signal computed by the controller [u].
    weights : tuple of float
        ``(w1, w2)`` [command units per u].
    inputs : tuple of float
        ``(b1, b2)`` of the theta line [rad per command unit].
    command_limits : tuple of float
        Command range [command units].

    Returns
    -------
    numpy.ndarray
        ``u_applied = (b1 q1 + b2 q2) / g`` [u], the shape of ``u``; 0 where both
        commands round to 0.
    """
    (w1, w2), (b1, b2) = weights, inputs
    lo, hi = command_limits
    u = np.asarray(u, dtype=float)
    q1 = np.clip(np.rint(w1 * u), lo, hi)
    q2 = np.clip(np.rint(w2 * u), lo, hi)
    return (b1 * q1 + b2 * q2) / (b1 * w1 + b2 * w2)


def channel_row(theta: ArrayLike, theta_1: ArrayLike, theta_2: ArrayLike,
                u_d: ArrayLike, pole: ArrayLike | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """The regression of the theta line in ``u`` at one sample (or many, elementwise).

    Parameters
    ----------
    theta, theta_1, theta_2 : array_like
        ``theta_k``, ``theta_{k-1}``, ``theta_{k-2}`` as measured [rad].
    u_d : array_like
        ``u_{k-d}`` [u], the input that first acts on ``theta_k``.
    pole : array_like, optional
        The velocity pole ``p`` when it is held (then ``g`` alone is estimated);
        None: ``p`` is estimated too.

    Returns
    -------
    regressors : numpy.ndarray
        ``(..., 1)``: ``u_{k-d}`` when ``p`` is held; ``(..., 2)``:
        ``dtheta_{k-1}, u_{k-d}`` when it is not.
    target : numpy.ndarray
        ``dtheta_k - p dtheta_{k-1}`` (``p`` held) or ``dtheta_k`` [rad].
    """
    theta, theta_1, theta_2, u_d = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (theta, theta_1, theta_2, u_d)))
    velocity, previous = theta - theta_1, theta_1 - theta_2
    if pole is None:
        return np.stack([previous, u_d], axis=-1), velocity
    return u_d[..., None], velocity - np.asarray(pole, dtype=float) * previous


def fit_channel(theta: ArrayLike, u: ArrayLike, delay: int = paper.DELAY,
                pole: float | None = None) -> dict[str, float]:
    """Least squares of the theta line in ``u`` on one record (``p`` free or held).

    Parameters
    ----------
    theta : array_like
        Measured heading per sample [rad], shape ``(n,)``.
    u : array_like
        Loop signal per sample [u] (e.g. :func:`applied_signal`), shape ``(n,)``.
    delay : int
        ``d`` [samples]: ``u_{k-d}`` first moves ``theta_k``.
    pole : float, optional
        Hold the velocity pole ``p`` at this value; default: estimate it.

    Returns
    -------
    dict
        ``pole`` [-] (the held value when given), ``gain`` [rad per u], their
        standard errors ``pole_se`` (NaN when held) and ``gain_se``, and ``rows``,
        the samples used.

    Raises
    ------
    ValueError
        Lengths differ, values not finite, a delay that leaves fewer samples than
        regressors, or an input that never moves (rank-deficient regressors).
    """
    theta = np.asarray(theta, dtype=float)
    u = np.asarray(u, dtype=float)
    if theta.ndim != 1 or theta.shape != u.shape:
        raise ValueError(f"theta and u must be 1-D and of one length, got shapes "
                         f"{theta.shape} and {u.shape}.")
    if not (np.isfinite(theta).all() and np.isfinite(u).all()):
        raise ValueError("theta and u must be finite (no NaN or inf); drop or fill the "
                         "missing samples first.")
    if (isinstance(delay, bool) or not np.isscalar(delay) or not np.isfinite(delay)
            or int(delay) != delay or delay < 1):
        raise ValueError(f"delay must be a whole number of samples >= 1, got {delay!r}.")
    if pole is not None and not (np.isscalar(pole) and np.isfinite(pole)):
        raise ValueError(f"pole must be a finite number (or None to estimate it), got "
                         f"{pole!r}.")
    d = int(delay)
    k = np.arange(max(d, 2), theta.size)
    n_par = 1 if pole is not None else 2
    if k.size <= n_par:
        raise ValueError(f"{theta.size} samples leave {k.size} rows for delay {d}; give a "
                         f"record longer than {max(d, 2) + n_par} samples.")
    phi, target = channel_row(theta[k], theta[k - 1], theta[k - 2], u[k - d], pole)
    if np.linalg.matrix_rank(phi) < n_par:
        raise ValueError("the regressors are rank-deficient: the input never moves (or "
                         "moves with the heading's velocity); excite the loop, e.g. with "
                         "set-point steps.")
    coef, *_ = np.linalg.lstsq(phi, target, rcond=None)
    resid = target - phi @ coef
    sigma2 = resid @ resid / (k.size - n_par)
    se = np.sqrt(sigma2 * np.diag(np.linalg.inv(phi.T @ phi)))
    if pole is None:
        return {"pole": float(coef[0]), "gain": float(coef[1]), "pole_se": float(se[0]),
                "gain_se": float(se[1]), "rows": int(k.size)}
    return {"pole": float(pole), "gain": float(coef[0]), "pole_se": float("nan"),
            "gain_se": float(se[0]), "rows": int(k.size)}
