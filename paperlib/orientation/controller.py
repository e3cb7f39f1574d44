"""The control law of section 6: a digital PI, the model-based predictor, the Smith predictor.

The controller computes one signal ``u`` (the input of eq. 6) and sends
``u1 = w1 u`` and ``u2 = w2 u`` with ``(w1, w2)`` from
:meth:`~paperlib.model.RobotModel.theta_input_weights` (eq. 5:
``w1 = -1/0.0063``, ``w2 = 1/0.0065``), so each wheel contributes ``u`` to
the theta line and the channel gain is ``g = b1T w1 + b2T w2`` (= 2).

Timing convention
-----------------
At sample ``k`` the controller reads the measurement ``theta_k``, which
reflects the inputs up to ``u_{k-D}`` (``D`` the plant's delay), computes
``u_k`` and sends it; ``u_k`` first moves ``theta_{k+D}``. On the model::

    theta_{k+1} = a1 theta_k + a2 theta_{k-1} + b1 u1_{k+1-D} + b2 u2_{k+1-D}

so the loop sees ``g z^-(D-2) / ((z - 1)(z - p))`` (``z^-6`` for ``D = 8``).
The paper's ``z^-7`` of eq. (6) is this loop with one more sample of delay
(``D = 9``, e.g. a sample of computation or transmission).

What the controller is fed (``theta_fed``), by ``scheme``:

``"none"``
    the measurement ``theta_k``.
``"predictor"`` (Fig. 8)
    the recursive prediction of section 5 (the theta line of eq. 4, which is
    :meth:`RobotModel.predict`'s recursion): it starts from the *measured*
    ``theta_k, theta_{k-1}`` and runs ``horizon`` steps with the inputs
    already sent, ``theta^_{k+j} = a1 theta^_{k+j-1} + a2 theta^_{k+j-2} +
    g u_{k+j-Dm}``. The inputs sent but not yet seen are ``u_{k-Dm+1} ..
    u_{k-1}``, so the full horizon is ``Dm - 1`` (predicting ``theta_{k+Dm-1}``,
    "until the present input has been used"); ``horizon = Dm`` is allowed and
    holds the last input ``u_{k-1}`` in place of the unknown ``u_k``; 0 is no
    prediction. Because the recursion is linear, it is computed in closed
    form, ``alpha theta_k + beta theta_{k-1} + sum_i c_i u_{k-i}``, with the
    coefficients of :func:`paperlib.prediction.predictor_coefficients` (identical to
    the recursion, and vectorised over cases). *Note on Fig. 8:* the paper feeds
    ``theta(k+d)`` with its ``d = 8`` on a ``z^-7`` channel, that is ``D = d + 1``
    here: its ``x(k+d)`` is our full horizon ``D - 1``.
``"smith"``
    ``theta_k + m_k - md_k``: ``m`` is the model's theta line driven by
    ``u_{k-(Dm-h)}`` (the delay the horizon ``h`` removes taken out) and
    ``md`` the same line driven by ``u_{k-Dm}``, both started at rest.
    With a perfect model and no disturbance both compensators feed
    ``theta_{k+h}`` exactly, so their set-point responses coincide; they
    differ in what a disturbance does (see :func:`paperlib.orientation.runners.closed_loop`).

The PI is in velocity form, ``du_k = Kp (e_k - e_{k-1}) + Ki e_k`` with
``e_k = r_k - theta_fed_k`` (``Ki`` per sample: the positional form is
``Kp e_k + Ki sum e``), and ``u_k = sat(u_{k-1} + du_k)``. Saturating the
*accumulated* output is the anti-windup: the integral cannot run beyond the
limits, so the controller leaves the limit as soon as ``du`` changes sign.
The limits are the 128-level command range ``[COMMAND_MIN, COMMAND_MAX]``
expressed in ``u`` (:func:`command_limits_u`). Before sample 0 the loop is at
rest: ``u_{-1} = 0``, ``e_{-1} = 0``, ``theta_{-1} = theta_0``.

One implementation of the law, :class:`LoopController`, works on arrays of
cases; :func:`paperlib.orientation.runners.closed_loop` runs it with ``N = 1`` against a
plant object and :func:`paperlib.orientation.runners.simulate_cases` with ``N`` cases at
once. The plants live in :mod:`paperlib.orientation.plants` and the runners in
:mod:`paperlib.orientation.runners`, so this module depends on the model and on
:mod:`paperlib.prediction` alone.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import paper
from ..prediction import InputHistory, channel_terms, default_horizon, predictor_coefficients
from .schemes import SCHEMES

if TYPE_CHECKING:
    from ..model import RobotModel

__all__ = ["LoopController", "command_limits_u", "make_controller", "pi_velocity_step",
           "scheme_horizon"]


def command_limits_u(weights: tuple[float, float], command_min: float = paper.COMMAND_MIN,
                     command_max: float = paper.COMMAND_MAX) -> tuple[float, float]:
    """The range of ``u`` that keeps both ``u1 = w1 u`` and ``u2 = w2 u`` within the limits.

    Parameters
    ----------
    weights : tuple of float
        ``(w1, w2)`` [command units per unit of u], non-zero.
    command_min, command_max : float
        Command limits [command units] (default the 128 levels ``-64..63``).

    Returns
    -------
    tuple of float
        ``(u_min, u_max)``; with eq. (5), about ``(-0.397, 0.403)``.
    """
    if command_min >= command_max:
        raise ValueError(f"command_min ({command_min}) must be below command_max "
                         f"({command_max}).")
    lo, hi = -math.inf, math.inf
    for w in weights:
        if w == 0 or not np.isfinite(w):
            raise ValueError(f"input weights must be finite and non-zero, got {weights}.")
        a, b = sorted((command_min / w, command_max / w))
        lo, hi = max(lo, a), min(hi, b)
    return float(lo), float(hi)


def scheme_horizon(scheme: str | ArrayLike, delay: ArrayLike, horizon: ArrayLike | None = None
                   ) -> np.ndarray:
    """The horizon of each case: the given one, else ``Dm - 1``; 0 for the PI alone.

    ``Dm - 1`` is :func:`paperlib.prediction.default_horizon` (0 for ``Dm = 1``).

    Parameters
    ----------
    scheme : str or array_like of str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    delay : int or array_like of int
        The controller model's delay ``Dm`` [samples].
    horizon : array_like, optional
        Horizons chosen by the caller [samples]; where finite they are kept
        (except for ``"none"``, which compensates nothing).

    Returns
    -------
    numpy.ndarray of int
    """
    scheme, delay = np.broadcast_arrays(np.asarray(scheme, dtype=object),
                                        np.asarray(delay, dtype=float))
    chosen = np.asarray(default_horizon(delay))          # float, the shape of the cases
    if horizon is not None:
        given = np.broadcast_to(np.asarray(horizon, dtype=float), chosen.shape)
        chosen = np.where(np.isfinite(given), given, chosen)
    return np.where(scheme == "none", 0, chosen).astype(int)


def _per_case(values, n):
    """``values`` as a float array of shape ``(n,)`` (broadcast, read-only when it is a scalar).

    The batch runners call this every sample with an array that already has
    that shape; it is returned as it is (``numpy.broadcast_to`` costs more than
    the arithmetic of a sample).
    """
    if type(values) is np.ndarray and values.shape == (n,) and values.dtype == np.float64:
        return values
    return np.broadcast_to(np.asarray(values, dtype=float), (n,))


def pi_velocity_step(e: ArrayLike, e_prev: ArrayLike, u_prev: ArrayLike, kp: ArrayLike,
                     ki: ArrayLike, u_min: ArrayLike = -np.inf,
                     u_max: ArrayLike = np.inf) -> np.ndarray:
    """One sample of the velocity-form PI with saturation (arrays of cases).

    ``u_k = clip(u_{k-1} + Kp (e_k - e_{k-1}) + Ki e_k, u_min, u_max)``.

    Parameters
    ----------
    e, e_prev : array_like
        Error now and one sample ago [rad].
    u_prev : array_like
        The previous (saturated) output [u].
    kp : array_like
        Proportional gain [u per rad].
    ki : array_like
        Integral gain per sample [u per rad per sample].
    u_min, u_max : array_like
        Limits of ``u``.

    Returns
    -------
    numpy.ndarray
        ``u_k``.
    """
    return np.minimum(np.maximum(u_prev + kp * (e - e_prev) + ki * e, u_min), u_max)


def _read_only(values: np.ndarray) -> np.ndarray:
    """A view of ``values`` that cannot be written through."""
    view = values.view()
    view.flags.writeable = False
    return view


def _as_cases(n, **values):
    """Broadcast scalars or arrays to shape (n,), float."""
    return {k: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for k, v in values.items()}


class LoopController:
    """The control law (PI + optional predictor or Smith predictor) for N cases at once.

    Call :meth:`update` once per sample with the set-point and the
    measurement of every case; it returns ``u`` and ``theta_fed``. See the
    module docstring for the timing and the three schemes.

    Parameters
    ----------
    kp : array_like
        Proportional gain [u per rad].
    ki : array_like
        Integral gain per sample [u per rad per sample].
    scheme : str or array_like of str
        ``"none"``, ``"predictor"`` or ``"smith"`` (per case).
    horizon : array_like of int, optional
        Steps compensated: ``0..Dm`` for the predictor, ``0..Dm-1`` for the
        Smith predictor; default ``Dm - 1``. Ignored for ``"none"``.
    a1, a2 : array_like
        Theta-line coefficients of the controller's model.
    gain : array_like
        Channel gain of the controller's model, ``b1T w1 + b2T w2`` [rad per u].
    delay : array_like of int
        Delay of the controller's model ``Dm`` [samples].
    u_min, u_max : array_like
        Saturation of ``u`` (:func:`command_limits_u`).
    n_cases : int, optional
        Number of cases; default the broadcast size of the arguments.
    """

    def __init__(self, kp: ArrayLike, ki: ArrayLike, scheme: str | ArrayLike = "none",
                 horizon: ArrayLike | None = None, *, a1: ArrayLike, a2: ArrayLike,
                 gain: ArrayLike, delay: ArrayLike, u_min: ArrayLike = -np.inf,
                 u_max: ArrayLike = np.inf, n_cases: int | None = None) -> None:
        scheme_arr = np.atleast_1d(np.asarray(scheme, dtype=object))
        sizes = [np.size(v) for v in (kp, ki, a1, a2, gain, delay, u_min, u_max)]
        sizes += [scheme_arr.size] + ([np.size(horizon)] if horizon is not None else [])
        n = int(n_cases) if n_cases is not None else max(sizes)
        bad = sorted({str(s) for s in scheme_arr} - set(SCHEMES))
        if bad:
            raise ValueError(f"unknown scheme(s) {bad}; use one of {list(SCHEMES)}.")
        p = _as_cases(n, kp=kp, ki=ki, a1=a1, a2=a2, gain=gain, delay=delay,
                      u_min=u_min, u_max=u_max)
        if not all(np.isfinite(p[k]).all() for k in ("kp", "ki", "a1", "a2", "gain", "delay")):
            raise ValueError("controller gains and model terms must be finite.")
        if (p["delay"] != np.round(p["delay"])).any() or (p["delay"] < 1).any():
            raise ValueError("the controller model's delay must be a whole number of samples "
                             ">= 1.")
        if (p["u_min"] >= p["u_max"]).any():
            raise ValueError("u_min must be below u_max.")
        scheme_arr = np.broadcast_to(scheme_arr, (n,)).astype(str)
        delay = p["delay"].astype(int)
        if horizon is not None:
            horizon = np.broadcast_to(np.asarray(horizon, dtype=float), (n,))
            if (horizon != np.round(horizon)).any():
                raise ValueError("horizon must be a whole number of samples.")
        horizon = scheme_horizon(scheme_arr, delay, horizon)
        is_pred = scheme_arr == "predictor"
        is_smith = scheme_arr == "smith"
        if (horizon < 0).any() or (horizon[is_pred] > delay[is_pred]).any():
            raise ValueError("predictor horizon must lie in 0..Dm (Dm - 1 is the full "
                             "prediction; Dm holds the last input).")
        if (horizon[is_smith] > delay[is_smith] - 1).any():
            raise ValueError("Smith predictor horizon must lie in 0..Dm-1: removing all Dm "
                             "samples would need the input being computed.")
        self.n_cases = n
        self.scheme = scheme_arr
        self.horizon = horizon
        self.delay = delay
        self.kp, self.ki = p["kp"], p["ki"]
        self.u_min, self.u_max = p["u_min"], p["u_max"]
        self.a1, self.a2, self.gain = p["a1"], p["a2"], p["gain"]
        # predictor in closed form; "none" and "smith" cases get alpha = 1, the rest 0
        self._is_pred = is_pred
        self._all_pred = bool(is_pred.all())
        self._use_predictor = bool(is_pred.any())
        self._use_smith = bool(is_smith.any())
        if self._use_predictor:
            alpha, beta, c = predictor_coefficients(self.a1, self.a2, self.gain, delay,
                                                    np.where(is_pred, horizon, 0))
            self._alpha, self._beta = alpha, beta
            self._c_window = np.ascontiguousarray(c[:, ::-1].T)   # oldest lag first
        # Smith: the model line driven by u_{k-(Dm-h)} (m) and by u_{k-Dm} (md)
        self._smith_gain = np.where(is_smith, self.gain, 0.0)
        self._smith_fast_lag = np.where(is_smith, delay - horizon, 1)
        self._smith_slow_lag = np.where(is_smith, delay, 1)
        self._capacity = max(1, int(delay.max()))
        self.reset()

    @property
    def uses_predictor(self) -> bool:
        """True when some case is fed the predictor's closed form (``scheme="predictor"``)."""
        return self._use_predictor

    @property
    def predictor_alpha(self) -> np.ndarray | None:
        """``alpha`` of the closed form ``alpha theta_k + beta theta_{k-1} + sum_i c_i u_{k-i}``.

        Shape ``(N,)`` [-], read-only; the entries of non-predictor cases are
        those of horizon 0 and unused. None when no case uses the predictor.
        """
        return _read_only(self._alpha) if self._use_predictor else None

    @property
    def predictor_beta(self) -> np.ndarray | None:
        """``beta`` of the predictor's closed form (see :attr:`predictor_alpha`).

        Shape ``(N,)`` [-], read-only; None when no case uses the predictor.
        """
        return _read_only(self._beta) if self._use_predictor else None

    @property
    def predictor_c(self) -> np.ndarray | None:
        """Input coefficients of the predictor's closed form: ``c[:, i-1]`` multiplies ``u_{k-i}``.

        Shape ``(N, L)`` [rad per u], newest input first (as
        :func:`paperlib.prediction.predictor_coefficients` returns them),
        read-only; None when no case uses the predictor.
        """
        return _read_only(self._c_window[::-1].T) if self._use_predictor else None

    def set_predictor_model(self, cases: ArrayLike, a1: ArrayLike, a2: ArrayLike,
                            gain: ArrayLike) -> None:
        """Give some predictor cases a new theta line (the adaptive predictor, each sample).

        The closed form of :func:`paperlib.prediction.predictor_coefficients` is
        recomputed for those cases with their delay and horizon; the past inputs
        and the PI's state are kept.

        Parameters
        ----------
        cases : array_like of int
            Positions of the cases, all of scheme ``"predictor"``.
        a1, a2 : array_like
            Their new theta-line coefficients [-], scalar or one per case.
        gain : array_like
            Their new channel gain [rad per u].
        """
        cases = np.atleast_1d(np.asarray(cases, dtype=int))
        if cases.size == 0:
            raise ValueError("set_predictor_model needs at least one case.")
        if not self._is_pred[cases].all():
            raise ValueError("set_predictor_model changes the model of predictor cases only; "
                             f"cases {cases[~self._is_pred[cases]].tolist()} are not.")
        a1, a2, gain = (np.broadcast_to(np.asarray(v, dtype=float), cases.shape)
                        for v in (a1, a2, gain))
        if not (np.isfinite(a1).all() and np.isfinite(a2).all() and np.isfinite(gain).all()):
            raise ValueError("the predictor's model terms must be finite.")
        alpha, beta, c = predictor_coefficients(a1, a2, gain, self.delay[cases],
                                                self.horizon[cases])
        self.a1[cases], self.a2[cases], self.gain[cases] = a1, a2, gain
        self._alpha[cases], self._beta[cases] = alpha, beta
        length = c.shape[1]
        self._c_window[:, cases] = 0.0
        self._c_window[self._c_window.shape[0] - length:, cases] = c[:, ::-1].T

    def set_gains(self, cases: ArrayLike, kp: ArrayLike, ki: ArrayLike) -> None:
        """New PI gains for some cases (the adaptive loop's retuning); the PI state is kept.

        Parameters
        ----------
        cases : array_like of int
            Positions of the cases.
        kp, ki : array_like
            Gains [u per rad] and [u per rad per sample], scalar or one per case, finite.
        """
        cases = np.atleast_1d(np.asarray(cases, dtype=int))
        kp, ki = (np.broadcast_to(np.asarray(v, dtype=float), cases.shape) for v in (kp, ki))
        if not (np.isfinite(kp).all() and np.isfinite(ki).all()):
            raise ValueError("PI gains must be finite.")
        self.kp[cases], self.ki[cases] = kp, ki

    def reset(self) -> None:
        """Back to rest: no past inputs, zero errors, Smith model at rest."""
        n = self.n_cases
        self.k = 0
        self._history = InputHistory(self._capacity, n)
        self._u_prev = np.zeros(n)
        self._e_prev = np.zeros(n)
        self._theta_prev = None
        self._m = np.zeros((2, n))       # m_{k-1}, m_{k-2}
        self._md = np.zeros((2, n))

    def feedback(self, measurement: ArrayLike) -> np.ndarray:
        """The signal the PI acts on at this sample (call once per sample, before the PI).

        Updates the Smith model state and the stored previous measurement.

        Parameters
        ----------
        measurement : array_like
            ``theta_k`` as measured [rad], scalar or shape ``(N,)``.

        Returns
        -------
        numpy.ndarray
            Shape ``(N,)``: the measurement, or the prediction for the predictor
            cases, plus the Smith correction ``m - m_d`` for the Smith cases [rad].
        """
        theta = _per_case(measurement, self.n_cases)
        theta_prev = theta if self._theta_prev is None else self._theta_prev
        if self._use_predictor:
            length = self._c_window.shape[0]
            fed = self._alpha * theta + self._beta * theta_prev + np.einsum(
                "ij,ij->j", self._c_window, self._history.window(length))
            if not self._all_pred:
                fed = np.where(self._is_pred, fed, theta)
        else:
            fed = theta.copy()
        if self._use_smith:
            m = (self.a1 * self._m[0] + self.a2 * self._m[1]
                 + self._smith_gain * self._history.lag(self._smith_fast_lag))
            md = (self.a1 * self._md[0] + self.a2 * self._md[1]
                  + self._smith_gain * self._history.lag(self._smith_slow_lag))
            self._m = np.stack([m, self._m[0]])
            self._md = np.stack([md, self._md[0]])
            fed = fed + (m - md)
        self._theta_prev = theta.copy()
        return fed

    def update(self, setpoint: ArrayLike, measurement: ArrayLike
               ) -> tuple[np.ndarray, np.ndarray]:
        """One sample: read ``theta_k``, return ``(u_k, theta_fed_k)`` for every case.

        Parameters
        ----------
        setpoint : array_like
            ``r_k`` [rad].
        measurement : array_like
            ``theta_k`` as measured [rad].

        Returns
        -------
        u, theta_fed : numpy.ndarray
            Shape ``(N,)``: the control signal [u] and the fed-back value [rad].
        """
        fed = self.feedback(measurement)
        e = np.asarray(setpoint, dtype=float) - fed
        u = pi_velocity_step(e, self._e_prev, self._u_prev, self.kp, self.ki,
                             self.u_min, self.u_max)
        self._history.push(u)
        self._e_prev, self._u_prev = e, u
        self.k += 1
        return u, fed


def make_controller(model: RobotModel, kp: ArrayLike, ki: ArrayLike, scheme: str = "none", *,
                    horizon: int | None = None, weights: tuple[float, float] | None = None,
                    command_limits: tuple[float, float] | None = (paper.COMMAND_MIN,
                                                                  paper.COMMAND_MAX)
                    ) -> LoopController:
    """A one-case :class:`LoopController` from the controller's model.

    Parameters
    ----------
    model : RobotModel
        The model the predictor (or Smith predictor) uses; its delay is ``Dm``.
    kp, ki : float
        PI gains [u per rad], [u per rad per sample].
    scheme : str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).
    weights : tuple of float, optional
        ``(w1, w2)``; default ``model.theta_input_weights()``.
    command_limits : tuple of float or None
        Command range the anti-windup enforces; None for no saturation.

    Returns
    -------
    LoopController
        A controller of one case (``n_cases == 1``), at rest.
    """
    weights = model.theta_input_weights() if weights is None else tuple(weights)
    a1, a2, gain, delay = channel_terms(model, weights)
    u_min, u_max = (-np.inf, np.inf) if command_limits is None \
        else command_limits_u(weights, *command_limits)
    return LoopController(kp, ki, scheme, horizon, a1=a1, a2=a2, gain=gain, delay=delay,
                          u_min=u_min, u_max=u_max, n_cases=1)

