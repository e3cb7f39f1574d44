"""The adaptive predictor's estimator: the channel gain, re-estimated in the loop.

Beyond the paper, which identifies eq. (5) once, offline: :class:`AdaptiveGain` re-estimates,
every sample and for ``N`` loops at once, the one number of the theta line that
a loop driven by one signal ``u`` can identify without bias: the channel gain
``g`` of ``dtheta_k = p dtheta_{k-1} + g u_{k-d}`` (:func:`paperlib.identify.channel_row`),
with the velocity pole ``p`` and the integrator of the controller's model held.
Why ``p`` is held: its regressor ``dtheta_{k-1}`` carries the camera noise that
is also in the target, which biases ``p`` (as it biases least squares offline,
section 3), and in closed loop the feedback makes ``u_{k-d}`` follow the
heading, so the bias leaks into ``g``; ``u_{k-d}`` itself is set ``d`` samples
before the noise of the target (``d >= 3``), so with ``p`` held the gain's
regression is free of that bias. Notebook 13 computes both.

The recursion is :func:`paperlib.identify.recursive.rls_recursion` (recursive
least squares with exponential forgetting), one sample per call; the input it
regresses on is what the robot received, the whole commands the transmitter
sends (:func:`paperlib.identify.applied_signal`). The wind-up remedy is the
constant trace of :mod:`paperlib.identify.recursive` (Åström and Wittenmark,
*Adaptive Control*, 1995): the variance of the estimate is held at or below
``trace_limit``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .. import paper
from ..identify.channel import applied_signal, channel_row
from ..identify.recursive import WINDUP_REMEDIES, check_forgetting, rls_recursion
from ..model import RobotModel
from ..prediction import InputHistory, channel_terms

__all__ = ["ADAPTIVE_FORGETTING", "GAIN_PRIOR_VARIANCE", "AdaptiveGain"]

#: Default forgetting factor of the loop's estimator [-]: a memory of about
#: ``1 / (1 - 0.995) = 200`` samples (5.4 s at 27 ms).
ADAPTIVE_FORGETTING = 0.995

#: Default prior variance of the gain estimate [(rad per u)^2]. One sample with
#: ``u = 0.1`` (a quarter of the command range) weighs as much as this prior.
GAIN_PRIOR_VARIANCE = 100.0


class AdaptiveGain:
    """Recursive least squares of the channel gain ``g`` of ``N`` orientation loops, online.

    Call :meth:`update` with each new measurement (before the controller acts)
    and :meth:`push` with the signal the controller then sent.

    Parameters
    ----------
    model : paperlib.model.RobotModel
        The controller's model: the start ``g0`` of the estimate, the pole ``p =
        -a2`` held and the delay ``d`` of its theta line, and the ``b1, b2`` that map
        the sent commands into ``u`` (:func:`paperlib.identify.applied_signal`).
    n_cases : int
        Number of loops.
    forgetting : float
        ``lambda`` in ``(0, 1]`` (memory about ``1 / (1 - lambda)`` samples).
    initial_variance : float
        Prior variance of the estimate ``P_0`` [(rad per u)^2].
    windup : {None, "constant_trace"} or sequence of them
        Wind-up remedy: hold ``P_k <= trace_limit``; one for all loops or one per loop.
    trace_limit : float, optional
        Bound of ``P_k`` [(rad per u)^2] with the remedy; default ``initial_variance``.
    weights : tuple of float, optional
        ``(w1, w2)``; default ``model.theta_input_weights()``.
    command_limits : tuple of float
        Command range the transmitter enforces [command units].

    Attributes
    ----------
    gain : numpy.ndarray
        ``(N,)``: the estimate now [rad per u].
    variance : numpy.ndarray
        ``(N,)``: ``P_k`` [(rad per u)^2] (the covariance of the estimate up to the
        noise variance).
    pole, initial_gain : float
        ``p`` held and ``g0`` [rad per u].
    """

    def __init__(self, model: RobotModel, n_cases: int, *,
                 forgetting: float = ADAPTIVE_FORGETTING,
                 initial_variance: float = GAIN_PRIOR_VARIANCE,
                 windup: str | None | Sequence[str | None] = None,
                 trace_limit: float | None = None,
                 weights: tuple[float, float] | None = None,
                 command_limits: tuple[float, float] = (paper.COMMAND_MIN,
                                                        paper.COMMAND_MAX)) -> None:
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        if isinstance(n_cases, bool) or int(n_cases) != n_cases or n_cases < 1:
            raise ValueError(f"n_cases must be a whole number >= 1, got {n_cases!r}.")
        self.forgetting = check_forgetting(forgetting)
        if not (np.isscalar(initial_variance) and np.isfinite(initial_variance)
                and initial_variance > 0):
            raise ValueError(f"initial_variance must be a positive number [(rad per u)^2], "
                             f"got {initial_variance!r}.")
        remedies = ([windup] * int(n_cases) if windup is None or isinstance(windup, str)
                    else list(windup))
        if len(remedies) != n_cases or any(r not in WINDUP_REMEDIES for r in remedies):
            raise ValueError(f"windup must be one of {list(WINDUP_REMEDIES)} (or one per loop, "
                             f"{n_cases}), got {windup!r}.")
        bounded = np.array([r is not None for r in remedies])
        if trace_limit is not None and not bounded.any():
            raise ValueError("trace_limit needs windup='constant_trace'.")
        if trace_limit is not None and not (np.isscalar(trace_limit)
                                            and np.isfinite(trace_limit) and trace_limit > 0):
            raise ValueError(f"trace_limit must be a positive number, got {trace_limit!r}.")
        self.weights = model.theta_input_weights() if weights is None else tuple(weights)
        _, a2, self.initial_gain, self.delay = channel_terms(model, self.weights)
        self.pole = -a2
        b = model.coefficients["theta"]
        self._inputs = (float(b["b1"]), float(b["b2"]))
        self._limits = tuple(command_limits)
        self.n_cases = int(n_cases)
        self.initial_variance = float(initial_variance)
        self.windup = windup
        limit = float(initial_variance if trace_limit is None else trace_limit)
        # the loops without the remedy get no bound (inf); None when no loop has one
        self.trace_limit = (np.where(bounded, limit, np.inf) if bounded.any() else None)
        self.reset()

    def reset(self) -> None:
        """Back to the prior: ``g = g0``, ``P = P_0``, no past samples."""
        n = self.n_cases
        self._estimate = np.full((n, 1), self.initial_gain)
        self._cov = np.full((n, 1, 1), self.initial_variance)
        self._inputs_sent = InputHistory(self.delay, n)
        self._theta = None                  # theta_{k-1}, theta_{k-2}
        self.k = 0

    @property
    def gain(self) -> np.ndarray:
        return self._estimate[:, 0].copy()

    @property
    def variance(self) -> np.ndarray:
        return self._cov[:, 0, 0].copy()

    def update(self, theta: ArrayLike) -> np.ndarray:
        """Read ``theta_k`` of every loop; one RLS step from the second sample on.

        Parameters
        ----------
        theta : array_like
            ``(N,)``: the heading measured now [rad].

        Returns
        -------
        numpy.ndarray
            ``(N,)``: the gain estimate after this sample [rad per u].
        """
        theta = np.broadcast_to(np.asarray(theta, dtype=float), (self.n_cases,))
        if self._theta is None:                       # at rest before the first sample
            self._theta = (theta.copy(), theta.copy())
        if self.k >= 1:
            phi, target = channel_row(theta, *self._theta, self._inputs_sent.lag(self.delay),
                                      self.pole)
            out = rls_recursion(phi[None], target[None], self._estimate, self._cov,
                                self.forgetting, self.trace_limit, track_trace=False)
            self._estimate, self._cov = out["theta"], out["covariance"]
        self._theta = (theta.copy(), self._theta[0])
        self.k += 1
        return self.gain

    def push(self, u: ArrayLike) -> None:
        """Store the loop signal sent now (as the robot receives it, whole commands).

        Parameters
        ----------
        u : array_like
            ``(N,)``: the controller's ``u_k`` [u].
        """
        self._inputs_sent.push(applied_signal(u, self.weights, self._inputs, self._limits))
