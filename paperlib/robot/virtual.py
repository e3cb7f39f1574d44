"""A simulated robot observed by a camera: the plant the paper identified.

This is a physical simulation, not eq. (5) with noise. One control period
(27 ms) of :meth:`VirtualRobot.step` does what the real set-up does:

1. The control host sends the command pair ``(u1, u2)`` (``u1`` right motor,
   ``u2`` left motor), quantised to the 128 integer pulse-width levels
   ``-64..63``. It reaches the robot after the network hop and the R/C
   transmitter (:attr:`RobotParams.network_latency`,
   :attr:`RobotParams.transmitter_latency`).
2. Each servo is a speed-commanded DC motor: its set-point, the rim speed
   ``wheel_radius * servo_speed_per_unit * u``, is followed with a first-order
   lag (:attr:`RobotParams.servo_time_constant`) and the wheel pushes the body
   with a force ``motor_damping * (set-point - wheel ground speed)``, which
   is the back-EMF of a DC motor seen at the wheel.
3. The body (mass, yaw inertia, wheel base) is a differential drive with
   viscous and Coulomb friction at the ball bearings, integrated in
   continuous time with a fine step (1 ms): the linear velocity dynamics are
   integrated exactly over each step, the pose with the midpoint rule. The
   robot, a 7.5 cm cube, stays inside the field walls; a collision reverses
   the velocity component normal to the wall times a small restitution (the
   wheels do not slip sideways, so only the forward speed changes).
4. A camera above the field takes a frame every 25 ms (40 frames/s). A frame
   shows the pose at its capture instant, in pixels (x to the right, y
   *down*, different scales in x and y), with Gaussian position noise,
   rounded to 1 px, and the heading with Gaussian noise, unwrapped. It
   reaches the control host :attr:`RobotParams.camera_latency` after the
   capture (acquisition and image processing).
5. At each 27 ms control sample the host uses the latest frame that has
   *arrived*. The measurement it gets is what :meth:`VirtualRobot.step`
   returns.

The coordinates are those of the image: x and y in pixels with y pointing
down and theta measured from the x axis towards the y axis. Seen from above
this is clockwise, so driving the right wheel forward (``u1 > 0``) turns the
heading *negative*, as in eq. (5) (``b1T < 0``, ``b2T > 0``). The vision
system reports the heading in metric (aspect-corrected) image axes, so
``dx/dt = sx v cos(theta)`` and ``dy/dt = sy v sin(theta)``.

Calibration of :data:`DEFAULT_PARAMS`. The servo's speed (892 rpm at the
top command) and torque (0.186 kgf cm) fix the wheel's set-point speed and
the motor damping; the mass then gives the forward time constant of the
identified x pole (77 ms, pole 0.70 per 27 ms). The yaw inertia, wheel base,
latencies, servo lag, camera scales and noise were then tuned so that
:func:`paperlib.identify.fit_els` (10 iterations, ``d = 8``) on the shipped
PRBS data lands within 0.03 of eq. (5) in a1, a2 and within 20 % in b, and
:func:`paperlib.identify.estimate_delay` on the step response gives 216 ms
(8 samples). The lags add up to 182.5 ms before the robot starts to move
(camera 80 ms, network 20 ms, transmitter 62 ms, servo 8 ms, half a frame
12.5 ms); the first pixel of motion shows 8 samples after the command.
``data/README.md`` lists the identified values. The single-delay structure
of eq. (4) does not fit the continuous physics exactly, so the identified
poles and gains differ from the physical ones: the yaw pole is 0.43
physically and about 0.50 for the best fit of that structure (least squares on
a noise-free record, or the prediction-error method on the shipped data);
extended least squares lands at 0.55 (its own bias, which stays with a
perfect camera) and plain least squares at 0.47 (biased by the camera noise);
see ``ERRATA.md`` and notebooks 03-04.

Changes during a run. ``VirtualRobot(..., changes=[(time_s, {name: value}), ...])``
changes build parameters mid-run (a servo wearing out, a wheel picking up
dirt): each change is applied at the first control sample at or after
``time_s`` (sample ``ceil(time_s / control_period)``, times measured from the
sample 0 of :meth:`VirtualRobot.reset`), before that sample's command is
sent, and it acts at the robot at once (no link delay: a servo's gain is the
servo's, so a command already on its way is converted by the new gain when it
arrives). Every :class:`RobotParams` field may change except those in
:data:`paperlib.robot.params.FIXED_IN_RUN` (the time grid, the latencies and the command range).
:meth:`VirtualRobot.reset` (and so :meth:`VirtualRobot.run`) restarts the
schedule from the robot's original build. Without a schedule the robot is
exactly the robot without one (the shipped ``data/`` are unchanged).
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..datasets.schema import COLUMNS
from .params import (
    DEFAULT_PARAMS,
    RobotParams,
    due_build,
    quantise_command,
    schedule_changes,
    wrap_angle,
)

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    from numpy.typing import ArrayLike

__all__ = ["POSE", "VirtualRobot", "step_constants"]

#: Index of the measurement returned by :meth:`VirtualRobot.reset` and :meth:`VirtualRobot.step`.
POSE = ("x", "y", "theta")

def step_constants(p: RobotParams) -> dict[str, float | int]:
    """The time grid and the exact per-step decay factors a simulator of ``p`` steps with.

    One place for the constants that :class:`VirtualRobot` and
    :class:`paperlib.robot.fleet.RobotFleet` step with (each stores them as its
    own ``_<name>`` attributes), so the two stay bit for bit alike.

    Parameters
    ----------
    p : RobotParams
        The build whose integration step [s], latencies [s] and decay factors are used.

    Returns
    -------
    dict of str to float or int
        ``h`` (integration step [s]); ``period_ticks``, ``frame_ticks``,
        ``phase_ticks``, ``camera_ticks``, ``link_ticks`` (control period, frame
        period, frame phase, camera latency, network + transmitter latency
        [integration steps]); ``servo_decay``, ``lin_decay``, ``ang_decay``
        (per-step decay factors [-]) with ``lin_damping`` [N s/m] and
        ``ang_damping`` [N m s]; ``rim_per_unit`` (rim speed per command unit
        [m/s]); ``width_m``, ``height_m`` (the field [m]) and
        ``max_half_extent`` (largest half extent of the footprint [m]).
    """
    h = p.integration_step
    # linear velocity: m dv/dt = c_m (r_R + r_L) - (2 c_m + c_v) v - Fc sgn v
    lin_damping = 2 * p.motor_damping + p.viscous_friction
    # yaw rate: J dw/dt = c_m L/2 (r_L - r_R) - (c_m L^2/2 + c_w) w - Tc sgn w + torque
    ang_damping = p.motor_damping * p.wheel_base ** 2 / 2 + p.angular_viscous_friction
    return {
        "h": h,
        "period_ticks": p.ticks(p.control_period, "control_period"),
        "frame_ticks": p.ticks(1.0 / p.frame_rate, "1/frame_rate"),
        "phase_ticks": p.ticks(p.frame_phase, "frame_phase"),
        "camera_ticks": p.ticks(p.camera_latency, "camera_latency"),
        "link_ticks": (p.ticks(p.network_latency, "network_latency")
                       + p.ticks(p.transmitter_latency, "transmitter_latency")),
        # servo set-point lag, exact for a constant command over one step
        "servo_decay": math.exp(-h / p.servo_time_constant),
        "lin_damping": lin_damping,
        "lin_decay": math.exp(-h * lin_damping / p.mass),
        "ang_damping": ang_damping,
        "ang_decay": math.exp(-h * ang_damping / p.inertia),
        "rim_per_unit": p.wheel_radius * p.servo_speed_per_unit,
        "width_m": p.field_width_px / p.px_per_m_x,
        "height_m": p.field_height_px / p.px_per_m_y,
        # largest half extent of the rotated square (at 45 degrees), with a margin
        "max_half_extent": 0.5 * p.size * math.sqrt(2) * (1 + 1e-9),
    }


class VirtualRobot:
    """The simulated robot with its camera, run one control sample at a time.

    Parameters
    ----------
    params : RobotParams, optional
        Physical parameters; :data:`DEFAULT_PARAMS` when omitted.
    seed : int
        Seed of the camera noise (position and heading). The same seed gives
        bit-identical measurements.
    changes : sequence of (float, mapping of str to Any), optional
        Scheduled changes of the build: ``(time_s, {name: value})`` pairs, each
        applied at the first control sample at or after ``time_s`` [s] (see the
        module docstring and :func:`schedule_changes`), e.g.
        ``[(20.0, {"servo_gain_left": 0.7 * DEFAULT_PARAMS.servo_gain_left})]``
        for the left servo's gain falling by 30 % at 20 s. None or empty: the
        build never changes. A bad name, time or value raises ValueError here;
        a time after the end of the run raises in :meth:`run`.

    Attributes
    ----------
    params : RobotParams
        The build in force now (the original build after :meth:`reset`, then
        changed by the schedule).
    changes : tuple of (float, dict)
        The schedule, ``(time_s [s], {name: value})``, sorted by time.
    dt : float
        Control period [s].
    collisions : int
        Wall collisions (new contacts with a wall) since the last :meth:`reset`.
    k : int
        Index of the current control sample (0 after :meth:`reset`).

    Examples
    --------
    >>> robot = VirtualRobot(seed=1)
    >>> m0 = robot.reset({"x": 200, "y": 150, "theta": 0.0})
    >>> m1 = robot.step(10, 10)          # measurement at sample 1
    >>> data = robot.run([10] * 100, [10] * 100)
    """

    def __init__(self, params: RobotParams | None = None, seed: int = 0, *,
                 changes: Sequence[tuple[float, Mapping[str, Any]]] | None = None) -> None:
        if params is None:
            params = DEFAULT_PARAMS
        if not isinstance(params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {type(params).__name__}; "
                             "build one with RobotParams(...) or DEFAULT_PARAMS.with_changes().")
        self._schedule = schedule_changes(changes, params)
        self.changes = tuple((time_s, change) for _, time_s, change, _ in self._schedule)
        self._base_params = params
        self.params = params
        self.seed = seed
        self.dt = params.control_period
        self._prepare()
        self.reset()

    # -- set-up ---------------------------------------------------------------------------
    def _prepare(self):
        """Time grid and exact per-step decay factors of ``self.params``.

        Everything the simulation caches from the build: called at construction
        and again whenever a scheduled change (or :meth:`reset`) replaces the build.
        """
        for name, value in step_constants(self.params).items():
            setattr(self, f"_{name}", value)

    def _apply_changes(self, build):
        """Put ``build`` in force (a scheduled change due now, :func:`due_build`).

        Replaces the build, recomputes the cached constants (:meth:`_prepare`)
        and converts the commands the servos hold now with the new build.
        """
        self.params = build
        self._prepare()
        self._set_command()

    def _set_command(self):
        """Servo set-points [m/s] of the quantised commands the servos hold now."""
        p = self.params
        rim = self._rim_per_unit
        self._cmd_R = rim * p.servo_gain_right * self._q_R
        self._cmd_L = rim * p.servo_gain_left * self._q_L

    # -- public interface -----------------------------------------------------------------
    def reset(self, initial: Mapping[str, float] | None = None,
              seed: int | None = None) -> pd.Series:
        """Put the robot at rest at ``initial`` and restart the camera noise.

        Parameters
        ----------
        initial : mapping, optional
            Initial pose: ``x``, ``y`` [px], ``theta`` [rad]; missing keys default
            to the field centre and heading 0.
        seed : int, optional
            Seed of the camera noise; the robot's ``seed`` when omitted.

        Returns
        -------
        pandas.Series
            The measurement at sample 0, index ``[x, y, theta]``: a frame of the
            robot at rest (the camera was already running before t = 0).
        """
        if self.params is not self._base_params:       # a schedule changed the build
            self.params = self._base_params
            self._prepare()
        self._next_change = 0
        p = self.params
        start = {"x": p.field_width_px / 2, "y": p.field_height_px / 2, "theta": 0.0}
        if initial is not None:
            unknown = set(initial) - set(start)
            if unknown:
                raise ValueError(f"initial has unknown keys {sorted(unknown)}; "
                                 f"use some of {list(POSE)}.")
            start.update({key: float(value) for key, value in dict(initial).items()})
        if not all(math.isfinite(v) for v in start.values()):
            raise ValueError(f"initial pose must be finite, got {start}.")
        self._rng = np.random.default_rng(self.seed if seed is None else seed)
        self._X = start["x"] / p.px_per_m_x          # m, image x axis
        self._Y = start["y"] / p.px_per_m_y          # m, image y axis (down)
        self._theta = start["theta"]                 # rad, image convention
        hx, hy = self._half_extent(self._theta)
        if not (hx <= self._X <= self._width_m - hx and hy <= self._Y <= self._height_m - hy):
            raise ValueError(
                f"initial pose ({start['x']:.1f}, {start['y']:.1f}) px puts the robot outside "
                f"the {p.field_width_px:g} x {p.field_height_px:g} px field; keep it at least "
                f"{hx * p.px_per_m_x:.1f} px from the side walls and {hy * p.px_per_m_y:.1f} px "
                "from the top and bottom walls.")
        self._v = 0.0            # forward speed [m/s]
        self._w = 0.0            # yaw rate [rad/s], image convention
        self._rim_R = 0.0        # servo set-point rim speeds after the servo lag [m/s]
        self._rim_L = 0.0
        self._tick = 0
        self.k = 0
        self.collisions = 0
        self._contact = [False, False, False, False]   # left, right, top, bottom walls
        # commands on their way to the robot: (arrival tick, right, left) [command units]
        self._commands = deque()
        self._q_R = 0.0          # commands the servos hold now [command units]
        self._q_L = 0.0
        self._cmd_R = 0.0        # their servo set-point rim speeds [m/s]
        self._cmd_L = 0.0
        self._torque = 0.0
        # frames on their way to the host: (arrival tick, x, y, theta)
        self._frames = deque()
        self._last_theta = self._theta
        self._measurement = None
        self._next_frame = self._phase_ticks - self._frame_ticks * (
            (self._camera_ticks + self._phase_ticks) // self._frame_ticks + 1)
        while self._next_frame <= 0:             # frames of the robot at rest before t = 0
            self._capture(self._next_frame)
            self._next_frame += self._frame_ticks
        self._measurement = self._receive()
        return pd.Series(self._measurement, index=list(POSE), dtype=float)

    def step(self, u1: float, u2: float, torque: float = 0.0) -> pd.Series:
        """Send one command pair, simulate one control period, return the new measurement.

        Parameters
        ----------
        u1, u2 : float
            Commands of the right and left motor at the current sample
            [command units]; quantised to integers and saturated to
            ``[command_min, command_max]``.
        torque : float
            External disturbance torque about the vertical axis applied to the
            body during this control period [N m], positive in the direction of
            increasing theta (image convention). It acts at once, without the
            link delay (a push on the robot, not a command). 0.01 N m is about a
            third of the torque of opposite commands of 10.

        Returns
        -------
        pandas.Series
            Index ``[x, y, theta]``: the measurement the vision system delivers
            at the next control sample (``x, y`` in px rounded to whole pixels,
            ``theta`` in rad, unwrapped).
        """
        return pd.Series(self.step_values(u1, u2, torque), index=list(POSE), dtype=float)

    def step_values(self, u1: float, u2: float,
                    torque: float = 0.0) -> tuple[float, float, float]:
        """:meth:`step` returning a plain tuple ``(x, y, theta)`` instead of a Series.

        The same simulation; for loops that call it thousands of times (a
        closed-loop run calls it once per sample, and building a Series costs
        as much as the physics of a sample).

        Parameters
        ----------
        u1, u2 : float
            Commands of the right and left motor [command units] (quantised and
            saturated, see :meth:`step`).
        torque : float
            External disturbance torque during this control period [N m].

        Returns
        -------
        x, y, theta : float
            The measurement at the next control sample: ``x, y`` [px] (whole
            pixels) and ``theta`` [rad] (unwrapped).
        """
        return self._step(u1, u2, torque)

    def run(self, u1: ArrayLike, u2: ArrayLike, initial: Mapping[str, float] | None = None,
            seed: int | None = None) -> pd.DataFrame:
        """Open-loop experiment: :meth:`reset`, then :meth:`step` for every sample.

        Parameters
        ----------
        u1, u2 : array_like
            Command sequences of the right and left motor [command units], same length n.
        initial : mapping, optional
            Initial pose ``x, y`` [px], ``theta`` [rad] (see :meth:`reset`).
        seed : int, optional
            Seed of the camera noise; the robot's ``seed`` when omitted.

        Returns
        -------
        pandas.DataFrame
            Columns ``t, u1, u2, x, y, theta``, n rows; row k holds the time
            ``k * dt`` [s], the (quantised, saturated) commands sent at sample k
            and the measurement at sample k, so ``x_k`` responds to ``u_{k-d}``.

        Raises
        ------
        ValueError
            For bad commands, and when a scheduled change falls after sample
            ``n - 2`` (it could not act on the record).
        """
        u1 = np.asarray(u1, dtype=float)
        u2 = np.asarray(u2, dtype=float)
        if u1.ndim != 1 or u1.shape != u2.shape or len(u1) == 0:
            raise ValueError(f"u1 and u2 must be 1-D sequences of the same non-zero length, "
                             f"got shapes {u1.shape} and {u2.shape}.")
        if not (np.isfinite(u1).all() and np.isfinite(u2).all()):
            raise ValueError("u1 and u2 contain NaN or inf; give finite commands.")
        n = len(u1)
        late = [time_s for sample, time_s, _, _ in self._schedule if sample > n - 2]
        if late:
            raise ValueError(
                f"a change is scheduled at t = {late[0]} s, but this run of {n} samples lasts "
                f"{(n - 1) * self.dt:.6g} s and a change must take effect by its last step "
                f"(t <= {max(n - 2, 0) * self.dt:.6g} s); schedule it earlier or give longer "
                "commands.")
        u1 = quantise_command(u1, self._base_params)
        u2 = quantise_command(u2, self._base_params)
        pose = np.empty((n, 3))
        pose[0] = self.reset(initial, seed).to_numpy()
        for k in range(n - 1):
            pose[k + 1] = self._step(u1[k], u2[k], 0.0)
        data = np.column_stack([np.arange(n) * self.dt, u1, u2, pose])
        return pd.DataFrame(data, columns=list(COLUMNS))

    def true_pose(self) -> pd.Series:
        """The robot's actual pose now, without camera delay or noise: ``x, y`` [px], ``theta``.

        Returns
        -------
        pandas.Series
            Index ``[x, y, theta]``: ``x, y`` [px] (not rounded), ``theta`` [rad].
        """
        return pd.Series(self.true_values(), index=list(POSE), dtype=float)

    def true_values(self) -> tuple[float, float, float]:
        """:meth:`true_pose` as a plain tuple ``(x, y, theta)`` [px, px, rad].

        Returns
        -------
        x, y, theta : float
            Actual position [px] (not rounded) and heading [rad].
        """
        p = self.params
        return (self._X * p.px_per_m_x, self._Y * p.px_per_m_y, self._theta)

    # -- the simulation ---------------------------------------------------------------------
    def _step(self, u1, u2, torque):
        """One control period; returns the measurement tuple at the next sample."""
        u1 = float(u1)
        u2 = float(u2)
        torque = float(torque)
        if not (math.isfinite(u1) and math.isfinite(u2) and math.isfinite(torque)):
            raise ValueError(f"commands and torque must be finite, got u1={u1}, u2={u2}, "
                             f"torque={torque}.")
        build, self._next_change = due_build(self._schedule, self._next_change, self.k)
        if build is not None:
            self._apply_changes(build)
        p = self.params
        q1 = min(max(float(round(u1)), p.command_min), p.command_max)   # half to even
        q2 = min(max(float(round(u2)), p.command_min), p.command_max)
        self._commands.append((self._tick + self._link_ticks, q1, q2))
        self._torque = torque
        end = self._tick + self._period_ticks
        while self._tick < end:
            if self._commands and self._commands[0][0] <= self._tick:
                while self._commands and self._commands[0][0] <= self._tick:
                    _, self._q_R, self._q_L = self._commands.popleft()
                self._set_command()
            self._integrate()
            self._tick += 1
            if self._tick == self._next_frame:
                self._capture(self._tick)
                self._next_frame += self._frame_ticks
        self.k += 1
        self._measurement = self._receive()
        return self._measurement

    def _integrate(self):
        """Advance the continuous-time state by one integration step.

        Hand-written because no library integrates a hybrid system (dead time,
        sticking friction, wall impacts) at this cost: the linear parts are
        integrated exactly for inputs held over the step, the pose by the
        midpoint rule.
        """
        p = self.params
        h = self._h
        a = self._servo_decay
        rim_R = self._rim_R * a + self._cmd_R * (1 - a)
        rim_L = self._rim_L * a + self._cmd_L * (1 - a)
        mean_R = 0.5 * (self._rim_R + rim_R)
        mean_L = 0.5 * (self._rim_L + rim_L)
        self._rim_R, self._rim_L = rim_R, rim_L
        drive = p.motor_damping * (mean_R + mean_L)                       # N
        v = _first_order(self._v, drive, p.coulomb_friction, self._lin_damping, self._lin_decay)
        turn = p.motor_damping * p.wheel_base / 2 * (mean_L - mean_R) + self._torque   # N m
        w = _first_order(self._w, turn, p.angular_coulomb_friction, self._ang_damping,
                         self._ang_decay)
        v_mid = 0.5 * (self._v + v)
        turned = 0.5 * h * (self._w + w)
        theta_mid = self._theta + 0.5 * turned
        self._theta += turned
        self._X += h * v_mid * math.cos(theta_mid)
        self._Y += h * v_mid * math.sin(theta_mid)
        self._v, self._w = v, w
        self._walls()

    def _half_extent(self, theta):
        """Half extent [m] of the rotated square along the x and y axes."""
        half = 0.5 * self.params.size * (abs(math.cos(theta)) + abs(math.sin(theta)))
        return half, half

    def _walls(self):
        """Keep the robot inside the field; a new contact moving into a wall is a collision.

        The wheels do not slip sideways, so the impulse of the wall changes only
        the forward speed: ``v <- v (1 - (1 + e) n_h^2)`` with ``n_h`` the
        component of the heading along the wall normal and ``e`` the restitution.
        """
        r = self._max_half_extent
        if r <= self._X <= self._width_m - r and r <= self._Y <= self._height_m - r:
            # clear of every wall whatever the heading: the common case, checked cheaply
            self._contact = [False, False, False, False]
            return
        e = self.params.wall_restitution
        hx, hy = self._half_extent(self._theta)
        c, s = math.cos(self._theta), math.sin(self._theta)
        checks = ((self._X < hx, c < 0, 0), (self._X > self._width_m - hx, c > 0, 1),
                  (self._Y < hy, s < 0, 2), (self._Y > self._height_m - hy, s > 0, 3))
        for outside, heading_out, wall in checks:
            if not outside:
                self._contact[wall] = False
                continue
            if wall == 0:
                self._X = hx
            elif wall == 1:
                self._X = self._width_m - hx
            elif wall == 2:
                self._Y = hy
            else:
                self._Y = self._height_m - hy
            normal = c if wall < 2 else s
            if (self._v > 0) == heading_out and self._v != 0:    # moving into the wall
                self._v *= 1 - (1 + e) * normal * normal
                if not self._contact[wall]:
                    self.collisions += 1
            self._contact[wall] = True

    def _capture(self, tick):
        """Take a frame at ``tick``: noisy, rounded pixels and a noisy unwrapped heading."""
        p = self.params
        noise = self._rng.standard_normal(3)
        x = round(self._X * p.px_per_m_x + p.position_noise_px * noise[0])
        y = round(self._Y * p.px_per_m_y + p.position_noise_px * noise[1])
        # the vision system measures the heading modulo 2 pi and unwraps it
        wrapped = wrap_angle(self._theta + p.heading_noise_rad * noise[2])
        theta = self._last_theta + wrap_angle(wrapped - self._last_theta)
        self._last_theta = theta
        self._frames.append((tick + self._camera_ticks, float(x), float(y), theta))

    def _receive(self):
        """The latest frame that has arrived at the control host by now."""
        latest = None
        while self._frames and self._frames[0][0] <= self._tick:
            latest = self._frames.popleft()
        if latest is None:
            return self._measurement
        return latest[1:]


def _first_order(x, force, coulomb, damping, decay):
    """Exact step of ``M dx/dt = force - damping x - coulomb sgn(x)`` with sticking.

    ``decay = exp(-h damping / M)``. A body at rest stays at rest while
    ``|force| <= coulomb``; a body whose speed would cross zero stops there
    unless the force can overcome the dry friction.
    """
    if x == 0.0:
        if abs(force) <= coulomb:
            return 0.0
        return math.copysign(abs(force) - coulomb, force) / damping * (1 - decay)
    sign = 1.0 if x > 0 else -1.0
    new = x * decay + (force - coulomb * sign) / damping * (1 - decay)
    if new * sign < 0:              # crossed zero within the step
        if abs(force) <= coulomb:
            return 0.0
        return math.copysign(abs(force) - coulomb, force) / damping * (1 - decay)
    return new
