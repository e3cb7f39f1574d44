"""The k-step recursion of section 5 on the lines of eq. (4): its one implementation.

Every line ``c`` (``x``, ``y`` or ``theta``) of eq. (4) is the second-order
difference equation::

    c_{k+1} = a1 c_k + a2 c_{k-1} + f_k,   f_k = (b1 u1_{k+1-d} + b2 u2_{k+1-d}) factor(theta_k)

with ``factor`` ``cos`` for ``x``, ``sin`` for ``y`` and 1 for ``theta``.
The ``h``-step prediction runs it ``h`` times from a state ``(c_k, c_{k-1})``
with the inputs already sent; :func:`line_recursion` is that loop, and every
predictor of the package calls it: :meth:`paperlib.model.RobotModel.predict`
(over a record), :class:`paperlib.prediction.RecursivePredictor` and
:class:`paperlib.prediction.ObserverPredictor` (online),
:class:`paperlib.prediction.ThetaObserver` (the orientation loop's filter) and
:func:`predictor_coefficients` (the closed form the loop's controller uses).

:func:`input_term` is the input term ``f`` of the lines, and
:func:`channel_terms` the theta line of a model in the single signal ``u`` of
eq. (6) (``u1 = w1 u``, ``u2 = w2 u``).
"""

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..model import RobotModel, input_factor

__all__ = ["channel_terms", "default_horizon", "input_term", "line_recursion",
           "predictor_coefficients"]


def default_horizon(delay: ArrayLike) -> int | np.ndarray:
    """The predictor's default horizon ``Dm - 1``: the package's one rule.

    At sample ``k`` the inputs sent but not yet seen in the measurement are
    ``u_{k-Dm+1} .. u_{k-1}``, so ``Dm - 1`` steps is the furthest prediction
    whose inputs have all been sent ("until the present input has been used").

    Parameters
    ----------
    delay : int or array_like of int
        The (model's) dead time ``Dm`` [samples], ``>= 1``.

    Returns
    -------
    int or numpy.ndarray
        ``Dm - 1`` [samples]: a Python number for a scalar ``delay``, else an
        array of ``delay``'s shape and dtype.

    Notes
    -----
    With ``Dm = 1`` the rule gives 0, no prediction (nothing is in flight);
    the loop's controller keeps it. A caller that needs at least one step
    (a replay or a shift of a record by ``h``) takes ``max(default_horizon(d), 1)``
    explicitly, which differs from the rule for ``Dm = 1`` only.
    """
    out = np.asarray(delay) - 1
    return out.item() if out.ndim == 0 else out


def line_recursion(a1: ArrayLike, a2: ArrayLike, now: np.ndarray, prev: np.ndarray,
                   forcing: Callable[[int, np.ndarray], ArrayLike],
                   horizon: ArrayLike) -> np.ndarray:
    """Run ``c_{k+j} = a1 c_{k+j-1} + a2 c_{k+j-2} + f_{k+j-1}`` for ``j = 1 .. h``.

    Parameters
    ----------
    a1, a2 : float or numpy.ndarray
        Autoregressive coefficients [-], broadcasting against ``now`` (e.g.
        shape ``(lines, 1)``).
    now, prev : numpy.ndarray
        The state ``c_k`` and ``c_{k-1}`` [px or rad], same shape; the last axis
        holds the independent columns (robots, cases or samples).
    forcing : callable
        ``forcing(j, c)`` returns the input term of step ``j`` [px or rad],
        given ``c = c_{k+j-1}`` (the ``x`` and ``y`` lines need its heading).
    horizon : int or array_like of int
        Steps ``h`` [samples], ``>= 0``: one for all columns or one per column
        (shape ``(columns,)``).

    Returns
    -------
    numpy.ndarray
        ``c_{k+h}``, the shape of ``now`` (``now`` itself when ``h = 0`` everywhere).
    """
    h = np.asarray(horizon)
    last = int(h.max(initial=0))
    uniform = bool((h == last).all())
    out = None if uniform else np.array(now, dtype=float)
    for j in range(1, last + 1):
        now, prev = a1 * now + a2 * prev + forcing(j, now), now
        if not uniform:
            done = h == j
            out[..., done] = now[..., done]
    return now if uniform else out


def input_term(coefficients: Sequence[ArrayLike], inputs: Sequence[ArrayLike],
               theta: ArrayLike, outputs: Sequence[str]) -> np.ndarray:
    """The input term ``f`` of each line: ``(sum_i b_i u_i) factor(theta)``.

    Parameters
    ----------
    coefficients : sequence of array_like
        ``b_i`` of every line, one entry per input (``(b1, b2)`` for the
        wheels, ``(g,)`` for the single signal), each of shape ``(lines, 1)``
        [px or rad per command unit].
    inputs : sequence of array_like
        The inputs acting ``u_i``, one per entry of ``coefficients``, each of
        shape ``(columns,)`` [command units or u].
    theta : array_like
        Heading of the state the step starts from [rad], shape ``(columns,)``.
    outputs : sequence of str
        Name of each line (row): ``"x"`` is multiplied by ``cos(theta)``,
        ``"y"`` by ``sin(theta)``, ``"theta"`` by 1
        (:func:`paperlib.model.input_factor`).

    Returns
    -------
    numpy.ndarray
        Shape ``(lines, columns)`` [px or rad].
    """
    drive = coefficients[0] * inputs[0]
    for b, u in zip(coefficients[1:], inputs[1:], strict=True):
        drive = drive + b * u
    for row, c in enumerate(outputs):
        if c != "theta":
            drive[row] *= input_factor(c, theta)
    return drive


def channel_terms(model: RobotModel, weights: tuple[float, float] | None = None
                  ) -> tuple[float, float, float, int]:
    """Theta-line terms of a model in ``u`` units: ``(a1, a2, gain, delay)``.

    Parameters
    ----------
    model : paperlib.model.RobotModel
        The model whose theta line is taken.
    weights : tuple of float, optional
        ``(w1, w2)`` with ``u1 = w1 u``, ``u2 = w2 u`` [command units per u];
        default :meth:`~paperlib.model.RobotModel.theta_input_weights`.

    Returns
    -------
    tuple
        ``a1``, ``a2`` [-], ``gain = b1T w1 + b2T w2`` [rad per u] and the delay
        ``d`` [samples].
    """
    w1, w2 = model.theta_input_weights() if weights is None else weights
    a1, a2, b1, b2 = model.coefficients["theta"]
    return float(a1), float(a2), float(b1 * w1 + b2 * w2), int(model.delay)


def predictor_coefficients(a1: ArrayLike, a2: ArrayLike, gain: ArrayLike, delay: ArrayLike,
                           horizon: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed form of the recursive predictor of section 5 (theta line), per case.

    The ``horizon``-step prediction from ``theta_k, theta_{k-1}`` and the past
    inputs equals ``alpha theta_k + beta theta_{k-1} + sum_i c[:, i-1] u_{k-i}``.
    The coefficients are obtained by running :func:`line_recursion` on the
    coefficient vectors themselves (a loop over the steps, arrays over cases);
    a step that would need ``u_k`` or later uses ``u_{k-1}`` (last input held).

    Parameters
    ----------
    a1, a2 : array_like
        Theta-line autoregressive coefficients of the predictor's model [-].
    gain : array_like
        Channel gain ``g`` of the model [rad per u].
    delay : array_like of int
        The model's delay ``Dm`` [samples], >= 1.
    horizon : array_like of int
        Steps of prediction [samples], ``0 .. Dm``.

    Returns
    -------
    alpha, beta : numpy.ndarray
        Shape ``(N,)`` [-].
    c : numpy.ndarray
        Shape ``(N, L)`` with ``L = max(1, max(delay))`` [rad per u];
        ``c[:, i-1]`` multiplies ``u_{k-i}``.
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
    # coefficient vectors, one column per case: rows theta_k, theta_{k-1}, u_{k-1} .. u_{k-L}
    now = np.zeros((2 + length, n))
    prev = np.zeros((2 + length, n))
    now[0] = 1.0                          # "theta_{k+0}" = theta_k
    prev[1] = 1.0                         # "theta_{k-1}"
    cases = np.arange(n)

    def forcing(j, _state):
        """Input term of step ``j`` as a coefficient vector (one unit on ``u_{k+j-Dm}``).

        Parameters
        ----------
        j : int
            Step of the recursion [samples].
        _state : numpy.ndarray
            The coefficient vectors (unused: the theta line needs no heading factor).

        Returns
        -------
        numpy.ndarray, shape (2 + L, N)
            ``gain`` [rad per u] in the row of ``u_{max(k+j-Dm, k-1)}``, zero elsewhere.
        """
        lag = np.maximum(delay - j, 1)    # u_{k+j-Dm}, held at u_{k-1} when not yet known
        term = np.zeros((2 + length, n))
        term[1 + lag, cases] = gain
        return term

    final = line_recursion(a1, a2, now, prev, forcing, horizon)
    return final[0].copy(), final[1].copy(), np.ascontiguousarray(final[2:].T)
