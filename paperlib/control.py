"""Orientation control of section 6: a digital PI, the model-based predictor, the Smith predictor.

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
    coefficients of :func:`predictor_coefficients` (identical to the
    recursion, and vectorised over cases). *Note on Fig. 8:* the paper feeds
    ``theta(k+d)`` with its ``d = 8`` on a ``z^-7`` channel, that is ``D = d + 1``
    here: its ``x(k+d)`` is our full horizon ``D - 1``.
``"smith"``
    ``theta_k + m_k - md_k``: ``m`` is the model's theta line driven by
    ``u_{k-(Dm-h)}`` (the delay the horizon ``h`` removes taken out) and
    ``md`` the same line driven by ``u_{k-Dm}``, both started at rest.
    With a perfect model and no disturbance both compensators feed
    ``theta_{k+h}`` exactly, so their set-point responses coincide; they
    differ in what a disturbance does (see :func:`closed_loop`).

The PI is in velocity form, ``du_k = Kp (e_k - e_{k-1}) + Ki e_k`` with
``e_k = r_k - theta_fed_k`` (``Ki`` per sample: the positional form is
``Kp e_k + Ki sum e``), and ``u_k = sat(u_{k-1} + du_k)``. Saturating the
*accumulated* output is the anti-windup: the integral cannot run beyond the
limits, so the controller leaves the limit as soon as ``du`` changes sign.
The limits are the 128-level command range ``[COMMAND_MIN, COMMAND_MAX]``
expressed in ``u`` (:func:`command_limits_u`). Before sample 0 the loop is at
rest: ``u_{-1} = 0``, ``e_{-1} = 0``, ``theta_{-1} = theta_0``.

One implementation of the law, :class:`LoopController`, works on arrays of
cases; :func:`closed_loop` runs it with ``N = 1`` against a plant object and
:func:`paperlib.whatif.simulate_cases` with ``N`` cases at once.
"""

import math

import numpy as np
import pandas as pd

from . import paper
from .model import PAPER_MODEL, RobotModel

#: Controller schemes accepted by :class:`LoopController`.
SCHEMES = ("none", "predictor", "smith")
#: Settling band of :func:`step_metrics` (fraction of the step).
SETTLING_BAND = 0.05
#: Elements per block of :func:`step_metrics_batch` (samples x cases).
_METRICS_BLOCK = 2 ** 18

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


# ----------------------------------------------------------------------------- noise
def _splitmix(x):
    """The splitmix64 finaliser on uint64 arrays (wraps modulo 2^64)."""
    x = x ^ (x >> np.uint64(30))
    x = x * _MIX1
    x = x ^ (x >> np.uint64(27))
    x = x * _MIX2
    return x ^ (x >> np.uint64(31))


def _check_seeds(seeds):
    seeds = np.atleast_1d(np.asarray(seeds))
    if not np.issubdtype(seeds.dtype, np.integer) or (seeds < 0).any():
        raise ValueError("seeds must be non-negative integers; use e.g. np.arange(n) as seeds.")
    return seeds


def noise_keys(seeds):
    """Per-seed keys of :func:`gaussian_noise` (computed once per batch)."""
    return _splitmix(_check_seeds(seeds).astype(np.uint64) * _GOLDEN + np.uint64(1))


def noise_pair(keys, pair):
    """Draws ``2 pair`` and ``2 pair + 1`` of every key: both outputs of one Box-Muller step.

    One splitmix64 output per pair; its two 32-bit halves are the two uniforms
    (the normal's tails are cut at 6.7 standard deviations).
    """
    bits = _splitmix(keys + np.array([int(pair) + 1], dtype=np.uint64) * _GOLDEN)
    scale = 2.0 ** -32
    v1 = ((bits >> np.uint64(32)).astype(float) + 0.5) * scale            # in (0, 1)
    # the angle in single precision: its cos and sin are ten times cheaper, and
    # 7 significant digits are plenty for noise
    v2 = (bits & np.uint64(0xFFFFFFFF)).astype(np.float32) * np.float32(2.0 * np.pi * scale)
    radius = np.sqrt(-2.0 * np.log(v1))
    return radius * np.cos(v2).astype(float), radius * np.sin(v2).astype(float)


def gaussian_noise(seeds, k):
    """Standard normal draws indexed by (seed, sample), vectorised over seeds.

    numpy's generators draw a stream per seed, so a batch with one seed per
    case would need a loop over cases; this counter-based generator (splitmix64
    of seed and pair index ``j = k // 2``, then Box-Muller: samples ``2j`` and
    ``2j + 1`` are its two outputs) gives draw ``k`` of every seed at once,
    and the same value whether one case or ten thousand are run.

    Parameters
    ----------
    seeds : int or array_like of int
        Non-negative seeds, one per case.
    k : int
        Sample index (>= 0).

    Returns
    -------
    numpy.ndarray
        Shape of ``np.atleast_1d(seeds)``, float.
    """
    if int(k) != k or k < 0:
        raise ValueError(f"k must be a sample index >= 0, got {k!r}.")
    return noise_pair(noise_keys(seeds), int(k) // 2)[int(k) % 2]


# ------------------------------------------------------------------- building blocks
def command_limits_u(weights, command_min=paper.COMMAND_MIN, command_max=paper.COMMAND_MAX):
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


def pi_velocity_step(e, e_prev, u_prev, kp, ki, u_min=-np.inf, u_max=np.inf):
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


def theta_line_step(a1, a2, b1, b2, theta1, theta2, u1, u2):
    """The theta line of eq. (4): ``a1 theta_{k} + a2 theta_{k-1} + b1 u1 + b2 u2``.

    ``u1, u2`` are the commands that act now (sent ``D`` samples earlier)
    [command units]; arrays broadcast (one plant per case).
    """
    return a1 * theta1 + a2 * theta2 + b1 * u1 + b2 * u2


class InputHistory:
    """Ring buffer of the last ``capacity`` input vectors (one column per case).

    Stored twice (rows ``p`` and ``p + capacity``) so the latest ``L`` inputs
    are always one contiguous block (:meth:`window`), without copying.
    Before the first :meth:`push` every stored input is 0 (at rest).

    Parameters
    ----------
    capacity : int
        Largest lag that will be asked for.
    width : int
        Number of cases (columns).
    """

    def __init__(self, capacity, width):
        self.capacity = max(int(capacity), 1)
        self._buffer = np.zeros((2 * self.capacity, int(width)))
        self._flat = self._buffer.reshape(-1)
        self._width = int(width)
        self._position = 0
        self._columns = np.arange(int(width))

    def push(self, values):
        """Store the newest input of every case."""
        p = self._position
        self._buffer[p] = values
        self._buffer[p + self.capacity] = values
        self._position = (p + 1) % self.capacity

    def lag(self, i):
        """Input ``i`` pushes ago (``i = 1`` is the newest), every case; ``i`` int or per case."""
        rows = self._position - np.asarray(i) + self.capacity
        if np.ndim(rows) == 0:
            return self._buffer[int(rows)]
        # flat indices: one take is cheaper than 2-D fancy indexing
        return self._flat.take(rows * self._width + self._columns)

    def window(self, length):
        """The last ``length`` inputs, oldest first: shape ``(length, width)`` (a view)."""
        start = self._position - length + self.capacity
        return self._buffer[start:start + length]


def predictor_coefficients(a1, a2, gain, delay, horizon):
    """Closed form of the recursive predictor of section 5 (theta line), per case.

    The ``horizon``-step prediction from ``theta_k, theta_{k-1}`` and the past
    inputs equals ``alpha theta_k + beta theta_{k-1} + sum_i c[:, i-1] u_{k-i}``.
    The coefficients are obtained by running the recursion on the
    coefficient vectors themselves (a loop over the steps, arrays over cases);
    a step that would need ``u_k`` or later uses ``u_{k-1}`` (last input held).

    Parameters
    ----------
    a1, a2 : array_like
        Theta-line autoregressive coefficients of the predictor's model.
    gain : array_like
        Channel gain ``g`` of the model [rad per u].
    delay : array_like of int
        The model's delay ``Dm`` [samples], >= 1.
    horizon : array_like of int
        Steps of prediction, ``0 .. Dm``.

    Returns
    -------
    alpha, beta : numpy.ndarray
        Shape ``(N,)``.
    c : numpy.ndarray
        Shape ``(N, L)`` with ``L = max(1, max(delay))``; ``c[:, i-1]`` multiplies ``u_{k-i}``.
    """
    a1, a2, gain, delay, horizon = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(v, dtype=float)) for v in (a1, a2, gain, delay, horizon)))
    delay = delay.astype(int)
    horizon = horizon.astype(int)
    if (delay < 1).any() or (horizon < 0).any() or (horizon > delay).any():
        raise ValueError("predictor horizon must lie in 0..delay and the delay be >= 1; "
                         f"got delays {np.unique(delay)} and horizons {np.unique(horizon)}.")
    n = a1.size
    length = max(1, int(delay.max()))
    # coefficient vector layout: [theta_k, theta_{k-1}, u_{k-1}, ..., u_{k-L}]
    prev2 = np.zeros((n, 2 + length))
    prev1 = np.zeros((n, 2 + length))
    prev1[:, 0] = 1.0                     # "theta_{k+0}" = theta_k
    prev2[:, 1] = 1.0                     # "theta_{k-1}"
    final = prev1.copy()
    rows = np.arange(n)
    for j in range(1, int(horizon.max()) + 1):
        new = a1[:, None] * prev1 + a2[:, None] * prev2
        lag = np.maximum(delay - j, 1)    # u_{k+j-Dm}, held at u_{k-1} when not yet known
        new[rows, 1 + lag] += gain
        prev2, prev1 = prev1, new
        done = horizon == j
        final[done] = new[done]
    return final[:, 0], final[:, 1], final[:, 2:]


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

    def __init__(self, kp, ki, scheme="none", horizon=None, *, a1, a2, gain, delay,
                 u_min=-np.inf, u_max=np.inf, n_cases=None):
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
        if horizon is None:
            horizon = delay - 1
        horizon = np.broadcast_to(np.asarray(horizon), (n,))
        if (horizon != np.round(horizon)).any():
            raise ValueError("horizon must be a whole number of samples.")
        horizon = horizon.astype(int)
        is_pred = scheme_arr == "predictor"
        is_smith = scheme_arr == "smith"
        horizon = np.where(is_pred | is_smith, horizon, 0)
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

    def reset(self):
        """Back to rest: no past inputs, zero errors, Smith model at rest."""
        n = self.n_cases
        self.k = 0
        self._history = InputHistory(self._capacity, n)
        self._u_prev = np.zeros(n)
        self._e_prev = np.zeros(n)
        self._theta_prev = None
        self._m = np.zeros((2, n))       # m_{k-1}, m_{k-2}
        self._md = np.zeros((2, n))

    def feedback(self, measurement):
        """The signal the PI acts on at this sample (call once per sample, before the PI)."""
        theta = np.broadcast_to(np.asarray(measurement, dtype=float), (self.n_cases,))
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

    def update(self, setpoint, measurement):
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


def channel_terms(model, weights=None):
    """Theta-line terms of a model in ``u`` units: ``(a1, a2, gain, delay)``.

    ``gain = b1T w1 + b2T w2`` with ``weights`` (default the model's own).
    """
    w1, w2 = model.theta_input_weights() if weights is None else weights
    a1, a2, b1, b2 = model.coefficients["theta"]
    return float(a1), float(a2), float(b1 * w1 + b2 * w2), int(model.delay)


def make_controller(model, kp, ki, scheme="none", horizon=None, weights=None,
                    command_limits=(paper.COMMAND_MIN, paper.COMMAND_MAX)):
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
    """
    weights = model.theta_input_weights() if weights is None else tuple(weights)
    a1, a2, gain, delay = channel_terms(model, weights)
    u_min, u_max = (-np.inf, np.inf) if command_limits is None \
        else command_limits_u(weights, *command_limits)
    return LoopController(kp, ki, scheme, horizon, a1=a1, a2=a2, gain=gain, delay=delay,
                          u_min=u_min, u_max=u_max, n_cases=1)


# ---------------------------------------------------------------------------- plants
class ModelPlant:
    """A :class:`RobotModel` run one sample at a time, with the robot's ``reset``/``step``.

    Parameters
    ----------
    model : RobotModel
        The plant. Its three lines are simulated (x and y with the theta of
        the previous sample, as in eq. 4).
    delay : int, optional
        True delay [samples]; default ``model.delay`` (set it apart from the
        controller's model for mismatch studies).
    noise_std : float
        Standard deviation of white measurement noise on theta [rad]
        (:func:`gaussian_noise`, draw ``k`` for sample ``k``).
    seed : int
        Seed of that noise.
    quantise : bool
        Round the commands to integers and saturate them to the command
        limits, as the transmitter does. Default False so that the loop stays
        linear (the analysis and :mod:`paperlib.whatif` assume it).
    weights : tuple of float, optional
        ``(w1, w2)`` that convert a disturbance in ``u`` units into wheel
        commands; default ``model.theta_input_weights()``.
    """

    def __init__(self, model, delay=None, noise_std=0.0, seed=0, quantise=False, weights=None):
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        delay = model.delay if delay is None else delay
        if int(delay) != delay or delay < 1:
            raise ValueError(f"delay must be a whole number of samples >= 1, got {delay!r}.")
        if not (np.isfinite(noise_std) and noise_std >= 0):
            raise ValueError(f"noise_std must be >= 0 rad, got {noise_std!r}.")
        self.model = model
        self.delay = int(delay)
        self.noise_std = float(noise_std)
        self.seed = int(seed)
        self.quantise = bool(quantise)
        self.weights = model.theta_input_weights() if weights is None else tuple(weights)
        self.dt = model.dt
        self.reset()

    def reset(self, initial=None, seed=None):
        """At rest at ``initial`` (``x, y`` [px], ``theta`` [rad]; default 0); returns sample 0."""
        start = {"x": 0.0, "y": 0.0, "theta": 0.0}
        if initial is not None:
            unknown = set(initial) - set(start)
            if unknown:
                raise ValueError(f"initial has unknown keys {sorted(unknown)}; "
                                 "use 'x', 'y' and 'theta'.")
            start.update({k: float(v) for k, v in dict(initial).items()})
        if seed is not None:
            self.seed = int(seed)
        self.k = 0
        self._state = {c: [start[c], start[c]] for c in ("x", "y", "theta")}  # [now, previous]
        self._inputs = InputHistory(self.delay, 2)
        return self._measure()

    def true_pose(self):
        """The noiseless state now: ``x, y`` [px], ``theta`` [rad] (as the robot's)."""
        return pd.Series([self._state[c][0] for c in ("x", "y", "theta")],
                         index=["x", "y", "theta"], dtype=float)

    def _measure(self):
        theta = self._state["theta"][0]
        if self.noise_std > 0:
            theta = theta + self.noise_std * gaussian_noise(self.seed, self.k)[0]
        return pd.Series([self._state["x"][0], self._state["y"][0], theta],
                         index=["x", "y", "theta"], dtype=float)

    def step(self, u1, u2, torque=0.0, heading_jump=0.0):
        """Apply the commands of this sample; return the measurement at the next one.

        Parameters
        ----------
        u1, u2 : float
            Commands [command units]; they act ``delay`` samples later.
        torque : float
            Disturbance on the heading in ``u`` units, acting at once: it adds
            ``w1 torque`` and ``w2 torque`` to the commands that act on the
            theta line now (a push on the robot, not through the link).
        heading_jump : float
            Instant change of the heading at the next sample [rad], velocity
            unchanged (both stored thetas are shifted).

        Returns
        -------
        pandas.Series
            ``x, y`` [px], ``theta`` [rad] at the next sample.
        """
        if self.quantise:
            lo, hi = paper.COMMAND_MIN, paper.COMMAND_MAX
            u1, u2 = (float(np.clip(np.rint(v), lo, hi)) for v in (u1, u2))
        self._inputs.push(np.array([u1, u2], dtype=float))
        u1d, u2d = self._inputs.lag(self.delay)
        coef = self.model.coefficients
        s = self._state
        theta_now = s["theta"][0]
        with np.errstate(invalid="ignore", over="ignore"):     # a diverging loop: NaN, not error
            for c in ("x", "y"):
                a1, a2, b1, b2 = coef[c]
                factor = np.cos(theta_now) if c == "x" else np.sin(theta_now)
                s[c] = [a1 * s[c][0] + a2 * s[c][1] + (b1 * u1d + b2 * u2d) * factor, s[c][0]]
        w1, w2 = self.weights
        a1, a2, b1, b2 = coef["theta"]
        new = theta_line_step(a1, a2, b1, b2, theta_now, s["theta"][1],
                              u1d + w1 * torque, u2d + w2 * torque)
        s["theta"] = [new + heading_jump, theta_now + heading_jump]
        self.k += 1
        return self._measure()


# ------------------------------------------------------------------------ the runner
def _steps(duration, dt):
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive time in seconds, got {duration!r}.")
    n = int(round(duration / dt))
    if n < 2:
        raise ValueError(f"duration {duration} s is shorter than two samples of {dt} s.")
    return n


def closed_loop(plant, kp, ki, scheme="none", horizon=None, model=None, weights=None,
                setpoint=paper.STEP_SETPOINT_RAD, duration=paper.STEP_DURATION_S,
                disturbance=0.0, disturbance_time=None, output_step=0.0,
                output_step_time=None, command_limits=(paper.COMMAND_MIN, paper.COMMAND_MAX),
                initial=None, seed=None):
    """Run the orientation loop on a plant: a set-point step and optional disturbances.

    Parameters
    ----------
    plant : ModelPlant or paperlib.robot.VirtualRobot
        Anything with ``reset(initial, seed) -> Series[x, y, theta]``,
        ``step(u1, u2, torque=...) -> Series`` and ``dt`` [s].
    kp, ki : float
        PI gains [u per rad] and [u per rad per sample].
    scheme : str
        ``"none"``, ``"predictor"`` (Fig. 8) or ``"smith"``.
    horizon : int, optional
        Steps compensated; default ``Dm - 1`` (see the module docstring).
    model : RobotModel, optional
        The controller's model (predictor, Smith predictor, input weights);
        default the plant's model for a :class:`ModelPlant`, else ``PAPER_MODEL``.
    weights : tuple of float, optional
        ``(w1, w2)``; default ``model.theta_input_weights()``.
    setpoint : float
        Heading set-point from sample 0 on [rad].
    duration : float
        Length of the run [s]; ``round(duration / dt)`` samples (556 for 15 s).
    disturbance : float
        Step of the disturbance torque from ``disturbance_time`` on, passed to
        ``plant.step(..., torque=...)``: in ``u`` units for a
        :class:`ModelPlant` (equivalent to that much extra ``u`` acting at
        once), in N m for the VirtualRobot.
    disturbance_time : float, optional
        Start of the disturbance [s]; default half the duration.
    output_step : float
        Instant jump of the heading [rad] at ``output_step_time`` (ModelPlant only).
    output_step_time : float, optional
        Time of the jump [s]; default half the duration.
    command_limits : tuple or None
        Command range of the anti-windup; None for an unsaturated PI.
    initial : mapping, optional
        Initial pose passed to ``plant.reset``.
    seed : int, optional
        Noise seed passed to ``plant.reset`` (the plant's own when omitted).

    Returns
    -------
    pandas.DataFrame
        Columns ``t, setpoint, theta`` (measured), ``theta_fed`` (what the PI
        saw), ``u, u1, u2`` (commands sent at sample k), ``disturbance``, ``x, y``
        (measured) and ``theta_true`` (the plant's actual heading at sample k,
        from ``plant.true_pose()``, NaN if the plant has none; on the robot it
        leads the measurement by the camera latency). ``attrs`` hold the gains
        and the scheme.

    Notes
    -----
    Which disturbance shows the difference between the two compensators:
    an input-side push (``disturbance``) changes the measured *velocity*;
    the model-based predictor restarts from the measurement every sample and
    extrapolates that velocity over the horizon, while the Smith predictor
    adds to the measurement only the model's response to the recent inputs,
    so it acts on the push one dead time later. On eq. (5) with ``Kp = 0.1``,
    ``Ki = 0.004``, a 0.01 u step at 5 s peaks at 0.38 rad with the predictor
    and 0.42 rad with the Smith predictor (IAE 2.7 against 3.2 rad s). Neither
    rejects a *constant* load on this integrating plant: the model, unaware of
    the load, predicts a turn the robot does not make, leaving an offset of
    about 26 delta rad (predictor) and 32 delta rad (Smith) for ``D = 8``,
    ``h = 7``, where the plain PI returns to the set-point. An output jump
    (``output_step``) changes no velocity, and the two respond alike (the
    predictor with a one-sample spike).
    """
    if model is None:
        model = plant.model if isinstance(plant, ModelPlant) else PAPER_MODEL
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    for name in ("reset", "step"):
        if not callable(getattr(plant, name, None)):
            raise ValueError(f"plant has no {name}() method; give a ModelPlant or a "
                             "VirtualRobot.")
    if output_step and not isinstance(plant, ModelPlant):
        raise ValueError("output_step needs a ModelPlant; the robot takes only a torque "
                         "(use disturbance).")
    if not np.isfinite([kp, ki, setpoint, disturbance, output_step]).all():
        raise ValueError("kp, ki, setpoint and the disturbances must be finite.")
    weights = model.theta_input_weights() if weights is None else tuple(weights)
    dt = float(plant.dt)
    n = _steps(duration, dt)
    t = np.arange(n) * dt
    k_dist = _sample_at(disturbance_time, duration, dt)
    k_jump = _sample_at(output_step_time, duration, dt)
    controller = make_controller(model, kp, ki, scheme, horizon, weights, command_limits)
    rec = np.empty((n, 9))
    measurement = tuple(plant.reset(initial=initial, seed=seed)[list(_POSE)])
    with np.errstate(over="ignore", invalid="ignore"):     # an unstable loop may diverge
        _run(plant, controller, rec, measurement, n, setpoint, weights, disturbance, k_dist,
             output_step, k_jump)
    df = pd.DataFrame(rec, columns=["theta", "theta_fed", "u", "u1", "u2", "disturbance",
                                    "x", "y", "theta_true"])
    df.insert(0, "setpoint", float(setpoint))
    df.insert(0, "t", t)
    df.attrs.update(kp=float(kp), ki=float(ki), scheme=scheme,
                    horizon=int(controller.horizon[0]), delay=int(controller.delay[0]))
    return df


_POSE = ("x", "y", "theta")


def _plant_calls(plant):
    """``(step, true_theta)`` of a plant as functions of plain floats.

    ``step(u1, u2, torque) -> (x, y, theta)``; ``true_theta() -> float`` (NaN
    when the plant has no ``true_pose``). Uses the robot's Series-free
    ``step_values`` and ``true_values`` when it has them.
    """
    if callable(getattr(plant, "step_values", None)):
        step = plant.step_values
    else:
        def step(u1, u2, torque, **extra):
            return tuple(plant.step(u1, u2, torque=torque, **extra)[list(_POSE)])
    if callable(getattr(plant, "true_values", None)):
        def true_theta():
            return plant.true_values()[2]
    elif callable(getattr(plant, "true_pose", None)):
        def true_theta():
            return float(plant.true_pose()["theta"])
    else:
        def true_theta():
            return np.nan
    return step, true_theta


def _run(plant, controller, rec, measurement, n, setpoint, weights, disturbance, k_dist,
         output_step, k_jump):
    """The sample loop of :func:`closed_loop` (fills ``rec`` in place)."""
    w1, w2 = weights
    step, true_theta = _plant_calls(plant)
    for k in range(n):
        x, y, theta = measurement
        u, fed = controller.update(setpoint, theta)
        u = float(u[0])
        torque = disturbance if k >= k_dist else 0.0
        rec[k] = (theta, float(fed[0]), u, w1 * u, w2 * u, torque, x, y, true_theta())
        if k == n - 1:
            break
        if output_step:
            jump = output_step if k + 1 == k_jump else 0.0
            measurement = step(w1 * u, w2 * u, torque, heading_jump=jump)
        else:
            measurement = step(w1 * u, w2 * u, torque)


def _sample_at(time, duration, dt):
    """First sample index at or after ``time`` [s] (default half the duration)."""
    time = duration / 2 if time is None else time
    if not (np.isfinite(time) and time >= 0):
        raise ValueError(f"disturbance and output-step times must be >= 0 s, got {time!r}.")
    return int(math.ceil(time / dt - 1e-9))


# --------------------------------------------------------------------------- metrics
def _crossing_time(t, y, level):
    """First time ``y`` (n, N) reaches ``level``, linearly interpolated; NaN if never."""
    above = y >= level
    i = np.argmax(above, axis=0)
    cols = np.arange(y.shape[1])
    reached = above[i, cols]
    i0 = np.maximum(i - 1, 0)
    y0, y1 = y[i0, cols], y[i, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where((i > 0) & (y1 != y0), (level - y0) / (y1 - y0), 0.0)
    time = np.where(i > 0, t[i0] + frac * (t[i] - t[i0]), t[i])
    return np.where(reached, time, np.nan)


def step_metrics_batch(t, y, setpoint, end=None):
    """Step-response metrics of many responses at once.

    Parameters
    ----------
    t : array_like
        Sample times [s], shape ``(n,)``, uniform.
    y : array_like
        Responses, shape ``(n, N)`` (one column per case) [rad].
    setpoint : float or array_like
        Final value aimed at [rad], scalar or ``(N,)``.
    end : float or array_like, optional
        Use only the samples with ``t < end`` [s] (per case), e.g. up to a
        disturbance; default all.

    Returns
    -------
    pandas.DataFrame
        One row per case: ``rise_time`` [s] (10 % to 90 % of the step, linearly
        interpolated; NaN if 90 % is never reached), ``settling_time`` [s]
        (from t[0] until the response stays within 5 % of the step; ``inf``
        if it is outside the band at the last sample used), ``overshoot`` [%
        of the step, 0 if none], ``iae`` [rad s] (``sum |r - y| dt``), and
        ``final_error`` [rad] at the last sample used. A response with NaN or
        inf gets NaN rise time, overshoot and final error and ``inf`` settling
        time and IAE. The step is measured from ``y[0]``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.size or t.size < 2:
        raise ValueError(f"t must be 1-D with one time per row of y (at least two); got t "
                         f"{t.shape}, y {y.shape}.")
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise ValueError("t must increase.")
    n, n_cases = y.shape
    setpoint = np.broadcast_to(np.asarray(setpoint, dtype=float), (n_cases,))
    end = np.broadcast_to(np.asarray(np.inf if end is None else end, dtype=float), (n_cases,))
    # blocks of cases keep the (n, block) temporaries in cache
    block = max(1, _METRICS_BLOCK // n)
    if n_cases > block:
        return pd.concat([_step_metrics_block(t, y[:, i:i + block], setpoint[i:i + block],
                                              end[i:i + block], dt)
                          for i in range(0, n_cases, block)], ignore_index=True)
    return _step_metrics_block(t, y, setpoint, end, dt)


def _step_metrics_block(t, y, setpoint, end, dt):
    """:func:`step_metrics_batch` on one block of cases."""
    n, n_cases = y.shape
    count = np.searchsorted(t, end, side="left")                 # samples with t < end
    if (count < 2).any():
        raise ValueError("end leaves fewer than two samples for a case; give a later end.")
    cols = np.arange(n_cases)
    last_used = count - 1
    start = y[0]
    amplitude = setpoint - start
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        # every array below is (n, N): few passes over them, as this runs on 10^4 cases
        yn = (y - start) / np.where(amplitude == 0, 1.0, amplitude)
        truncated = count < n
        good = np.isfinite(yn)
        if truncated.any():
            rows = np.arange(n)[:, None] >= count[None, :]
            good[rows] = True
            yn[rows] = -np.inf                                  # never above, never counted
        finite = good.all(axis=0)
        if (finite & (amplitude == 0)).any():
            raise ValueError("the set-point equals the initial value: there is no step to "
                             "measure.")
        rise = _crossing_time(t, yn, 0.9) - _crossing_time(t, yn, 0.1)
        err = np.abs(yn - 1.0)
        outside = err > SETTLING_BAND
        if truncated.any():
            outside[rows] = False
        last = n - 1 - np.argmax(outside[::-1], axis=0)          # last sample outside the band
        ever = outside[last, cols]
        nxt = np.minimum(last + 1, n - 1)
        e0, e1 = err[last, cols], err[nxt, cols]
        frac = np.clip((e0 - SETTLING_BAND) / (e0 - e1), 0.0, 1.0)
        settling = np.where(ever, t[last] + frac * (t[nxt] - t[last]), t[0])
        settling = np.where(outside[last_used, cols], np.inf, settling)
        overshoot = np.maximum(yn.max(axis=0) - 1.0, 0.0) * 100.0
        if truncated.any():
            err[rows] = 0.0
        iae = err.sum(axis=0) * np.abs(amplitude) * dt
        final = np.abs(setpoint - y[last_used, cols])
    return pd.DataFrame({
        "rise_time": np.where(finite, rise, np.nan),
        "settling_time": np.where(finite, settling, np.inf),
        "overshoot": np.where(finite, overshoot, np.nan),
        "iae": np.where(finite, iae, np.inf),
        "final_error": np.where(finite, final, np.nan),
    })


def step_metrics(t, y=None, setpoint=None):
    """Step-response metrics of one response (see :func:`step_metrics_batch`).

    Parameters
    ----------
    t : array_like or pandas.DataFrame
        Sample times [s]; or a :func:`closed_loop` result (then ``y`` names
        the column to use, default ``"theta"``, and the set-point is its own).
    y : array_like or str
        Response [rad] (or a column name, with a DataFrame).
    setpoint : float
        Final value aimed at [rad].

    Returns
    -------
    pandas.Series
        ``rise_time, settling_time, overshoot, iae, final_error``.
    """
    if isinstance(t, pd.DataFrame):
        frame = t
        column = "theta" if y is None else y
        if column not in frame.columns:
            raise ValueError(f"the DataFrame has no column {column!r}; use 'theta' or "
                             "'theta_true'.")
        t, y, setpoint = frame["t"], frame[column], frame["setpoint"].iloc[-1]
    if y is None or setpoint is None:
        raise ValueError("give t, y and setpoint, or one closed_loop DataFrame.")
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"y must be 1-D for step_metrics; use step_metrics_batch for {y.shape}.")
    return step_metrics_batch(t, y[:, None], float(setpoint)).iloc[0]


def disturbance_metrics(t, y, setpoint, start):
    """How a loop rejects a disturbance that starts at ``start`` [s].

    Parameters
    ----------
    t : array_like
        Sample times [s], ``(n,)``.
    y : array_like
        Response [rad], ``(n,)`` or ``(n, N)``.
    setpoint : float or array_like
        Set-point [rad] (the disturbance should start after the loop settled).
    start : float or array_like
        Time the disturbance begins [s], scalar or one per case.

    Returns
    -------
    pandas.DataFrame
        One row per case: ``peak_deviation`` [rad] (largest ``|y - r|`` from
        ``start`` on), ``recovery_time`` [s] (from ``start`` until ``y`` stays
        within 5 % of ``|r|``; ``inf`` if outside at the end, 0 if never
        outside) and ``iae`` [rad s] from ``start`` on.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.shape[0] != t.size or t.ndim != 1 or t.size < 2:
        raise ValueError("y must have one row per time in t (and t at least two samples).")
    n_cases = y.shape[1]
    setpoint = np.broadcast_to(np.asarray(setpoint, dtype=float), (n_cases,))
    start = np.broadcast_to(np.asarray(start, dtype=float), (n_cases,))
    if not (np.isfinite(start).all() and (start <= t[-2]).all()):
        raise ValueError(f"start must be a finite time before {t[-2]:.3f} s (at least two "
                         "samples after it); start the disturbance earlier.")
    after = t[:, None] >= start[None, :] - 1e-12
    dev = np.where(after, np.abs(y - setpoint), 0.0)
    band = SETTLING_BAND * np.maximum(np.abs(setpoint), 1e-12)
    outside = after & (dev > band)
    n = t.size
    last = n - 1 - np.argmax(outside[::-1], axis=0)
    recovery = np.where(outside.any(axis=0), t[np.minimum(last + 1, n - 1)] - start, 0.0)
    recovery = np.where(outside[-1], np.inf, recovery)
    dt = float(np.median(np.diff(t)))
    return pd.DataFrame({"peak_deviation": dev.max(axis=0), "recovery_time": recovery,
                         "iae": dev.sum(axis=0) * dt})


# ---------------------------------------------------------------- linear analysis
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
    controller : LoopController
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
