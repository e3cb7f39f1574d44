"""The model structure of eq. (4): two NARX lines (x, y) and one ARX line (theta).

For each output ``c`` in ``x, y, theta`` and sample ``k``::

    x_k     = a1X x_{k-1} + a2X x_{k-2} + (b1X u1_{k-d} + b2X u2_{k-d}) cos(theta_{k-1})
    y_k     = a1Y y_{k-1} + a2Y y_{k-2} + (b1Y u1_{k-d} + b2Y u2_{k-d}) sin(theta_{k-1})
    theta_k = a1T theta_{k-1} + a2T theta_{k-2} + b1T u1_{k-d} + b2T u2_{k-d}

:class:`RobotModel` holds the twelve coefficients, the delay ``d`` [samples]
and the sampling time ``dt`` [s]; it simulates, predicts k steps ahead and
gives the orientation channel as a transfer function. ``PAPER_MODEL`` is
eq. (5).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from . import lazy, paper
from .datasets.schema import COLUMNS, check_delay, sampling_time, validate_data

if TYPE_CHECKING:
    from collections.abc import Mapping

    import control
    from numpy.typing import ArrayLike

__all__ = ["COEFFICIENT_NAMES", "OUTPUTS", "PAPER_MODEL", "RobotModel", "input_factor"]

#: Index and columns of :attr:`RobotModel.coefficients`.
COEFFICIENT_NAMES = ("a1", "a2", "b1", "b2")
OUTPUTS = ("x", "y", "theta")


def input_factor(output: str, theta_previous: float | np.ndarray) -> float | np.ndarray:
    """The factor ``f_k`` multiplying the input terms of one line of eq. (4).

    Parameters
    ----------
    output : {"x", "y", "theta"}
        The line.
    theta_previous : float or numpy.ndarray
        The heading one sample earlier, ``theta_{k-1}`` [rad].

    Returns
    -------
    float or numpy.ndarray
        ``cos(theta_{k-1})`` for x, ``sin(theta_{k-1})`` for y, 1 for theta
        (dimensionless).
    """
    if output == "x":
        return np.cos(theta_previous)
    if output == "y":
        return np.sin(theta_previous)
    return 1.0


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A model with the structure of eq. (4).

    Parameters
    ----------
    coefficients : pandas.DataFrame
        Index ``["a1", "a2", "b1", "b2"]``, columns ``["x", "y", "theta"]``.
        ``b1`` multiplies ``u1`` (right motor), ``b2`` multiplies ``u2``.
    delay : int
        Input delay ``d`` [samples], at least 1.
    dt : float
        Sampling time [s].
    stderr : pandas.DataFrame, optional
        Standard errors of the coefficients (same shape), set by the estimators.
    residuals : pandas.DataFrame, optional
        Equation errors of the fit, columns ``x, y, theta``, aligned with the
        data it was fitted on (NaN where the regressors were not available).
    noise : pandas.DataFrame, optional
        Moving-average noise coefficients ``c1..cq`` per line (extended least squares).
    history : pandas.DataFrame, optional
        Coefficients per estimator iteration (extended least squares).
    method : str
        How the model was obtained (``"paper"``, ``"ls"``, ``"els"``, ...).
    """

    coefficients: pd.DataFrame
    delay: int
    dt: float
    stderr: pd.DataFrame | None = None
    residuals: pd.DataFrame | None = None
    noise: pd.DataFrame | None = None
    history: pd.DataFrame | None = None
    method: str = "given"
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        coefficients = pd.DataFrame(self.coefficients)
        if (set(coefficients.index) != set(COEFFICIENT_NAMES)
                or set(coefficients.columns) != set(OUTPUTS)):
            raise ValueError(
                "coefficients must have index ['a1', 'a2', 'b1', 'b2'] and columns "
                f"['x', 'y', 'theta'], got index {list(coefficients.index)} and columns "
                f"{list(coefficients.columns)}.")
        coefficients = coefficients.loc[list(COEFFICIENT_NAMES), list(OUTPUTS)].astype(float)
        if not np.isfinite(coefficients.to_numpy()).all():
            raise ValueError("coefficients contain NaN or inf; every coefficient must be finite.")
        if int(self.delay) != self.delay or self.delay < 1:
            raise ValueError(f"delay must be a whole number of samples >= 1, got {self.delay!r}.")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive sampling time in seconds, got {self.dt!r}.")
        object.__setattr__(self, "coefficients", coefficients)
        object.__setattr__(self, "delay", int(self.delay))
        object.__setattr__(self, "dt", float(self.dt))

    # ------------------------------------------------------------------ basics
    def __repr__(self):
        table = self.coefficients.round(4).to_string()
        return (f"RobotModel(method={self.method!r}, delay={self.delay} samples, "
                f"dt={self.dt * 1000:.1f} ms)\n{table}")

    def with_changes(self, **changes: object) -> RobotModel:
        """A copy with some fields replaced (``coefficients``, ``delay``, ``dt``, ...).

        Estimation results (stderr, residuals, noise, history) are dropped,
        since they no longer describe the changed model.

        Parameters
        ----------
        **changes : object
            Fields to replace, by name; ``method`` defaults to ``"modified"``.

        Returns
        -------
        RobotModel
            A new model; ``self`` is unchanged.
        """
        base = dict(stderr=None, residuals=None, noise=None, history=None, method="modified")
        base.update(changes)
        return replace(self, **base)

    @property
    def min_history(self) -> int:
        """Samples a recursion needs before its first output: ``max(2, delay)``."""
        return max(2, self.delay)

    def dynamics(self) -> pd.DataFrame:
        """What each line says physically: its poles, time constant and steady rates.

        The structure of eq. (4) is position = integral of a first-order
        velocity, so each line has one pole near ``z = 1`` and one velocity pole.

        Returns
        -------
        pandas.DataFrame
            Index ``x, y, theta``; columns ``pole_integrator`` and
            ``pole_velocity`` (the roots of ``z^2 - a1 z - a2``, larger first),
            ``time_constant_ms`` of the velocity pole, and ``rate_u1``,
            ``rate_u2``: the steady change per sample per command unit
            [px or rad per sample], ``b / (1 - pole_velocity)``.
        """
        rows = {}
        for c in OUTPUTS:
            a1, a2, b1, b2 = self.coefficients[c]
            roots = np.roots([1.0, -a1, -a2])
            roots = roots[np.argsort(-np.abs(roots))]
            slow, fast = (np.real_if_close(r) for r in roots)
            fast_real = float(np.real(fast))
            tau = -self.dt / np.log(fast_real) * 1000 if 0 < fast_real < 1 else np.nan
            rows[c] = dict(pole_integrator=float(np.real(slow)), pole_velocity=fast_real,
                           time_constant_ms=tau, rate_u1=b1 / (1 - fast_real),
                           rate_u2=b2 / (1 - fast_real))
        return pd.DataFrame(rows).T

    # -------------------------------------------------------------- simulation
    def simulate(self, u1: ArrayLike, u2: ArrayLike, initial: Mapping | None = None,
                 equation_noise: Mapping | pd.DataFrame | None = None) -> pd.DataFrame:
        """Run the model free, from the inputs alone (the one forward simulation of eq. 4).

        Before sample 0 the robot is taken at rest at ``initial`` with zero
        inputs, so ``u1[k]`` first acts on sample ``k + delay``.

        Parameters
        ----------
        u1, u2 : array_like
            Commands for the right and left motor [command units], one per sample.
        initial : mapping, optional
            Starting ``x``, ``y`` [px] and ``theta`` [rad]; default all zero.
        equation_noise : pandas.DataFrame or mapping, optional
            Noise added to the right-hand side of each line, one value per
            sample: columns ``x``, ``y`` [px] and ``theta`` [rad] (any may be
            left out); the noise ``v_k`` of ``y_k = ... + v_k`` that least
            squares and extended least squares see.

        Returns
        -------
        pandas.DataFrame
            Columns ``t, u1, u2, x, y, theta`` with ``t = k dt``.
        """
        u1 = np.asarray(u1, dtype=float)
        u2 = np.asarray(u2, dtype=float)
        if u1.ndim != 1 or u1.shape != u2.shape or len(u1) == 0:
            raise ValueError("u1 and u2 must be 1-D arrays of the same, non-zero length; "
                             f"got shapes {u1.shape} and {u2.shape}.")
        if not (np.isfinite(u1).all() and np.isfinite(u2).all()):
            raise ValueError("u1 and u2 contain NaN or inf; commands must be finite.")
        start = {"x": 0.0, "y": 0.0, "theta": 0.0}
        if initial is not None:
            initial = dict(initial)        # a dict or a pandas Series indexed x, y, theta
            unknown = set(initial) - set(start)
            if unknown:
                raise ValueError(f"initial has unknown keys {sorted(unknown)}; "
                                 "use 'x', 'y' and 'theta'.")
            start.update({k: float(v) for k, v in initial.items()})
        n, d = len(u1), self.delay
        noise = {}
        if equation_noise is not None:
            unknown = set(equation_noise) - set(OUTPUTS)
            if unknown:
                raise ValueError(f"equation_noise has unknown columns {sorted(unknown)}; use "
                                 "'x', 'y' and 'theta'.")
            for c in equation_noise:
                v = np.asarray(equation_noise[c], dtype=float)
                if v.shape != (n,) or not np.isfinite(v).all():
                    raise ValueError(f"equation_noise[{c!r}] must hold {n} finite values (one "
                                     f"per sample), got shape {v.shape}.")
                noise[c] = v
        # inputs delayed by d samples, zero before the record starts
        signal = lazy.scipy_signal()
        lfilter, lfiltic = signal.lfilter, signal.lfiltic

        u1d = np.concatenate([np.zeros(d), u1])[:n]
        u2d = np.concatenate([np.zeros(d), u2])[:n]
        out = {}
        # theta first (linear ARX), then x and y, whose input factor needs theta_{k-1}.
        # scipy.signal.lfilter runs each line's recursion; lfiltic sets the rest state.
        for c in ("theta", "x", "y"):
            a1, a2, b1, b2 = self.coefficients[c]
            theta_prev = np.concatenate([[start["theta"]], out["theta"][:-1]]) \
                if c != "theta" else None
            forcing = (b1 * u1d + b2 * u2d) * input_factor(c, theta_prev)
            if c in noise:
                forcing = forcing + noise[c]
            den = [1.0, -a1, -a2]
            zi = lfiltic([1.0], den, y=[start[c], start[c]])
            out[c], _ = lfilter([1.0], den, forcing, zi=zi)
        t = np.arange(n) * self.dt
        return pd.DataFrame({"t": t, "u1": u1, "u2": u2,
                             "x": out["x"], "y": out["y"], "theta": out["theta"]})[list(COLUMNS)]

    # -------------------------------------------------------------- prediction
    def predict(self, data: pd.DataFrame, horizon: int) -> pd.DataFrame:
        """k-step-ahead prediction over a whole record (the recursion of section 5).

        Row ``n`` of the result holds the prediction of ``x, y, theta`` at
        sample ``n`` made from the measurements up to sample ``n - horizon``
        and the recorded inputs: the first iteration predicts sample
        ``n - horizon + 1`` from the measured outputs, every further one uses
        the previous predictions, until sample ``n``. The recursion is
        vectorised over ``n``; it loops only over the ``horizon`` steps.

        Parameters
        ----------
        data : pandas.DataFrame
            The data schema (``t, u1, u2, x, y, theta``), sampled at ``dt``.
        horizon : int
            Steps ahead, at least 1 (1 is the one-step-ahead prediction).

        Returns
        -------
        pandas.DataFrame
            Columns ``t, x, y, theta``, same index as ``data``; rows without
            enough history (``n < horizon + max(1, delay - 1)``) are NaN.
        """
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be a whole number of steps >= 1, got {horizon!r}.")
        horizon = int(horizon)
        clean = self._check_data(data, min_samples=horizon + self.min_history)
        n = len(clean)
        u1 = clean["u1"].to_numpy()
        u2 = clean["u2"].to_numpy()
        measured = {c: clean[c].to_numpy() for c in OUTPUTS}
        first = horizon + max(1, self.delay - 1)      # first row with full history
        rows = np.arange(first, n)
        origin = rows - horizon                      # last measurement used
        # the recursion of section 5 (imported here: paperlib.prediction imports this module)
        from .prediction.kstep import input_term, line_recursion

        now = np.stack([measured[c][origin] for c in OUTPUTS])      # lines x columns
        prev = np.stack([measured[c][origin - 1] for c in OUTPUTS])
        a1, a2, b1, b2 = (row[:, None] for row in self.coefficients[list(OUTPUTS)].to_numpy())

        def forcing(j, state):
            """Input term of step ``j`` from the recorded inputs ``u_{m-d}``.

            Parameters
            ----------
            j : int
                Step of the recursion [samples], ``1 .. horizon``.
            state : numpy.ndarray, shape (3, len(rows))
                Predicted ``x, y`` [px] and ``theta`` [rad] the step starts from.

            Returns
            -------
            numpy.ndarray, shape (3, len(rows))
                The input term of the x, y [px] and theta [rad] lines.
            """
            lagged = origin + j - self.delay         # index of u_{m-d}, m = origin + j
            return input_term((b1, b2), (u1[lagged], u2[lagged]), state[OUTPUTS.index("theta")],
                              OUTPUTS)

        final = line_recursion(a1, a2, now, prev, forcing, horizon)
        result = pd.DataFrame(np.nan, index=data.index, columns=["t", *OUTPUTS])
        result["t"] = clean["t"].to_numpy()
        for i, c in enumerate(OUTPUTS):
            values = np.full(n, np.nan)
            values[rows] = final[i]
            result[c] = values
        return result

    def _check_data(self, data, min_samples):
        clean = validate_data(data, min_samples=min_samples)
        check_delay(self.delay, len(clean))
        dt = sampling_time(clean)
        if abs(dt - self.dt) > 0.01 * self.dt:
            raise ValueError(f"data are sampled every {dt * 1000:.3g} ms but the model has "
                             f"dt = {self.dt * 1000:.3g} ms; resample the data or refit the model.")
        return clean

    # -------------------------------------------------- the orientation channel
    def theta_input_weights(self) -> tuple[float, float]:
        """Weights ``(w1, w2)`` that drive theta from one signal: ``u1 = w1 u``, ``u2 = w2 u``.

        The paper takes ``u1 = u / b1T`` and ``u2 = u / b2T`` (with eq. 5:
        ``u1 = -u/0.0063``, ``u2 = u/0.0065``), so each wheel contributes ``u``.

        Returns
        -------
        w1, w2 : float
            ``1 / b1`` and ``1 / b2`` of the theta line [command units per rad];
            raises ValueError if either coefficient is zero.
        """
        b1, b2 = self.coefficients.loc[["b1", "b2"], "theta"]
        if b1 == 0 or b2 == 0:
            raise ValueError("a theta input coefficient is zero; the single-input form needs "
                             "both b1 and b2 of the theta line to be non-zero.")
        return 1.0 / b1, 1.0 / b2

    def theta_gain(self) -> float:
        """Gain K of the single-input orientation channel, eq. (6): ``b1 w1 + b2 w2``.

        Returns
        -------
        float
            ``K`` (dimensionless: ``u`` is in [rad] once scaled by the weights);
            2 up to rounding, since :meth:`theta_input_weights` are ``1 / b1, 1 / b2``.
        """
        b1, b2 = self.coefficients.loc[["b1", "b2"], "theta"]
        w1, w2 = self.theta_input_weights()
        return float(b1 * w1 + b2 * w2)

    def theta_tf(self, extra_delay: int = 0,
                 single_input: bool = True) -> control.TransferFunction:
        """The theta line as a discrete transfer function (sampling time ``dt``).

        The difference equation with delay ``d`` gives
        ``b z^-d / (1 - a1 z^-1 - a2 z^-2) = b z^-(d-2) / (z^2 - a1 z - a2)``.
        ``extra_delay`` adds whole samples of dead time (the paper's eq. 6,
        ``K z^-7 / ((z - 1)(z - 0.564))``, is ``d = 8`` with ``extra_delay=1``).

        Parameters
        ----------
        extra_delay : int
            Samples of pure delay added to the model's own delay.
        single_input : bool
            True (default, as :meth:`theta_polynomials`): the single-input
            channel of eq. (6), from ``u`` with ``u1 = w1 u`` and ``u2 = w2 u``
            (see :meth:`theta_input_weights`), gain :meth:`theta_gain`.
            False: the 1x2 system from ``(u1, u2)``.

        Returns
        -------
        control.TransferFunction
        """
        control = lazy.python_control()

        num, den = self.theta_polynomials(extra_delay, single_input=single_input)
        if single_input:
            return control.tf(num, den, self.dt, inputs=["u"], outputs=["theta"], name="G")
        return control.tf([num], [[den, den]], self.dt,
                          inputs=["u1", "u2"], outputs=["theta"], name="theta_channel")

    def theta_polynomials(self, extra_delay: int = 0, single_input: bool = True
                          ) -> tuple[np.ndarray | list[np.ndarray], np.ndarray]:
        """Numerator and denominator of :meth:`theta_tf` (powers of ``z``, highest first).

        The same coefficients without python-control, for computations that
        need only the polynomials (e.g.
        :func:`paperlib.orientation.stability.loop_critical_gain`).

        Parameters
        ----------
        extra_delay : int
            Samples of pure delay [samples] added to the model's own delay (whole, >= 0).
        single_input : bool
            True: the single-input channel from ``u``; False: the numerators from
            ``u1`` and ``u2`` separately.

        Returns
        -------
        num : numpy.ndarray or list of two numpy.ndarray
            ``K z^(2-d)`` padding for ``single_input=True`` (``K``: :meth:`theta_gain`),
            else the numerators of ``u1`` and ``u2``.
        den : numpy.ndarray
            ``z^(d-2) (z^2 - a1 z - a2)``.
        """
        if int(extra_delay) != extra_delay or extra_delay < 0:
            raise ValueError(f"extra_delay must be a whole number >= 0, got {extra_delay!r}.")
        a1, a2, b1, b2 = self.coefficients["theta"]
        total = self.delay + int(extra_delay)
        den = np.polymul([1.0, -a1, -a2], np.r_[1.0, np.zeros(max(total - 2, 0))])
        shift = np.r_[1.0, np.zeros(max(2 - total, 0))]   # z^(2-d) when d < 2
        if single_input:
            return self.theta_gain() * shift, den
        return [b1 * shift, b2 * shift], den


#: Eq. (5): the model identified in the paper (T = 27 ms, d = 8, 10 ELS iterations).
PAPER_MODEL = RobotModel(paper.COEFFICIENTS, paper.DELAY, paper.DT, method="paper")
