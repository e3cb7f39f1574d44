"""A steady-state Kalman filter on the theta line of eq. (5): filtered heading for the predictor.

The paper's predictor restarts from the measured ``theta_k, theta_{k-1}``
every sample and extrapolates their difference over the horizon, which
multiplies white camera noise by ``hypot(alpha, beta)`` (2.6 for eq. 5 and
seven steps). The observer instead keeps the state ``x_k = (theta_k,
theta_{k-1})`` of the model's theta line,

    x_{k+1} = F x_k + G u_{k+1-D} + (w_k, 0),    y_k = theta_k + v_k,

and corrects it with the measurement by the constant Kalman gain of the
stationary filter (``scipy.linalg.solve_discrete_are``; the filter is the
textbook one, written here because it is four lines on top of the Riccati
solution). Its filtered ``(theta_k, theta_{k-1})`` replace the raw ones in
the predictor, so the prediction is the same recursion started from a
smoother state.

Units: ``theta`` [rad]; ``u`` [u, the input of eq. 6]; ``measurement_std``
and ``process_std`` [rad per sample].
"""

import numpy as np
from scipy import linalg

from .controller import InputHistory, channel_terms
from .model import RobotModel

__all__ = ["ThetaObserver", "steady_state_gain"]


def steady_state_gain(a1, a2, measurement_std, process_std):
    """Kalman gain ``(k_theta, k_prev)`` of the stationary filter of the theta line.

    Parameters
    ----------
    a1, a2 : float
        Theta-line coefficients.
    measurement_std : float
        Camera noise on the heading [rad].
    process_std : float
        Standard deviation of the unknown push on the heading per sample
        [rad] (what the model does not know: loads, friction, model error).

    Returns
    -------
    numpy.ndarray
        Shape ``(2,)``: the correction of ``theta_k`` and of ``theta_{k-1}``
        per rad of innovation.
    """
    if not (np.isfinite(measurement_std) and measurement_std > 0):
        raise ValueError(f"measurement_std must be a positive noise in rad, got "
                         f"{measurement_std!r}.")
    if not (np.isfinite(process_std) and process_std > 0):
        raise ValueError(f"process_std must be a positive push in rad per sample, got "
                         f"{process_std!r}.")
    F = np.array([[a1, a2], [1.0, 0.0]])
    H = np.array([[1.0, 0.0]])
    Q = np.diag([process_std ** 2, 1e-12 * process_std ** 2])
    R = np.array([[measurement_std ** 2]])
    P = linalg.solve_discrete_are(F.T, H.T, Q, R)      # prior covariance
    return (P @ H.T / (H @ P @ H.T + R)).ravel()


class ThetaObserver:
    """Steady-state Kalman filter of the theta line, one sample at a time.

    Parameters
    ----------
    model : RobotModel
        The controller's model (eq. 5): its theta line and delay ``D``.
    measurement_std : float
        Camera noise on the heading [rad] (0.02 for the robot's camera).
    process_std : float
        Unknown push per sample [rad]; smaller trusts the model more.

    Notes
    -----
    Call :meth:`update` with each measurement, then :meth:`push` with the
    command sent at that sample. :meth:`predict` gives the ``h``-step
    prediction from the filtered state.
    """

    def __init__(self, model, measurement_std=0.02, process_std=0.002):
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        self.a1, self.a2, self.gain, self.delay = channel_terms(model)
        self.kalman_gain = steady_state_gain(self.a1, self.a2, measurement_std, process_std)
        self.reset()

    def reset(self, theta=None):
        """Forget the past; the first :meth:`update` starts the state at its measurement."""
        self._x = None if theta is None else np.array([float(theta), float(theta)])
        self._inputs = InputHistory(self.delay, 1)

    def update(self, measurement):
        """Correct the state with ``theta_k`` measured; return the filtered ``theta_k`` [rad]."""
        y = float(measurement)
        if self._x is None:
            self._x = np.array([y, y])
        else:
            u = float(self._inputs.lag(self.delay)[0])         # the command acting now
            prior = np.array([self.a1 * self._x[0] + self.a2 * self._x[1] + self.gain * u,
                              self._x[0]])
            self._x = prior + self.kalman_gain * (y - prior[0])
        return float(self._x[0])

    @property
    def state(self):
        """The filtered ``(theta_k, theta_{k-1})`` [rad]."""
        return tuple(self._x)

    def push(self, u):
        """Record the command ``u_k`` sent at this sample [u]."""
        self._inputs.push(np.array([float(u)]))

    def predict(self, horizon):
        """The ``horizon``-step prediction from the filtered state with the inputs already sent."""
        t1, t2 = self._x
        for j in range(1, int(horizon) + 1):
            lag = self.delay - j
            u = float(self._inputs.lag(lag)[0]) if lag >= 1 else float(self._inputs.lag(1)[0])
            t1, t2 = self.a1 * t1 + self.a2 * t2 + self.gain * u, t1
        return t1
