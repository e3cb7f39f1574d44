"""The steady-state Kalman filter on the lines of eq. (4), and its noise levels.

:class:`ObserverPredictor` replaces the measured state of the recursive
predictor by the estimate of a steady-state Kalman filter on the same lines
(gain from :func:`steady_state_gain`), then runs the same recursion. On
noiseless data from the model it gives the paper's prediction exactly; with
camera noise it trades a little lag for much less noise. It is the one
filter of the package: one call pattern (:meth:`~ObserverPredictor.update`
with the measurement and the command sent at the previous sample, then
:meth:`~ObserverPredictor.predict`), a batch method beside it
(:meth:`~ObserverPredictor.batch_filter`), for ``n`` robots, the outputs
``("x", "y", "theta")`` or ``("theta",)``, and the wheel commands or the
single signal ``u`` of eq. (6) as input.

:class:`ThetaObserver` adapts it to the orientation loop of section 6 (the
theta line in the signal ``u``, over ``N`` cases), with the loop's protocol
``update(theta)``, ``predict(horizon)``, ``push(u)``: what
:func:`paperlib.orientation.runners.closed_loop` takes as ``observer=`` and
:func:`paperlib.orientation.fleet_runner.fleet_closed_loop` runs.

The noise levels: :func:`camera_noise_std` (the camera's, from the robot's
parameters) and :func:`equation_noise_std` (the model's, from a record).
"""

from collections.abc import Mapping

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import lazy
from ..datasets.schema import validate_data
from ..model import OUTPUTS, PAPER_MODEL, RobotModel
from ..robot import DEFAULT_PARAMS, RobotParams
from .kstep import channel_terms
from .recursive import RecursivePredictor

__all__ = ["PROCESS_STD", "ObserverPredictor", "ThetaObserver", "camera_noise_std",
           "equation_noise_std", "steady_state_gain"]

#: Default process noise of the orientation loop's filter (:class:`ThetaObserver`): the
#: unknown push on the heading per sample [rad per sample]; smaller trusts the model more.
PROCESS_STD = 0.002


def camera_noise_std(params: RobotParams = DEFAULT_PARAMS) -> dict[str, float]:
    """Standard deviation of the camera's measurement error per output.

    Position: the Gaussian noise of the vision system plus the rounding to
    whole pixels (uniform, variance 1/12 px^2); heading: its Gaussian noise.

    Parameters
    ----------
    params : paperlib.robot.RobotParams
        The robot's camera (``position_noise_px`` [px], ``heading_noise_rad`` [rad]).

    Returns
    -------
    dict
        ``{"x": px, "y": px, "theta": rad}``.
    """
    position = float(np.sqrt(params.position_noise_px ** 2 + 1.0 / 12.0))
    return {"x": position, "y": position, "theta": float(params.heading_noise_rad)}


def equation_noise_std(model: RobotModel, data: pd.DataFrame,
                       measurement_std: Mapping[str, float]) -> dict[str, float]:
    """Process-noise level of each line by covariance matching on a record.

    The one-step equation error of a line on measured data is
    ``e_k = w_k + v_k - a1 v_{k-1} - a2 v_{k-2}`` with ``w`` the model's own
    error and ``v`` the white camera noise, so
    ``var(e) = q^2 + (1 + a1^2 + a2^2) r^2``; this returns
    ``q = sqrt(max(var(e) - (1 + a1^2 + a2^2) r^2, 0))``.

    Parameters
    ----------
    model : RobotModel
        The lines (``a1, a2``) and the one-step prediction.
    data : pandas.DataFrame
        A record in the data schema (``t, u1, u2, x, y, theta``).
    measurement_std : dict
        ``r`` of each output [px or rad] (:func:`camera_noise_std`).

    Returns
    -------
    dict
        ``q`` of each output [px or rad per sample].
    """
    clean = validate_data(data, min_samples=model.delay + 10)
    one = model.predict(clean, 1)
    out = {}
    for c in OUTPUTS:
        residual = (clean[c] - one[c]).dropna().to_numpy()
        a1, a2 = model.coefficients.loc[["a1", "a2"], c]
        var = float(np.var(residual)) - (1 + a1 ** 2 + a2 ** 2) * measurement_std[c] ** 2
        out[c] = float(np.sqrt(max(var, 0.0)))
    return out


def steady_state_gain(a1: float, a2: float, process_std: float,
                      measurement_std: float) -> np.ndarray:
    """Kalman gain of one line of eq. (4) in steady state (filter form).

    The model is ``s_{k+1} = A s_k + [1, 0]^T (f_k + w_k)``,
    ``z_k = [1, 0] s_k + v_k`` with ``var(w) = process_std^2`` and
    ``var(v) = measurement_std^2``. The a-priori covariance ``P`` solves the
    discrete algebraic Riccati equation (:func:`scipy.linalg.solve_discrete_are`);
    the measurement update ``s <- s + M (z - [1, 0] s)`` uses
    ``M = P C^T / (C P C^T + r^2)``.

    Parameters
    ----------
    a1, a2 : float
        Autoregressive coefficients of the line [-].
    process_std : float
        Standard deviation of the equation error ``w`` [px or rad per sample], > 0.
    measurement_std : float
        Standard deviation of the camera error ``v`` [px or rad], > 0.

    Returns
    -------
    numpy.ndarray
        ``M``, shape ``(2,)`` [-]: the corrections of ``c_k`` and ``c_{k-1}`` per
        unit of innovation.
    """
    if not (np.isfinite(process_std) and process_std > 0):
        raise ValueError(f"process_std must be a positive number, got {process_std!r}; a "
                         "filter that trusts the model completely never follows the robot.")
    if not (np.isfinite(measurement_std) and measurement_std > 0):
        raise ValueError(f"measurement_std must be a positive number, got {measurement_std!r}; "
                         "with a perfect camera use RecursivePredictor.")
    A = np.array([[a1, a2], [1.0, 0.0]])
    C = np.array([[1.0, 0.0]])
    Q = np.array([[process_std ** 2, 0.0], [0.0, 0.0]])
    R = np.array([[measurement_std ** 2]])
    P = lazy.scipy_linalg().solve_discrete_are(A.T, C.T, Q, R)
    return (P @ C.T / (C @ P @ C.T + R)).ravel()


class ObserverPredictor(RecursivePredictor):
    """Steady-state Kalman filter on the lines of eq. (4), then the recursion of section 5.

    Each line's state ``[c_k, c_{k-1}]`` is estimated by a time update with
    the model (the input term with ``cos``/``sin`` of the *estimated*
    heading) and a measurement update with the constant gain of
    :func:`steady_state_gain`; :meth:`predict` then runs the paper's
    recursion from the estimate instead of from the raw measurements.
    Per sample: :meth:`update` with the measurement and the inputs sent at
    the previous sample, then :meth:`predict`; :meth:`batch_filter` runs the
    updates of a whole record.

    Parameters
    ----------
    model : RobotModel
        The lines (eq. 5 by default).
    n : int
        Number of robots.
    outputs : tuple of str
        ``("x", "y", "theta")`` or ``("theta",)``.
    horizon : int or array_like of int, optional
        Default steps of :meth:`predict` [samples]; ``d - 1`` when omitted.
    measurement_std : dict, optional
        Camera error per output [px, rad]; default :func:`camera_noise_std`
        of the default robot.
    process_std : dict, optional
        Model (equation) error per output [px or rad per sample]; default equal
        to ``measurement_std``. :func:`equation_noise_std` estimates it from a record.
    delay : int or array_like of int, optional
        Dead time of each robot [samples]; default the model's.
    filtered : array_like of bool, optional
        Which robots are filtered (default all); the others get the paper's
        predictor (gain ``[1, 0]``), so both schemes can share one batch.
    single_input : bool
        The input is the signal ``u`` of eq. (6) [u] instead of the wheel pair
        (``outputs=("theta",)`` only), as in :class:`RecursivePredictor`.

    Attributes
    ----------
    gains : dict
        ``M`` of each output, shape ``(2,)`` [-].
    """

    def __init__(self, model: RobotModel = PAPER_MODEL, n: int = 1,
                 outputs: tuple[str, ...] = OUTPUTS, horizon: ArrayLike | None = None,
                 measurement_std: Mapping[str, float] | None = None,
                 process_std: Mapping[str, float] | None = None,
                 delay: ArrayLike | None = None, filtered: ArrayLike | None = None, *,
                 single_input: bool = False) -> None:
        super().__init__(model, n, outputs, horizon, delay, single_input=single_input)
        r = camera_noise_std() if measurement_std is None else _per_output(measurement_std,
                                                                           "measurement_std")
        q = dict(r) if process_std is None else _per_output(process_std, "process_std")
        missing = [c for c in self.outputs if c not in r or c not in q]
        if missing:
            raise ValueError(f"measurement_std and process_std need a value for {missing}.")
        self.measurement_std = {c: float(r[c]) for c in self.outputs}
        self.process_std = {c: float(q[c]) for c in self.outputs}
        self.gains = {c: steady_state_gain(*model.coefficients.loc[["a1", "a2"], c],
                                           self.process_std[c], self.measurement_std[c])
                      for c in self.outputs}
        filtered = np.ones(self.n, dtype=bool) if filtered is None \
            else np.broadcast_to(np.asarray(filtered, dtype=bool), (self.n,))
        gain = np.array([self.gains[c] for c in self.outputs]).T[:, :, None]    # (2, m, 1)
        self._gain = np.where(filtered, gain, self._gain)
        self._raw = ~filtered


def _per_output(values, name):
    """``{output: std}`` from a mapping; anything else is refused with the expected form."""
    if not isinstance(values, Mapping):
        raise ValueError(f"{name} must be a dict {{output: std}} (px for x and y, rad for "
                         f"theta), e.g. camera_noise_std(); got {values!r}.")
    return dict(values)


class ThetaObserver:
    """The filter of the theta line for the orientation loop, ``N`` cases at once, in ``u``.

    A thin adapter of :class:`ObserverPredictor` (``outputs=("theta",)``,
    ``single_input=True``) to the loop's protocol: per sample, :meth:`update`
    with the measured headings, :meth:`predict`, then :meth:`push` with the
    commands sent. Elementwise over the cases: case ``i`` gives the same
    numbers, bit for bit, as a one-case observer fed case ``i``'s
    measurements and commands.

    Parameters
    ----------
    model : RobotModel
        The controller's model (eq. 5): its theta line and delay ``D`` [samples].
    n_cases : int
        Number of cases filtered at once.
    measurement_std : float, optional
        Camera noise on the heading [rad]; default the robot's
        (``DEFAULT_PARAMS.heading_noise_rad``, via :func:`camera_noise_std`).
    process_std : float
        Unknown push per sample [rad per sample]; smaller trusts the model more
        (default :data:`PROCESS_STD`).

    Attributes
    ----------
    filter : ObserverPredictor
        The filter adapted.
    a1, a2, gain, delay
        The theta line in ``u`` (:func:`paperlib.prediction.channel_terms`).
    kalman_gain : numpy.ndarray
        ``M``, shape ``(2,)`` [-].
    """

    def __init__(self, model: RobotModel, n_cases: int = 1, measurement_std: float | None = None,
                 process_std: float = PROCESS_STD) -> None:
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        if isinstance(n_cases, bool) or int(n_cases) != n_cases or n_cases < 1:
            raise ValueError(f"n_cases must be a whole number >= 1, got {n_cases!r}.")
        self.n_cases = int(n_cases)
        r = camera_noise_std()["theta"] if measurement_std is None else measurement_std
        self.a1, self.a2, self.gain, self.delay = channel_terms(model)
        self.filter = ObserverPredictor(model, self.n_cases, ("theta",),
                                        measurement_std={"theta": r},
                                        process_std={"theta": process_std}, single_input=True)
        self.kalman_gain = self.filter.gains["theta"]
        self.reset()

    def _cases(self, values):
        return np.array(np.broadcast_to(np.asarray(values, dtype=float), (self.n_cases,)))

    def reset(self, theta: ArrayLike | None = None) -> None:
        """Forget the past; without ``theta`` [rad] the first :meth:`update` starts the state.

        Parameters
        ----------
        theta : array_like, optional
            Heading of every case at rest [rad], a scalar or shape ``(N,)``.
        """
        self.filter.reset(None if theta is None else self._cases(theta))
        self._sent = np.zeros(self.n_cases)        # at rest: no command sent before sample 0

    def update(self, measurement: ArrayLike) -> np.ndarray:
        """Correct the state with the measured ``theta_k``; return the filtered one.

        Parameters
        ----------
        measurement : array_like
            ``theta_k`` as measured [rad], a scalar or shape ``(N,)``.

        Returns
        -------
        numpy.ndarray
            The filtered ``theta_k`` [rad], shape ``(N,)``.
        """
        return self.filter.update(self._cases(measurement), self._sent)[:, 0]

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The filtered ``(theta_k, theta_{k-1})`` [rad], each shape ``(N,)``."""
        now, prev = self.filter.state
        return now[:, 0], prev[:, 0]

    def push(self, u: ArrayLike) -> None:
        """Record the commands ``u_k`` sent at this sample [u], a scalar or shape ``(N,)``.

        Parameters
        ----------
        u : array_like
            The single-input command ``u_k`` of every case [u], scalar or shape ``(N,)``;
            replaces the one recorded before.
        """
        self._sent = self._cases(u)

    def predict(self, horizon: ArrayLike) -> np.ndarray:
        """The ``horizon``-step prediction from the filtered state with the inputs already sent.

        Parameters
        ----------
        horizon : int or array_like of int
            Steps ahead [samples], one for all or one per case; steps past
            ``D - 1`` hold the last command sent, and 0 is the filtered heading.

        Returns
        -------
        numpy.ndarray
            Shape ``(N,)`` [rad].
        """
        h = np.broadcast_to(np.asarray(horizon), (self.n_cases,))
        if (h != np.round(h)).any():
            raise ValueError(f"horizon must be a whole number of samples, got {horizon!r}.")
        h = h.astype(int)
        now = self.filter.state[0][:, 0]
        if (h < 1).all():
            return now
        return np.where(h < 1, now, self.filter.predict(np.maximum(h, 1))[:, 0])
