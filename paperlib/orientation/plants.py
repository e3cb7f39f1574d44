"""The plant of the theta channel: eq. (4) stepped one sample at a time, for one or many cases.

:class:`ThetaPlant` is the theta line of eq. (4) for ``N`` cases at once:
the delay line of the commands, their quantisation by the transmitter
(:func:`paperlib.robot.quantise_command`), an input-side torque, an instant
output jump and the camera noise on the measurement
(:func:`paperlib.signals.gaussian_noise`). :class:`ModelPlant` is one case of
it with the x and y lines added and the VirtualRobot's ``reset``/``step``
interface, so :func:`paperlib.orientation.runners.closed_loop` runs it like the robot. The
batch runner :func:`paperlib.orientation.runners.simulate_cases` steps a :class:`ThetaPlant`
of ``N`` cases, so a case through either runner is the same arithmetic.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..model import RobotModel
from ..prediction import InputHistory
from ..robot import quantise_command
from ..signals import noise_keys, noise_pair

__all__ = ["ModelPlant", "ThetaPlant", "theta_line_step"]


def theta_line_step(a1: ArrayLike, a2: ArrayLike, b1: ArrayLike, b2: ArrayLike,
                    theta1: ArrayLike, theta2: ArrayLike, u1: ArrayLike,
                    u2: ArrayLike) -> np.ndarray:
    """The theta line of eq. (4): ``a1 theta_{k} + a2 theta_{k-1} + b1 u1 + b2 u2``.

    ``u1, u2`` are the commands that act now (sent ``D`` samples earlier)
    [command units]; arrays broadcast (one plant per case).

    Parameters
    ----------
    a1, a2 : float or array_like
        Autoregressive coefficients of the theta line (dimensionless).
    b1, b2 : float or array_like
        Input coefficients [rad per command unit].
    theta1, theta2 : float or array_like
        Heading now, ``theta_k``, and one sample earlier, ``theta_{k-1}`` [rad].
    u1, u2 : float or array_like
        Right and left commands acting now [command units].

    Returns
    -------
    numpy.ndarray
        ``theta_{k+1}`` [rad], the broadcast shape of the arguments.
    """
    return a1 * theta1 + a2 * theta2 + b1 * u1 + b2 * u2


class ThetaPlant:
    """The theta line of eq. (4) for ``N`` cases, stepped one sample at a time.

    Parameters
    ----------
    a1, a2, b1, b2 : float
        The plant's theta-line coefficients (``b`` per command unit).
    delay : int or array_like of int
        True delay of every case [samples], >= 1; its size sets ``N``.
    weights : tuple of float
        ``(w1, w2)`` [command units per u]: they turn a torque in ``u`` units
        into wheel commands.
    noise_std : float or array_like
        White measurement noise on theta [rad], per case.
    seeds : int or array_like of int
        Noise seeds, per case (draw ``k`` of :func:`paperlib.signals.gaussian_noise`
        for sample ``k``).
    quantise : bool
        Round the commands to integers within the command limits, as the
        transmitter does (default off: a linear loop).
    """

    def __init__(self, a1: ArrayLike, a2: ArrayLike, b1: ArrayLike, b2: ArrayLike,
                 delay: ArrayLike, *, weights: tuple[float, float], noise_std: ArrayLike = 0.0,
                 seeds: ArrayLike = 0, quantise: bool = False) -> None:
        self.a1, self.a2, self.b1, self.b2 = a1, a2, b1, b2
        self.delay = np.atleast_1d(np.asarray(delay)).astype(int)
        if (self.delay < 1).any():
            raise ValueError("the plant's delay must be a whole number of samples >= 1.")
        n = self.delay.size
        self.n_cases = n
        self.weights = tuple(weights)
        self.quantise = bool(quantise)
        noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float), (n,))
        seeds = np.broadcast_to(np.asarray(seeds), (n,))
        self._noisy = np.flatnonzero(noise_std > 0)
        self._all_noisy = self._noisy.size == n
        self._keys = noise_keys(seeds[self._noisy])
        self._noisy_std = noise_std[self._noisy]
        uniform = bool((self.delay == self.delay[0]).all())
        # one lag for every case when they share a delay: a row of the history, no gather
        self._lag = int(self.delay[0]) if uniform else np.r_[self.delay, self.delay]
        self.reset()

    def reset(self, theta: ArrayLike = 0.0) -> None:
        """At rest at heading ``theta`` [rad] with no past commands; sample 0.

        Parameters
        ----------
        theta : float
            Starting heading of every case [rad] (also taken as ``theta_{-1}``).
        """
        n = self.n_cases
        self.k = 0
        self.theta = np.full(n, float(theta))
        self.theta_prev = self.theta.copy()
        self.commands = (np.zeros(n), np.zeros(n))
        self._inputs = InputHistory(int(self.delay.max()), 2 * n)
        self._pair = None

    def measure(self) -> np.ndarray:
        """The measured heading at the present sample [rad]: the true one plus camera noise.

        Returns
        -------
        numpy.ndarray
            Shape ``(N,)`` [rad]; ``self.theta`` itself (not a copy) when no case is noisy.
        """
        if not self._noisy.size:
            return self.theta
        k = self.k
        if self._pair is None or self._pair[0] != k // 2:
            self._pair = (k // 2, noise_pair(self._keys, k // 2))
        draw = self._noisy_std * self._pair[1][k % 2]
        if self._all_noisy:
            return self.theta + draw
        measured = self.theta.copy()
        measured[self._noisy] += draw
        return measured

    def step(self, u1: ArrayLike, u2: ArrayLike, torque: ArrayLike | None = None,
             jump: ArrayLike | None = None) -> np.ndarray:
        """Send the commands of this sample and advance to the next one.

        Parameters
        ----------
        u1, u2 : array_like
            Commands sent now [command units], per case; they act ``delay``
            samples later.
        torque : array_like, optional
            Input-side disturbance in ``u`` units acting at once (adds
            ``w1 torque, w2 torque`` to the commands acting now).
        jump : array_like, optional
            Instant change of the heading [rad] at the next sample, velocity
            unchanged.

        Returns
        -------
        numpy.ndarray
            The true heading at the next sample [rad]. ``commands`` holds the
            (quantised) commands that acted, valid until the next step.
        """
        n = self.n_cases
        both = np.empty(2 * n)
        both[:n], both[n:] = u1, u2                # broadcast when a command is a scalar
        self._inputs.push(both)
        acting = self._inputs.lag(self._lag)
        u1d, u2d = acting[:n], acting[n:]
        if self.quantise:
            u1d, u2d = quantise_command(u1d), quantise_command(u2d)
        self.commands = (u1d, u2d)
        if torque is not None:
            w1, w2 = self.weights
            u1d, u2d = u1d + w1 * torque, u2d + w2 * torque
        new = theta_line_step(self.a1, self.a2, self.b1, self.b2, self.theta, self.theta_prev,
                              u1d, u2d)
        if jump is None:
            self.theta, self.theta_prev = new, self.theta
        else:
            self.theta, self.theta_prev = new + jump, self.theta + jump
        self.k += 1
        return self.theta


class ModelPlant:
    """A :class:`RobotModel` run one sample at a time, with the robot's ``reset``/``step``.

    Its theta line is a one-case :class:`ThetaPlant` (the plant of the batch
    runner); the x and y lines follow eq. (4) with the commands that acted.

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
        (:func:`paperlib.signals.gaussian_noise`, draw ``k`` for sample ``k``).
    seed : int
        Seed of that noise.
    quantise : bool
        Round the commands to integers and saturate them to the command
        limits, as the transmitter does. Default False so that the loop stays
        linear (the analysis and :func:`paperlib.orientation.runners.simulate_cases` assume it).
    weights : tuple of float, optional
        ``(w1, w2)`` that convert a disturbance in ``u`` units into wheel
        commands; default ``model.theta_input_weights()``.
    """

    def __init__(self, model: RobotModel, delay: int | None = None, noise_std: float = 0.0,
                 seed: int = 0, quantise: bool = False,
                 weights: tuple[float, float] | None = None) -> None:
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

    def reset(self, initial: Mapping[str, float] | None = None, seed: int | None = None
              ) -> pd.Series:
        """At rest at ``initial`` (``x, y`` [px], ``theta`` [rad]; default 0); returns sample 0.

        Parameters
        ----------
        initial : mapping, optional
            Any of ``x``, ``y`` [px] and ``theta`` [rad]; missing keys are 0.
        seed : int, optional
            New seed of the measurement noise; default keep the current one.

        Returns
        -------
        pandas.Series
            The measurement at sample 0: ``x, y`` [px], ``theta`` [rad] (with noise).
        """
        start = {"x": 0.0, "y": 0.0, "theta": 0.0}
        if initial is not None:
            unknown = set(initial) - set(start)
            if unknown:
                raise ValueError(f"initial has unknown keys {sorted(unknown)}; "
                                 "use 'x', 'y' and 'theta'.")
            start.update({k: float(v) for k, v in dict(initial).items()})
        if seed is not None:
            self.seed = int(seed)
        a1, a2, b1, b2 = (float(v) for v in self.model.coefficients["theta"])
        self._theta = ThetaPlant(a1, a2, b1, b2, self.delay, weights=self.weights,
                                 noise_std=self.noise_std, seeds=self.seed,
                                 quantise=self.quantise)
        self._theta.reset(start["theta"])
        self._state = {c: [start[c], start[c]] for c in ("x", "y")}   # [now, previous]
        return self._measure()

    @property
    def k(self) -> int:
        """Samples since the last reset."""
        return self._theta.k

    def true_values(self) -> tuple[float, float, float]:
        """The noiseless state now as a tuple ``(x, y, theta)`` [px, px, rad].

        Returns
        -------
        x, y, theta : float
            Position [px] and heading [rad] without camera noise.
        """
        return self._state["x"][0], self._state["y"][0], float(self._theta.theta[0])

    def true_pose(self) -> pd.Series:
        """The noiseless state now: ``x, y`` [px], ``theta`` [rad] (as the robot's).

        Returns
        -------
        pandas.Series
            Index ``x, y, theta``, float.
        """
        return pd.Series(self.true_values(), index=["x", "y", "theta"], dtype=float)

    def _values(self):
        return self._state["x"][0], self._state["y"][0], float(self._theta.measure()[0])

    def _measure(self):
        return pd.Series(self._values(), index=["x", "y", "theta"], dtype=float)

    def step_values(self, u1: float, u2: float, torque: float = 0.0, heading_jump: float = 0.0
                    ) -> tuple[float, float, float]:
        """:meth:`step` returning a plain tuple ``(x, y, theta)`` (no pandas, for loops).

        Parameters
        ----------
        u1, u2 : float
            Commands [command units]; they act ``delay`` samples later.
        torque : float
            Input-side disturbance in ``u`` units, acting at once.
        heading_jump : float
            Instant change of the heading at the next sample [rad].

        Returns
        -------
        x, y, theta : float
            The measurement at the next sample: ``x, y`` [px] (noiseless) and
            ``theta`` [rad] (with camera noise); NaN or inf once a loop diverges.
        """
        theta_now = float(self._theta.theta[0])
        with np.errstate(invalid="ignore", over="ignore"):     # a diverging loop: NaN, not error
            self._theta.step(float(u1), float(u2), torque, heading_jump)
            u1d, u2d = (float(v[0]) for v in self._theta.commands)
            coef = self.model.coefficients
            s = self._state
            for c in ("x", "y"):
                a1, a2, b1, b2 = coef[c]
                factor = np.cos(theta_now) if c == "x" else np.sin(theta_now)
                s[c] = [a1 * s[c][0] + a2 * s[c][1] + (b1 * u1d + b2 * u2d) * factor, s[c][0]]
        return self._values()

    def step(self, u1: float, u2: float, torque: float = 0.0, heading_jump: float = 0.0
             ) -> pd.Series:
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
        return pd.Series(self.step_values(u1, u2, torque, heading_jump),
                         index=["x", "y", "theta"], dtype=float)
