"""Online d-step prediction of the robot's outputs: the paper's recursion and an observer.

Both predictors here run *online*, one control sample at a time, for ``n``
robots at once, on the lines of eq. (4) with the coefficients of a
:class:`paperlib.model.RobotModel` (eq. 5 by default). For each output
``c`` (``x``, ``y`` or ``theta``) the line is a second-order system with a
known input::

    s_{k+1} = A s_k + [1, 0]^T f_k,   A = [[a1, a2], [1, 0]],   s_k = [c_k, c_{k-1}]
    f_k     = (b1 u1_{k+1-d} + b2 u2_{k+1-d}) * factor_k

where ``factor_k`` is ``cos(theta_k)`` for ``x``, ``sin(theta_k)`` for ``y``
and 1 for ``theta``. Time line of one control sample ``k``: the measurement
``z_k`` arrives, :meth:`RecursivePredictor.update` takes it with the command
pair sent at sample ``k - 1``; :meth:`RecursivePredictor.predict` returns the
outputs ``h`` samples later using only inputs already sent; the controller
then computes ``u_k`` from the prediction.

* :class:`RecursivePredictor` is the predictor of section 5 (Fig. 8): the
  state is the last two measurements ``[z_k, z_{k-1}]``, so the recursion
  restarts from the camera every sample and extrapolates the measured
  velocity, which amplifies the camera noise (about 2.6 times on the theta
  line for ``h = 7``).
* :class:`ObserverPredictor` replaces the measured state by the estimate of
  a steady-state Kalman filter on the same lines (gain from
  :func:`steady_state_gain`), then runs the same recursion. On noiseless data
  from the model it gives the paper's prediction exactly; with camera noise
  it trades a little lag for much less noise.

Both serve a position loop (``outputs=("x", "y", "theta")``) and the
orientation loop alone (``outputs=("theta",)``); :class:`ThetaObserverBatch` is the
same filter written for the single-signal orientation loop of section 6, over
many cases at once, and :class:`ThetaObserver` its one-case form.
"""

import numpy as np
import scipy.linalg

from ..datasets.schema import validate_data
from ..model import OUTPUTS, PAPER_MODEL, RobotModel
from ..orientation.controller import InputHistory, channel_terms
from ..robot import DEFAULT_PARAMS

__all__ = ["ObserverPredictor", "RecursivePredictor", "ThetaObserver", "ThetaObserverBatch",
           "camera_noise_std", "equation_noise_std", "noise_gain", "predict_record",
           "steady_state_gain"]


def camera_noise_std(params=DEFAULT_PARAMS):
    """Standard deviation of the camera's measurement error per output.

    Position: the Gaussian noise of the vision system plus the rounding to
    whole pixels (uniform, variance 1/12 px^2); heading: its Gaussian noise.

    Parameters
    ----------
    params : paperlib.robot.RobotParams

    Returns
    -------
    dict
        ``{"x": px, "y": px, "theta": rad}``.
    """
    position = float(np.sqrt(params.position_noise_px ** 2 + 1.0 / 12.0))
    return {"x": position, "y": position, "theta": float(params.heading_noise_rad)}


def equation_noise_std(model, data, measurement_std):
    """Process-noise level of each line by covariance matching on a record.

    The one-step equation error of a line on measured data is
    ``e_k = w_k + v_k - a1 v_{k-1} - a2 v_{k-2}`` with ``w`` the model's own
    error and ``v`` the white camera noise, so
    ``var(e) = q^2 + (1 + a1^2 + a2^2) r^2``; this returns
    ``q = sqrt(max(var(e) - (1 + a1^2 + a2^2) r^2, 0))``.

    Parameters
    ----------
    model : RobotModel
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
    residual = data_one_step_error(model, clean)
    out = {}
    for c in OUTPUTS:
        a1, a2 = model.coefficients.loc[["a1", "a2"], c]
        var = float(np.var(residual[c])) - (1 + a1 ** 2 + a2 ** 2) * measurement_std[c] ** 2
        out[c] = float(np.sqrt(max(var, 0.0)))
    return out


def data_one_step_error(model, data):
    """One-step equation errors of each line on a record (measured minus predicted)."""
    one = model.predict(data, 1)
    return {c: (data[c] - one[c]).dropna().to_numpy() for c in OUTPUTS}


def steady_state_gain(a1, a2, process_std, measurement_std):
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
        Autoregressive coefficients of the line.
    process_std : float
        Standard deviation of the equation error ``w`` [px or rad per sample], > 0.
    measurement_std : float
        Standard deviation of the camera error ``v`` [px or rad], > 0.

    Returns
    -------
    numpy.ndarray
        ``M``, shape ``(2,)``: the corrections of ``c_k`` and ``c_{k-1}`` per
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
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    return (P @ C.T / (C @ P @ C.T + R)).ravel()


class RecursivePredictor:
    """The recursive d-step predictor of section 5, online, for ``n`` robots.

    Parameters
    ----------
    model : RobotModel
        The lines used (eq. 5 by default); its delay ``d`` [samples] fixes
        which past inputs act.
    n : int
        Number of robots predicted at once.
    outputs : tuple of str
        Outputs predicted, in order: ``("x", "y", "theta")`` or ``("theta",)``
        (the ``x`` and ``y`` lines need ``theta``).
    horizon : int or array_like of int, optional
        Default steps of :meth:`predict` [samples], one for all or one per
        robot; ``d - 1`` when omitted (at least 1), the last step whose inputs
        have all been sent.
    delay : int or array_like of int, optional
        Dead time of each robot [samples], default the model's: robots with
        different dead times can share one predictor.

    Notes
    -----
    A prediction further than ``d - 1`` steps would need the command being
    computed; those steps hold the last command sent (as the orientation
    loop's predictor does). In state-space terms this predictor is the
    observer of :class:`ObserverPredictor` with the gain ``M = [1, 0]``: it
    takes the measurement as the output and the previous measurement as the
    output one sample back, trusting the camera completely.
    """

    def __init__(self, model=PAPER_MODEL, n=1, outputs=OUTPUTS, horizon=None, delay=None):
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        outputs = tuple(outputs)
        if not outputs or set(outputs) - set(OUTPUTS) or len(set(outputs)) != len(outputs):
            raise ValueError(f"outputs must be distinct names among {list(OUTPUTS)}, "
                             f"got {outputs!r}.")
        if "theta" not in outputs:
            raise ValueError("the x and y lines are driven through cos/sin of theta; include "
                             "'theta' in outputs.")
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ValueError(f"n must be a whole number of robots >= 1, got {n!r}.")
        self.model = model
        self.n = int(n)
        self.outputs = outputs
        self.delay = self._per_robot(model.delay if delay is None else delay, "delay")
        default = np.maximum(self.delay - 1, 1)
        self.horizon = default if horizon is None else self._per_robot(horizon, "horizon")
        self._length = int(self.delay.max())
        coef = model.coefficients[list(outputs)]
        self._a1 = coef.loc["a1"].to_numpy()[:, None]
        self._a2 = coef.loc["a2"].to_numpy()[:, None]
        self._b1 = coef.loc["b1"].to_numpy()[:, None]
        self._b2 = coef.loc["b2"].to_numpy()[:, None]
        self._theta_row = outputs.index("theta")
        self._cos_rows = [i for i, c in enumerate(outputs) if c == "x"]
        self._sin_rows = [i for i, c in enumerate(outputs) if c == "y"]
        self._same_delay = bool((self.delay == self.delay[0]).all())
        self._robots = np.arange(self.n)
        # measurement-update gain of every line and robot: [1, 0] is the paper's predictor
        self._gain = np.zeros((2, len(outputs), self.n))
        self._gain[0] = 1.0
        self._raw = np.ones(self.n, dtype=bool)
        self.reset()

    def _per_robot(self, value, name):
        v = np.broadcast_to(np.asarray(value), (self.n,))
        if v.dtype == bool or (v != np.round(v)).any() or (v < 1).any():
            raise ValueError(f"{name} must be a whole number of samples >= 1 (one value or one "
                             f"per robot), got {value!r}.")
        return v.astype(int)

    # -------------------------------------------------------------------- public
    def reset(self, measurement=None):
        """Start again: every robot at rest at ``measurement``, no input sent yet.

        Parameters
        ----------
        measurement : array_like, optional
            Shape ``(n, len(outputs))`` or ``(len(outputs),)``: the first
            measurement [px, rad]. Without it the predictor waits for the first
            :meth:`update` and starts from that.
        """
        # inputs sent, oldest first: row r holds (u1, u2) of sample k - L + r (zeros: at rest)
        self._inputs = np.zeros((self._length, 2, self.n))
        self._started = False
        if measurement is not None:
            z = self._measurement(measurement)
            self._now, self._prev = z.copy(), z.copy()
            self._started = True

    def update(self, measurement, inputs):
        """Take the measurement of this sample and the commands sent at the previous one.

        Parameters
        ----------
        measurement : array_like
            Shape ``(n, len(outputs))`` (or ``(len(outputs),)`` for one robot, or
            ``(n,)`` for theta alone): ``x, y`` [px], ``theta`` [rad, unwrapped]
            of sample ``k``.
        inputs : array_like
            ``(u1, u2)`` sent at sample ``k - 1`` [command units], each a scalar
            or shape ``(n,)``; shape ``(n, 2)`` also accepted (for ``n != 2``).

        Returns
        -------
        numpy.ndarray
            The estimate of the outputs at sample ``k``, shape ``(n, len(outputs))``
            (the measurement itself for the paper's predictor).
        """
        z = self._measurement(measurement)
        u = self._input_pair(inputs)
        self._inputs = np.concatenate([self._inputs[1:], u[None]], axis=0)
        if not self._started:
            self._now, self._prev = z.copy(), z.copy()
            self._started = True
        else:
            self._correct(z)
        return self._now.T.copy()

    def predict(self, horizon=None):
        """Outputs ``horizon`` samples after the last measurement, from the inputs already sent.

        Parameters
        ----------
        horizon : int or array_like of int, optional
            Steps ahead [samples], >= 1, one for all or one per robot; the
            predictor's ``horizon`` by default.

        Returns
        -------
        numpy.ndarray
            Shape ``(n, len(outputs))`` [px, rad].
        """
        if not self._started:
            raise ValueError("predict() before any measurement: call reset(measurement) or "
                             "update(measurement, inputs) first.")
        h = self.horizon if horizon is None else self._per_robot(horizon, "horizon")
        last = int(h.max())
        uniform = bool((h == last).all())
        now, prev = self._now, self._prev
        out = None if uniform else now.copy()
        for j in range(1, last + 1):
            now, prev = self._line_step(now, prev, self._sent(j)), now
            if not uniform:
                done = h == j
                out[:, done] = now[:, done]
        return (now if uniform else out).T.copy()

    # ------------------------------------------------------------------ internals
    def _sent(self, j):
        """``(u1, u2)`` acting on sample ``k + j``: sent at ``k + j - d`` (or the last one sent)."""
        if self._same_delay:
            return self._inputs[min(self._length - self.delay[0] + j, self._length - 1)]
        rows = np.minimum(self._length - self.delay + j, self._length - 1)
        return self._inputs[rows, :, self._robots].T

    def _line_step(self, now, prev, u):
        """One step of every line: ``a1 c_k + a2 c_{k-1} + (b1 u1 + b2 u2) factor(theta_k)``."""
        drive = self._b1 * u[0] + self._b2 * u[1]
        theta = now[self._theta_row]
        for row in self._cos_rows:
            drive[row] *= np.cos(theta)
        for row in self._sin_rows:
            drive[row] *= np.sin(theta)
        return self._a1 * now + self._a2 * prev + drive

    def _correct(self, z):
        """Measurement update; for the paper's predictor the state is the last two measurements."""
        if self._raw.all():
            self._prev, self._now = self._now, z
            return
        # time update: the input that reaches sample k was sent at k - d
        predicted = self._line_step(self._now, self._prev, self._sent(0))
        innovation = z - predicted
        prev = self._now + self._gain[1] * innovation
        now = predicted + self._gain[0] * innovation
        # robots with the paper's predictor take the measurement exactly
        self._prev = np.where(self._raw, self._now, prev)
        self._now = np.where(self._raw, z, now)

    def _measurement(self, measurement):
        z = np.asarray(measurement, dtype=float)
        m = len(self.outputs)
        if z.ndim == 1 and self.n == 1 and z.shape == (m,):
            z = z[None, :]
        elif z.ndim == 1 and m == 1 and z.shape == (self.n,):
            z = z[:, None]
        elif z.ndim == 0 and m == 1 and self.n == 1:
            z = z.reshape(1, 1)
        if z.shape != (self.n, m):
            raise ValueError(f"measurement must have shape ({self.n}, {m}) for outputs "
                             f"{list(self.outputs)}, got {np.shape(measurement)}.")
        if not np.isfinite(z).all():
            raise ValueError("measurement contains NaN or inf; pass the last valid frame.")
        return z.T.copy()                         # rows = outputs

    def _input_pair(self, inputs):
        u = np.asarray(inputs, dtype=float)
        if u.shape == (self.n, 2) and self.n != 2:
            u = u.T
        if u.shape == (2,):
            u = np.broadcast_to(u[:, None], (2, self.n))
        if u.shape != (2, self.n):
            raise ValueError(f"inputs must be the pair (u1, u2) sent at the previous sample, "
                             f"each a scalar or shape ({self.n},); got shape "
                             f"{np.shape(inputs)}.")
        if not np.isfinite(u).all():
            raise ValueError("inputs contain NaN or inf; pass the commands actually sent.")
        return np.array(u)


class ObserverPredictor(RecursivePredictor):
    """Steady-state Kalman filter on the lines of eq. (4), then the recursion of section 5.

    Each line's state ``[c_k, c_{k-1}]`` is estimated by a time update with
    the model (the input term with ``cos``/``sin`` of the *estimated*
    heading) and a measurement update with the constant gain of
    :func:`steady_state_gain`; :meth:`predict` then runs the paper's
    recursion from the estimate instead of from the raw measurements.

    Parameters
    ----------
    model : RobotModel
        The lines (eq. 5 by default).
    n : int
        Number of robots.
    outputs : tuple of str
        ``("x", "y", "theta")`` or ``("theta",)``.
    horizon : int or array_like of int, optional
        Default steps of :meth:`predict`; ``d - 1`` when omitted.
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

    Attributes
    ----------
    gains : dict
        ``M`` of each output, shape ``(2,)``.
    """

    def __init__(self, model=PAPER_MODEL, n=1, outputs=OUTPUTS, horizon=None,
                 measurement_std=None, process_std=None, delay=None, filtered=None):
        super().__init__(model, n, outputs, horizon, delay)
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
    from collections.abc import Mapping

    if not isinstance(values, Mapping):
        raise ValueError(f"{name} must be a dict {{output: std}} (px for x and y, rad for "
                         f"theta), e.g. camera_noise_std(); got {values!r}.")
    return dict(values)


def predict_record(predictor, data, horizon=None):
    """Run an online predictor over a recorded experiment, as the loop would have.

    Row ``k`` of the result holds the prediction of sample ``k`` made at
    sample ``k - horizon`` (the alignment of :meth:`paperlib.model.RobotModel.predict`).

    Parameters
    ----------
    predictor : RecursivePredictor
        A one-robot predictor (``n = 1``) with ``theta`` among its outputs; it is reset.
    data : pandas.DataFrame
        A record in the data schema; ``u1, u2`` in row ``k`` are the commands
        sent at sample ``k``.
    horizon : int, optional
        Steps ahead; the predictor's default when omitted.

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` and the predictor's outputs, index of ``data``; the first
        ``horizon`` rows are NaN.
    """
    import pandas as pd

    if predictor.n != 1:
        raise ValueError("predict_record needs a one-robot predictor (n=1).")
    h = int((predictor.horizon if horizon is None else predictor._per_robot(horizon, "horizon"))[0])
    clean = validate_data(data, min_samples=h + 2)
    z = clean[list(predictor.outputs)].to_numpy()
    u = clean[["u1", "u2"]].to_numpy()
    out = np.full((len(clean), len(predictor.outputs)), np.nan)
    predictor.reset(z[0])
    out_rows = len(clean) - h
    if out_rows > 0:
        # the filter runs sample by sample; the h-step predictions from its states do not feed
        # back, so they run once for all samples (the same line steps as predict(), one
        # column per sample instead of one call per sample)
        now = np.empty((len(predictor.outputs), out_rows))
        prev = np.empty_like(now)
        now[:, 0], prev[:, 0] = predictor._now[:, 0], predictor._prev[:, 0]
        for k in range(1, out_rows):
            predictor.update(z[k], u[k - 1])
            now[:, k], prev[:, k] = predictor._now[:, 0], predictor._prev[:, 0]
        out[h:h + out_rows] = _predict_columns(predictor, now, prev, u, h).T
    result = pd.DataFrame(out, index=data.index, columns=list(predictor.outputs))
    result.insert(0, "t", clean["t"].to_numpy())
    return result


def _predict_columns(predictor, now, prev, u, h):
    """:meth:`RecursivePredictor.predict` ``(h)`` from the state of each sample ``k`` at once.

    ``now``, ``prev``: ``(outputs, K)`` states after the update of sample ``k``;
    ``u``: ``(>= K, 2)`` commands, row ``s`` sent at sample ``s``. Step ``j``
    uses the command sent at ``k + j - d``, or the last one sent (``k - 1``),
    zero before the start, as :meth:`RecursivePredictor._sent` does.
    """
    k = np.arange(now.shape[1])
    d = int(predictor.delay[0])
    for j in range(1, h + 1):
        rows = np.minimum(k - d + j, k - 1)
        sent = np.where(rows >= 0, u[np.maximum(rows, 0)].T, 0.0)
        now, prev = predictor._line_step(now, prev, sent), now
    return now


def noise_gain(predictor, horizon=None, samples=4000, seed=0):
    """How much white camera noise the prediction carries, per unit of noise.

    The robot at rest (no input), each output measured with independent
    unit white noise; the returned ratio is the standard deviation of the
    ``horizon``-step prediction over that of the noise. For the paper's
    predictor on the theta line it is ``sqrt(alpha^2 + beta^2)`` of its
    closed form (2.60 for ``h = 7``).

    Parameters
    ----------
    predictor : RecursivePredictor
        A one-robot predictor (it is reset).
    horizon : int, optional
        Steps ahead; the predictor's default when omitted.
    samples : int
        Length of the noise record.
    seed : int
        Seed of the noise.

    Returns
    -------
    dict
        Ratio per output [-].
    """
    import pandas as pd

    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((samples, 3))
    data = pd.DataFrame({"t": np.arange(samples) * predictor.model.dt, "u1": 0.0, "u2": 0.0,
                         "x": noise[:, 0], "y": noise[:, 1], "theta": noise[:, 2]})
    pred = predict_record(predictor, data, horizon)
    skip = 200                                     # let the filter forget its start
    return {c: float(np.std(pred[c].to_numpy()[skip:]) / np.std(data[c].to_numpy()[skip:]))
            for c in predictor.outputs}


class ThetaObserverBatch:
    """Steady-state Kalman filter of the theta line for ``N`` cases at once, in the signal ``u``.

    The orientation loop of section 6 drives the heading with the single signal
    ``u`` of eq. (6); this is :class:`ObserverPredictor` with ``outputs=("theta",)``
    written for that loop (the input ``u`` instead of the wheel pair), with the
    gain of :func:`steady_state_gain`, elementwise over the cases: case ``i``
    gives the same numbers, bit for bit, as a :class:`ThetaObserver` fed case
    ``i``'s measurements and commands.

    Parameters
    ----------
    model : RobotModel
        The controller's model (eq. 5): its theta line and delay ``D`` [samples].
    n_cases : int
        Number of cases filtered at once.
    measurement_std : float
        Camera noise on the heading [rad] (0.02 for the robot's camera).
    process_std : float
        Unknown push per sample [rad]; smaller trusts the model more.

    Notes
    -----
    Per sample: :meth:`update` with the measurements, :meth:`predict`, then
    :meth:`push` with the commands sent.
    """

    def __init__(self, model, n_cases=1, measurement_std=0.02, process_std=0.002):
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        if isinstance(n_cases, bool) or int(n_cases) != n_cases or n_cases < 1:
            raise ValueError(f"n_cases must be a whole number >= 1, got {n_cases!r}.")
        self.n_cases = int(n_cases)
        self.a1, self.a2, self.gain, self.delay = channel_terms(model)
        self.kalman_gain = steady_state_gain(self.a1, self.a2, process_std, measurement_std)
        self.reset()

    def reset(self, theta=None):
        """Forget the past; without ``theta`` [rad] the first :meth:`update` starts the state."""
        self._x = None if theta is None else (self._cases(theta), self._cases(theta))
        self._inputs = InputHistory(self.delay, self.n_cases)

    def _cases(self, values):
        return np.array(np.broadcast_to(np.asarray(values, dtype=float), (self.n_cases,)))

    def update(self, measurement):
        """Correct the state with the measured ``theta_k``, ``(N,)``; return the filtered one."""
        y = self._cases(measurement)
        if self._x is None:
            self._x = (y, y.copy())
        else:
            u = self._inputs.lag(self.delay)                    # the commands acting now
            prior = self.a1 * self._x[0] + self.a2 * self._x[1] + self.gain * u
            innovation = y - prior
            self._x = (prior + self.kalman_gain[0] * innovation,
                       self._x[0] + self.kalman_gain[1] * innovation)
        return self._x[0].copy()

    @property
    def state(self):
        """The filtered ``(theta_k, theta_{k-1})`` [rad], each ``(N,)``."""
        return self._x[0].copy(), self._x[1].copy()

    def push(self, u):
        """Record the commands ``u_k`` sent at this sample [u], ``(N,)``."""
        self._inputs.push(self._cases(u))

    def predict(self, horizon):
        """The ``horizon``-step prediction from the filtered state with the inputs already sent.

        Parameters
        ----------
        horizon : int or array_like of int
            Steps ahead [samples], one for all or one per case; steps past
            ``D - 1`` hold the last command sent, and 0 is the filtered heading.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` [rad].
        """
        h = np.broadcast_to(np.asarray(horizon), (self.n_cases,))
        if (h != np.round(h)).any():
            raise ValueError(f"horizon must be a whole number of samples, got {horizon!r}.")
        h = h.astype(int)
        t1, t2 = self._x
        out = t1.copy()
        for j in range(1, int(h.max(initial=0)) + 1):
            u = self._inputs.lag(max(self.delay - j, 1))   # not yet known: the last one sent
            t1, t2 = self.a1 * t1 + self.a2 * t2 + self.gain * u, t1
            done = h == j
            out[done] = t1[done]
        return out


class ThetaObserver(ThetaObserverBatch):
    """:class:`ThetaObserverBatch` for one case, taking and returning floats.

    :func:`paperlib.orientation.runners.closed_loop` takes it as ``observer=``. Parameters
    ``model``, ``measurement_std`` [rad] and ``process_std`` [rad per sample]
    as for :class:`ThetaObserverBatch`.
    """

    def __init__(self, model, measurement_std=0.02, process_std=0.002):
        super().__init__(model, 1, measurement_std, process_std)

    def update(self, measurement):
        """Correct the state with ``theta_k`` measured; return the filtered ``theta_k`` [rad]."""
        return float(super().update(float(measurement))[0])

    @property
    def state(self):
        """The filtered ``(theta_k, theta_{k-1})`` [rad]."""
        return tuple(float(v[0]) for v in super().state)

    def push(self, u):
        """Record the command ``u_k`` sent at this sample [u]."""
        super().push(float(u))

    def predict(self, horizon):
        """The ``horizon``-step prediction [rad] from the filtered state and the inputs sent."""
        return float(super().predict(int(horizon))[0])
