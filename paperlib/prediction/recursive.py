"""Online d-step prediction of the robot's outputs: the paper's recursive predictor.

The predictor runs *online*, one control sample at a time, for ``n`` robots
at once, on the lines of eq. (4) with the coefficients of a
:class:`paperlib.model.RobotModel` (eq. 5 by default). For each output ``c``
(``x``, ``y`` or ``theta``) the line is a second-order system with a known
input::

    s_{k+1} = A s_k + [1, 0]^T f_k,   A = [[a1, a2], [1, 0]],   s_k = [c_k, c_{k-1}]
    f_k     = (b1 u1_{k+1-d} + b2 u2_{k+1-d}) * factor_k

where ``factor_k`` is ``cos(theta_k)`` for ``x``, ``sin(theta_k)`` for ``y``
and 1 for ``theta`` (:mod:`paperlib.prediction.kstep`). Time line of one
control sample ``k``: the measurement ``z_k`` arrives,
:meth:`RecursivePredictor.update` takes it with the command pair sent at
sample ``k - 1``; :meth:`RecursivePredictor.predict` returns the outputs
``h`` samples later using only inputs already sent; the controller then
computes ``u_k`` from the prediction.

:class:`RecursivePredictor` is the predictor of section 5 (Fig. 8): the state
is the last two measurements ``[z_k, z_{k-1}]``, so the recursion restarts
from the camera every sample and extrapolates the measured velocity, which
amplifies the camera noise (about 2.6 times on the theta line for ``h = 7``).
Its measurement update is written for any constant gain ``M``: the paper's
predictor is ``M = [1, 0]``, and :class:`paperlib.prediction.ObserverPredictor`
sets the steady-state Kalman gain. :func:`predict_record` replays a predictor
over a recorded experiment, :func:`noise_gain` measures its noise amplification.
"""

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..datasets.schema import validate_data
from ..model import OUTPUTS, PAPER_MODEL, RobotModel
from .kstep import channel_terms, default_horizon, input_term, line_recursion

__all__ = ["RecursivePredictor", "noise_gain", "predict_record"]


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
    single_input : bool
        False: the inputs are the wheel commands ``(u1, u2)`` [command units].
        True (``outputs=("theta",)`` only): the input is the single signal
        ``u`` of eq. (6) [u], acting through the channel gain of
        :func:`paperlib.prediction.channel_terms`.

    Notes
    -----
    A prediction further than ``d - 1`` steps would need the command being
    computed; those steps hold the last command sent (as the orientation
    loop's predictor does). In state-space terms this predictor is the
    observer of :class:`paperlib.prediction.ObserverPredictor` with the gain
    ``M = [1, 0]``: it takes the measurement as the output and the previous
    measurement as the output one sample back, trusting the camera completely.
    """

    def __init__(self, model: RobotModel = PAPER_MODEL, n: int = 1,
                 outputs: tuple[str, ...] = OUTPUTS, horizon: ArrayLike | None = None,
                 delay: ArrayLike | None = None, *, single_input: bool = False) -> None:
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        outputs = tuple(outputs)
        if not outputs or set(outputs) - set(OUTPUTS) or len(set(outputs)) != len(outputs):
            raise ValueError(f"outputs must be distinct names among {list(OUTPUTS)}, "
                             f"got {outputs!r}.")
        if "theta" not in outputs:
            raise ValueError("the x and y lines are driven through cos/sin of theta; include "
                             "'theta' in outputs.")
        if single_input and outputs != ("theta",):
            raise ValueError("single_input drives the theta line alone; use outputs=('theta',).")
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ValueError(f"n must be a whole number of robots >= 1, got {n!r}.")
        self.model = model
        self.n = int(n)
        self.outputs = outputs
        self.single_input = bool(single_input)
        self.delay = self._per_robot(model.delay if delay is None else delay, "delay")
        # at least one step, unlike the rule itself for d = 1 (a replay shifts by h)
        default = np.maximum(default_horizon(self.delay), 1)
        self.horizon = default if horizon is None else self._per_robot(horizon, "horizon")
        self._length = int(self.delay.max())
        coef = model.coefficients[list(outputs)]
        self._a1 = coef.loc["a1"].to_numpy()[:, None]
        self._a2 = coef.loc["a2"].to_numpy()[:, None]
        if self.single_input:
            self._b = (np.array([[channel_terms(model)[2]]]),)
        else:
            self._b = (coef.loc["b1"].to_numpy()[:, None], coef.loc["b2"].to_numpy()[:, None])
        self._theta_row = outputs.index("theta")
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
    def reset(self, measurement: ArrayLike | None = None) -> None:
        """Start again: every robot at rest at ``measurement``, no input sent yet.

        Parameters
        ----------
        measurement : array_like, optional
            Shape ``(n, len(outputs))`` or ``(len(outputs),)``: the first
            measurement [px, rad]. Without it the predictor waits for the first
            :meth:`update` and starts from that.
        """
        # inputs sent, oldest first: row r holds the inputs of sample k - L + r (zeros: at rest)
        self._inputs = np.zeros((self._length, len(self._b), self.n))
        self._started = False
        if measurement is not None:
            z = self._measurement(measurement)
            self._now, self._prev = z.copy(), z.copy()
            self._started = True

    def update(self, measurement: ArrayLike, inputs: ArrayLike) -> np.ndarray:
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
            With ``single_input``: ``u`` sent at ``k - 1`` [u], a scalar or ``(n,)``.

        Returns
        -------
        numpy.ndarray
            The estimate of the outputs at sample ``k``, shape ``(n, len(outputs))``
            [px, rad] (the measurement itself for the paper's predictor).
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

    def batch_filter(self, measurements: ArrayLike, inputs: ArrayLike
                     ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` with each sample of a record in turn; the state after each.

        Parameters
        ----------
        measurements : array_like
            ``K`` measurements, each as :meth:`update` takes it [px, rad].
        inputs : array_like
            ``K`` inputs, each as :meth:`update` takes it: entry ``k`` was sent
            at the sample before measurement ``k`` [command units or u].

        Returns
        -------
        now, prev : numpy.ndarray
            The estimates of ``c_k`` and ``c_{k-1}`` after each update, shape
            ``(K, n, len(outputs))`` [px, rad].
        """
        if len(measurements) != len(inputs):
            raise ValueError(f"measurements and inputs must have one entry per sample, got "
                             f"{len(measurements)} and {len(inputs)}.")
        now = np.empty((len(measurements), self.n, len(self.outputs)))
        prev = np.empty_like(now)
        for k in range(len(measurements)):
            self.update(measurements[k], inputs[k])
            now[k], prev[k] = self._now.T, self._prev.T
        return now, prev

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The estimates of ``c_k`` and ``c_{k-1}``, each shape ``(n, len(outputs))`` [px, rad]."""
        if not self._started:
            raise ValueError("no state before any measurement: call reset(measurement) or "
                             "update(measurement, inputs) first.")
        return self._now.T.copy(), self._prev.T.copy()

    def predict(self, horizon: ArrayLike | None = None) -> np.ndarray:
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

        def forcing(j, now):
            """Input term of step ``j``, from the inputs acting on sample ``k + j``.

            Parameters
            ----------
            j : int
                Step ahead [samples], ``1 .. h``.
            now : numpy.ndarray, shape (len(outputs), n)
                State the step starts from [px, rad].

            Returns
            -------
            numpy.ndarray, shape (len(outputs), n)
                The input term of every line [px, rad].
            """
            return self._input_term(now, self._sent(j))

        return line_recursion(self._a1, self._a2, self._now, self._prev, forcing, h).T.copy()

    # ------------------------------------------------------------------ internals
    def _sent(self, j):
        """The inputs acting on sample ``k + j``: sent at ``k + j - d`` (or the last one sent)."""
        if self._same_delay:
            return self._inputs[min(self._length - self.delay[0] + j, self._length - 1)]
        rows = np.minimum(self._length - self.delay + j, self._length - 1)
        return self._inputs[rows, :, self._robots].T

    def _input_term(self, now, u):
        """The input term of every line, from the state ``now`` and the inputs ``u`` acting."""
        return input_term(self._b, u, now[self._theta_row], self.outputs)

    def _predict_states(self, now, prev, u, h):
        """:meth:`predict` ``(h)`` from the state of each sample ``k`` of a record at once.

        ``now``, ``prev``: ``(outputs, K)`` states after the update of sample ``k``;
        ``u``: ``(>= K, inputs)`` commands, row ``s`` sent at sample ``s``. Step ``j``
        uses the command sent at ``k + j - d``, or the last one sent (``k - 1``),
        zero before the start, as :meth:`_sent` does (one robot).
        """
        k = np.arange(now.shape[1])
        d = int(self.delay[0])

        def forcing(j, state):
            """Input term of step ``j`` for every sample ``k`` of the record.

            Parameters
            ----------
            j : int
                Step ahead [samples].
            state : numpy.ndarray, shape (len(outputs), K)
                State the step starts from [px, rad].

            Returns
            -------
            numpy.ndarray, shape (len(outputs), K)
                The input term of every line [px, rad], from the command sent at
                ``min(k + j - d, k - 1)`` (zero before the start).
            """
            rows = np.minimum(k - d + j, k - 1)
            sent = np.where(rows >= 0, u[np.maximum(rows, 0)].T, 0.0)
            return self._input_term(state, sent)

        return line_recursion(self._a1, self._a2, now, prev, forcing, h)

    def _correct(self, z):
        """Measurement update; for the paper's predictor the state is the last two measurements."""
        if self._raw.all():
            self._prev, self._now = self._now, z
            return
        # time update, one step of the recursion: the input that reaches sample k was sent
        # at k - d
        def forcing(j, now):
            """Input term of the time update: the inputs acting on sample ``k``.

            Parameters
            ----------
            j : int
                Step of the recursion (always 1 here).
            now : numpy.ndarray, shape (len(outputs), n)
                State the step starts from [px, rad].

            Returns
            -------
            numpy.ndarray, shape (len(outputs), n)
                The input term of every line [px, rad].
            """
            return self._input_term(now, self._sent(j - 1))

        predicted = line_recursion(self._a1, self._a2, self._now, self._prev, forcing, 1)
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
        p = len(self._b)
        if p == 1:
            if u.ndim <= 1 and u.size in (1, self.n):
                u = np.broadcast_to(u.reshape(-1)[None, :], (1, self.n))
        else:
            if u.shape == (self.n, 2) and self.n != 2:
                u = u.T
            if u.shape == (2,):
                u = np.broadcast_to(u[:, None], (2, self.n))
        if u.shape != (p, self.n):
            what = ("the signal u sent at the previous sample, a scalar or" if p == 1 else
                    "the pair (u1, u2) sent at the previous sample, each a scalar or")
            raise ValueError(f"inputs must be {what} shape ({self.n},); got shape "
                             f"{np.shape(inputs)}.")
        if not np.isfinite(u).all():
            raise ValueError("inputs contain NaN or inf; pass the commands actually sent.")
        return np.array(u)


def predict_record(predictor: RecursivePredictor, data: pd.DataFrame,
                   horizon: int | None = None) -> pd.DataFrame:
    """Run an online predictor over a recorded experiment, as the loop would have.

    Row ``k`` of the result holds the prediction of sample ``k`` made at
    sample ``k - horizon`` (the alignment of :meth:`paperlib.model.RobotModel.predict`).

    Parameters
    ----------
    predictor : RecursivePredictor
        A one-robot predictor (``n = 1``) of the wheel commands with ``theta``
        among its outputs (a :class:`paperlib.prediction.ObserverPredictor`
        too); it is reset.
    data : pandas.DataFrame
        A record in the data schema; ``u1, u2`` [command units] in row ``k``
        are the commands sent at sample ``k``.
    horizon : int, optional
        Steps ahead [samples]; the predictor's default when omitted.

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` [s] and the predictor's outputs [px, rad], index of
        ``data``; the first ``horizon`` rows are NaN.
    """
    if predictor.n != 1:
        raise ValueError("predict_record needs a one-robot predictor (n=1).")
    if predictor.single_input:
        raise ValueError("predict_record replays the wheel commands u1, u2 of a record; use a "
                         "predictor with single_input=False.")
    h = int((predictor.horizon if horizon is None else predictor._per_robot(horizon, "horizon"))[0])
    clean = validate_data(data, min_samples=h + 2)
    z = clean[list(predictor.outputs)].to_numpy()
    u = clean[["u1", "u2"]].to_numpy()
    out = np.full((len(clean), len(predictor.outputs)), np.nan)
    out_rows = len(clean) - h
    predictor.reset()
    if out_rows > 0:
        # the filter runs sample by sample (measurement k with the command of k - 1, at rest
        # before the record); the h-step predictions from its states do not feed back, so they
        # run once for all samples (one column per sample instead of one call per sample)
        sent = np.concatenate([np.zeros((1, 2)), u[:out_rows - 1]])
        now, prev = predictor.batch_filter(z[:out_rows], sent)
        out[h:h + out_rows] = predictor._predict_states(now[:, 0].T, prev[:, 0].T, u, h).T
    result = pd.DataFrame(out, index=data.index, columns=list(predictor.outputs))
    result.insert(0, "t", clean["t"].to_numpy())
    return result


def noise_gain(predictor: RecursivePredictor, horizon: int | None = None, samples: int = 4000,
               seed: int = 0) -> dict[str, float]:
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
        Steps ahead [samples]; the predictor's default when omitted.
    samples : int
        Length of the noise record [samples].
    seed : int
        Seed of the noise.

    Returns
    -------
    dict
        Ratio per output [-].
    """
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((samples, 3))
    data = pd.DataFrame({"t": np.arange(samples) * predictor.model.dt, "u1": 0.0, "u2": 0.0,
                         "x": noise[:, 0], "y": noise[:, 1], "theta": noise[:, 2]})
    pred = predict_record(predictor, data, horizon)
    skip = 200                                     # let the filter forget its start
    return {c: float(np.std(pred[c].to_numpy()[skip:]) / np.std(data[c].to_numpy()[skip:]))
            for c in predictor.outputs}
