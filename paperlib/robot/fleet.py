"""Several simulated robots of one build, stepped in lockstep and seen by one camera.

:class:`RobotFleet` is :class:`paperlib.robot.VirtualRobot` for ``n`` robots at
once: the same physics, link delays, walls and camera, with the state of every
robot in numpy arrays and one time grid for all. All robots share the
parameters, so the camera takes every frame at the same instant for all of
them and a frame reaches the control host for all of them at once: **one
frame serves all**. Each robot has its own camera-noise seed (the position
noise of a blob in the image is independent from blob to blob) and its own
initial pose.

Two uses:

* *a fleet in one field* (:mod:`paperlib.position.runs`, several robots
  swapping places): the robots share the field walls but, as in the paper's
  set-up, the simulation knows nothing of contacts between robots; whether
  two footprints overlap is checked afterwards with :func:`footprints_overlap`;
* *many independent trials in lockstep* (a sweep over seeds and controllers):
  one robot per trial, each alone in its own field.

Why a second implementation of the robot: the robot's physics runs 27
integration steps per control sample in Python, about 0.3 ms per sample per
robot on a laptop; a sweep of 90 closed loops of 300 samples would spend 10 s
in that loop. Stepping the batch with numpy costs about the same per sample
for 1 robot as for 100. No library integrates this hybrid system (dead time,
sticking friction, wall impacts), so it is written here, operation for
operation as in ``VirtualRobot._integrate``; ``tests/test_fleet.py`` checks
that a fleet reproduces the single robot, measurement for measurement.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from .params import DEFAULT_PARAMS, RobotParams, due_build, schedule_changes, wrap_angle
from .virtual import step_constants

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    from numpy.typing import ArrayLike

__all__ = ["RobotFleet", "footprint_corners", "footprints_overlap"]

#: Frames of camera noise drawn per refill of each robot's buffer.
_NOISE_BLOCK = 512


class RobotFleet:
    """``n`` robots with identical parameters, stepped together one control period at a time.

    Parameters
    ----------
    n : int
        Number of robots.
    params : RobotParams, optional
        The build of every robot (:data:`paperlib.robot.DEFAULT_PARAMS` by default).
    seeds : sequence of int, optional
        Camera-noise seed of each robot (length ``n``); default ``0 .. n - 1``.
        Robot ``i`` with seed ``s`` gives the same measurements, bit for bit,
        as ``VirtualRobot(params, seed=s)`` fed the same commands.
    extra_delay : sequence of int, optional
        Whole control samples of dead time added to each robot's command link
        (default 0): robot ``i`` behaves as a VirtualRobot whose
        ``network_latency`` is longer by ``extra_delay[i] * control_period``.
        This lets robots with different dead times run in one batch.
    changes : sequence of (float, mapping of str to Any), optional
        Scheduled changes of the build, the same for every robot:
        ``(time_s, {name: value})`` pairs, each applied at the first control
        sample at or after ``time_s`` [s], as in
        :class:`paperlib.robot.VirtualRobot` (robot ``i`` stays bit for bit
        ``VirtualRobot(params, seed=seeds[i], changes=changes)``). Validated by
        :func:`paperlib.robot.params.schedule_changes` (ValueError). The fleet has
        no ``run``, so a time after the end of the caller's loop is never applied.

    Attributes
    ----------
    params : RobotParams
        The build in force now (the original after :meth:`reset`).
    dt : float
        Control period [s].
    k : int
        Index of the current control sample.
    collisions : numpy.ndarray
        Wall collisions of each robot since :meth:`reset`, shape ``(n,)``.

    Examples
    --------
    >>> fleet = RobotFleet(3, seeds=[0, 1, 2])
    >>> m0 = fleet.reset([[100, 100, 0.0], [200, 100, 0.0], [300, 100, 0.0]])
    >>> m1 = fleet.step_values([10, 10, 0], [10, -10, 0])   # shape (3, 3): x, y, theta
    """

    def __init__(self, n: int, params: RobotParams | None = None,
                 seeds: Sequence[int] | None = None,
                 extra_delay: Sequence[int] | None = None, *,
                 changes: Sequence[tuple[float, Mapping[str, Any]]] | None = None) -> None:
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a whole number of robots >= 1, got {n!r}.")
        self.n = int(n)
        params = DEFAULT_PARAMS if params is None else params
        if not isinstance(params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {type(params).__name__}.")
        seeds = list(range(self.n)) if seeds is None else [int(s) for s in seeds]
        if len(seeds) != self.n:
            raise ValueError(f"seeds has {len(seeds)} entries for {self.n} robots; give one "
                             "camera seed per robot.")
        extra = np.zeros(self.n, dtype=int) if extra_delay is None \
            else np.asarray(extra_delay)
        if extra.shape != (self.n,) or (extra != np.round(extra)).any() or (extra < 0).any():
            raise ValueError(f"extra_delay must hold one whole number of samples >= 0 per robot "
                             f"({self.n}), got {extra_delay!r}.")
        self.extra_delay = extra.astype(int)
        self._schedule = schedule_changes(changes, params)
        self.changes = tuple((time_s, change) for _, time_s, change, _ in self._schedule)
        self._base_params = params
        self.params = params
        self.seeds = seeds
        self.dt = params.control_period
        self._robots = np.arange(self.n)
        self._prepare()
        self.reset()

    def _prepare(self):
        """Every constant the simulation caches from ``self.params``.

        Called at construction and whenever a scheduled change (or :meth:`reset`)
        replaces the build.
        """
        p = self.params
        for name, value in step_constants(p).items():   # the robot's own constants
            setattr(self, f"_{name}", value)
        self._turn_arm = p.motor_damping * p.wheel_base / 2
        self._drive_gain = p.motor_damping
        # per-row constants of the stacked forward-speed (row 0) and yaw-rate (row 1) lags
        self._coulomb = np.array([[p.coulomb_friction], [p.angular_coulomb_friction]])
        self._damping = np.array([[self._lin_damping], [self._ang_damping]])
        self._decay = np.array([[self._lin_decay], [self._ang_decay]])
        self._one_minus_decay = 1 - self._decay
        full = (2, self.n)
        self._coulomb_full = np.broadcast_to(self._coulomb, full).copy()
        self._damping_full = np.broadcast_to(self._damping, full).copy()
        self._one_minus_decay_full = np.broadcast_to(self._one_minus_decay, full).copy()

    def _apply_changes(self, build):
        """Put ``build`` in force (a scheduled change due now); refresh what is cached."""
        self.params = build
        self._prepare()
        self._set_command()

    def _set_command(self):
        """Servo set-points [m/s] (and their per-step share) of the commands held now."""
        p = self.params
        rim = self._rim_per_unit
        self._cmd = np.stack([rim * p.servo_gain_right * self._q[0],
                              rim * p.servo_gain_left * self._q[1]])
        self._cmd_share = self._cmd * (1 - self._servo_decay)

    # -- public interface -----------------------------------------------------------------
    _walls_far = False

    def reset(self, initial: ArrayLike | None = None) -> np.ndarray:
        """Put every robot at rest at its initial pose and restart the camera noise.

        Parameters
        ----------
        initial : array_like, optional
            Shape ``(n, 3)``: ``x, y`` [px] and ``theta`` [rad] of each robot
            (or one row for all); default the field centre, heading 0.

        Returns
        -------
        numpy.ndarray
            Shape ``(n, 3)``: the measurement at sample 0.
        """
        if self.params is not self._base_params:       # a schedule changed the build
            self.params = self._base_params
            self._prepare()
        self._next_change = 0
        p = self.params
        if initial is None:
            initial = [p.field_width_px / 2, p.field_height_px / 2, 0.0]
        start = np.array(np.broadcast_to(np.asarray(initial, dtype=float), (self.n, 3)))
        if not np.isfinite(start).all():
            raise ValueError("initial poses must be finite numbers: x, y [px], theta [rad].")
        self._X = start[:, 0] / p.px_per_m_x
        self._Y = start[:, 1] / p.px_per_m_y
        self._theta = start[:, 2].copy()
        hx = self._half_extent(self._theta)
        inside = (hx <= self._X) & (self._X <= self._width_m - hx) \
            & (hx <= self._Y) & (self._Y <= self._height_m - hx)
        if not inside.all():
            i = int(np.flatnonzero(~inside)[0])
            raise ValueError(f"initial pose of robot {i} ({start[i, 0]:.1f}, {start[i, 1]:.1f}) px "
                             f"puts it outside the {p.field_width_px:g} x {p.field_height_px:g} "
                             "px field; move it away from the walls.")
        zeros = np.zeros(self.n)
        self._vw = np.zeros((2, self.n))       # forward speed [m/s], yaw rate [rad/s]
        self._rim = np.zeros((2, self.n))      # right, left servo set-points after the lag [m/s]
        self._q = np.zeros((2, self.n))        # right, left commands held [command units]
        self._cmd = np.zeros((2, self.n))      # right, left rim speeds commanded [m/s]
        self._cmd_share = np.zeros((2, self.n))
        self._force = np.zeros((2, self.n))
        self._torque = zeros.copy()
        self._tick = 0
        self.k = 0
        self.collisions = np.zeros(self.n, dtype=int)
        self._contact = np.zeros((self.n, 4), dtype=bool)
        self._commands = deque()
        # commands sent but held back by the extra delay: ring of the last E + 1 pairs
        self._held = np.zeros((int(self.extra_delay.max()) + 1, 2, self.n))
        self._held_at = 0
        self._frames = deque()
        self._rngs = [np.random.default_rng(s) for s in self.seeds]
        self._noise = np.empty((self.n, 0, 3))
        self._noise_used = 0
        self._last_theta = self._theta.copy()
        self._measurement = None
        self._next_frame = self._phase_ticks - self._frame_ticks * (
            (self._camera_ticks + self._phase_ticks) // self._frame_ticks + 1)
        while self._next_frame <= 0:
            self._capture(self._next_frame)
            self._next_frame += self._frame_ticks
        self._measurement = self._receive()
        return self._measurement.copy()

    def step_values(self, u1: ArrayLike, u2: ArrayLike,
                    torque: ArrayLike = 0.0) -> np.ndarray:
        """Send one command pair to every robot, simulate one control period.

        Parameters
        ----------
        u1, u2 : array_like
            Right and left motor commands of each robot, shape ``(n,)`` or
            scalar [command units]; rounded (half to even) and saturated to the
            command range, as the transmitter does.
        torque : array_like
            Disturbance torque about each robot's vertical axis during this
            period [N m] (see :meth:`paperlib.robot.VirtualRobot.step`).

        Returns
        -------
        numpy.ndarray
            Shape ``(n, 3)``: ``x, y`` [px, whole pixels] and ``theta`` [rad,
            unwrapped] as the vision system delivers them at the next sample.
        """
        build, self._next_change = due_build(self._schedule, self._next_change, self.k)
        if build is not None:
            self._apply_changes(build)
        p = self.params
        u1 = np.broadcast_to(np.asarray(u1, dtype=float), (self.n,))
        u2 = np.broadcast_to(np.asarray(u2, dtype=float), (self.n,))
        torque = np.broadcast_to(np.asarray(torque, dtype=float), (self.n,))
        if not (np.isfinite(u1).all() and np.isfinite(u2).all() and np.isfinite(torque).all()):
            raise ValueError("commands and torques must be finite numbers.")
        q1 = np.clip(np.rint(u1), p.command_min, p.command_max)
        q2 = np.clip(np.rint(u2), p.command_min, p.command_max)
        if self._held.shape[0] > 1:
            size = self._held.shape[0]
            self._held_at = (self._held_at + 1) % size
            self._held[self._held_at] = q1, q2
            rows = (self._held_at - self.extra_delay) % size
            q1, q2 = self._held[rows, 0, self._robots], self._held[rows, 1, self._robots]
        # commands in flight are held in command units, converted by the servos on arrival
        self._commands.append((self._tick + self._link_ticks, np.stack([q1, q2])))
        self._torque = torque.copy()
        end = self._tick + self._period_ticks
        # far from every wall for the whole period: skip the per-tick wall check
        self._walls_far = self._far_from_walls()
        if self._walls_far:
            self._contact[:] = False
        while self._tick < end:
            if self._commands and self._commands[0][0] <= self._tick:
                while self._commands and self._commands[0][0] <= self._tick:
                    self._q = self._commands.popleft()[1]
                self._set_command()
            self._integrate()
            self._tick += 1
            if self._tick == self._next_frame:
                self._capture(self._tick)
                self._next_frame += self._frame_ticks
        self.k += 1
        self._measurement = self._receive()
        return self._measurement.copy()

    def run(self, u1: ArrayLike, u2: ArrayLike, initial: ArrayLike | None = None
            ) -> np.ndarray:
        """Open-loop experiments on every robot: :meth:`reset`, then a step per sample.

        The fleet's :meth:`paperlib.robot.VirtualRobot.run`: robot ``i`` of the result
        is ``VirtualRobot(params, seed=seeds[i], changes=changes).run(u1[:, i], u2[:, i])``
        (its ``x, y, theta`` columns).

        Parameters
        ----------
        u1, u2 : array_like
            Commands of the right and left motors [command units], shape ``(n, N)``
            (or ``(n,)``, the same for every robot); row ``k`` is sent at sample ``k``.
        initial : array_like, optional
            Initial poses, as :meth:`reset`.

        Returns
        -------
        numpy.ndarray
            Shape ``(n, N, 3)``: the measurement ``x, y`` [px], ``theta`` [rad] at each
            sample, so row ``k`` responds to the commands of row ``k - d``.
        """
        u1 = np.asarray(u1, dtype=float)
        u2 = np.asarray(u2, dtype=float)
        if u1.ndim == 1:
            u1 = np.broadcast_to(u1[:, None], (u1.size, self.n))
        if u2.ndim == 1:
            u2 = np.broadcast_to(u2[:, None], (u2.size, self.n))
        if u1.shape != u2.shape or u1.shape[1:] != (self.n,) or u1.shape[0] == 0:
            raise ValueError(f"u1 and u2 must have shape (n, {self.n}) (or (n,)), got "
                             f"{u1.shape} and {u2.shape}.")
        poses = np.empty((u1.shape[0], self.n, 3))
        poses[0] = self.reset(initial)
        for k in range(u1.shape[0] - 1):
            poses[k + 1] = self.step_values(u1[k], u2[k])
        return poses

    def true_values(self) -> np.ndarray:
        """Actual poses now, without camera delay or noise: ``(n, 3)``, ``x, y`` [px], ``theta``.

        Returns
        -------
        numpy.ndarray
            Shape ``(n, 3)``, one row per robot: ``x, y`` [px] (not rounded), ``theta`` [rad].
        """
        p = self.params
        return np.column_stack([self._X * p.px_per_m_x, self._Y * p.px_per_m_y, self._theta])

    # -- the simulation (operation for operation as VirtualRobot) ------------------------
    def _integrate(self):
        # rows of the stacked arrays: 0 = right wheel / forward speed, 1 = left wheel / yaw rate;
        # in-place where VirtualRobot builds a new value: the same operations, fewer arrays
        rim_old = self._rim
        rim = rim_old * self._servo_decay
        rim += self._cmd_share                      # cmd (1 - a), set when a command arrives
        mean = rim_old + rim
        mean *= 0.5
        self._rim = rim
        force = self._force
        np.add(mean[0], mean[1], out=force[0])
        force[0] *= self._drive_gain
        np.subtract(mean[1], mean[0], out=force[1])
        force[1] *= self._turn_arm
        force[1] += self._torque
        vw = _first_order(self._vw, force, self._coulomb, self._damping, self._decay,
                          self._one_minus_decay, self._coulomb_full, self._damping_full,
                          self._one_minus_decay_full)
        mid = self._vw + vw
        mid *= 0.5                                  # v_mid (row 0); half the yaw rate sum
        mid *= self._h                              # step (row 0) and turned (row 1)
        theta_mid = mid[1] * 0.5
        theta_mid += self._theta
        self._theta = self._theta + mid[1]
        along = np.cos(theta_mid)
        along *= mid[0]
        self._X += along
        along = np.sin(theta_mid, out=along)
        along *= mid[0]
        self._Y += along
        self._vw = vw
        if not self._walls_far:
            self._walls()

    def _half_extent(self, theta):
        return 0.5 * self.params.size * (np.abs(np.cos(theta)) + np.abs(np.sin(theta)))

    def _far_from_walls(self):
        """True if no robot can reach a wall's check band within the coming control period.

        Over the period a robot's forward speed stays below the largest of its
        present speed, its servos' set-points and every command that can
        arrive (a first-order lag never overshoots its input, and the drive is
        the mean of the two rims times ``2 c_m / (2 c_m + c_v) < 1``).
        """
        p = self.params
        rim = abs(self._rim_per_unit) * max(p.servo_gain_right, p.servo_gain_left)
        bound = max(float(np.abs(self._vw[0]).max()), float(np.abs(self._rim).max()),
                    float(np.abs(self._cmd).max()),
                    rim * max((float(np.abs(q).max()) for _, q in self._commands), default=0.0))
        r = self._max_half_extent + bound * self.params.control_period * 1.01
        return bool(self._X.min() >= r and self._X.max() <= self._width_m - r
                    and self._Y.min() >= r and self._Y.max() <= self._height_m - r)

    def _walls(self):
        r = self._max_half_extent
        clear = (r <= self._X) & (self._X <= self._width_m - r) \
            & (r <= self._Y) & (self._Y <= self._height_m - r)
        if clear.all():
            self._contact[:] = False
            return
        self._contact[clear] = False
        near = np.flatnonzero(~clear)
        e = self.params.wall_restitution
        theta = self._theta[near]
        hx = self._half_extent(theta)
        c, s = np.cos(theta), np.sin(theta)
        X, Y, v = self._X[near], self._Y[near], self._vw[0, near]
        contact = self._contact[near]
        for wall in range(4):
            if wall == 0:
                outside, heading_out, normal = X < hx, c < 0, c
            elif wall == 1:
                outside, heading_out, normal = X > self._width_m - hx, c > 0, c
            elif wall == 2:
                outside, heading_out, normal = Y < hx, s < 0, s
            else:
                outside, heading_out, normal = Y > self._height_m - hx, s > 0, s
            bound = {0: hx, 1: self._width_m - hx, 2: hx, 3: self._height_m - hx}[wall]
            if not outside.any():
                contact[:, wall] = False
                continue
            if wall < 2:
                X = np.where(outside, bound, X)
            else:
                Y = np.where(outside, bound, Y)
            into = outside & ((v > 0) == heading_out) & (v != 0)
            v = np.where(into, v * (1 - (1 + e) * normal * normal), v)
            self.collisions[near[into & ~contact[:, wall]]] += 1
            contact[:, wall] = outside
        self._X[near], self._Y[near], self._vw[0, near] = X, Y, v
        self._contact[near] = contact

    def _normals(self):
        """The next frame's three standard normals of every robot, shape ``(n, 3)``."""
        if self._noise_used == self._noise.shape[1]:
            self._noise = np.stack([g.standard_normal((_NOISE_BLOCK, 3)) for g in self._rngs])
            self._noise_used = 0
        out = self._noise[:, self._noise_used]
        self._noise_used += 1
        return out

    def _capture(self, tick):
        p = self.params
        noise = self._normals()
        x = np.rint(self._X * p.px_per_m_x + p.position_noise_px * noise[:, 0])
        y = np.rint(self._Y * p.px_per_m_y + p.position_noise_px * noise[:, 1])
        wrapped = wrap_angle(self._theta + p.heading_noise_rad * noise[:, 2])
        theta = self._last_theta + wrap_angle(wrapped - self._last_theta)
        self._last_theta = theta
        self._frames.append((tick + self._camera_ticks, np.column_stack([x, y, theta])))

    def _receive(self):
        latest = None
        while self._frames and self._frames[0][0] <= self._tick:
            latest = self._frames.popleft()
        if latest is None:
            return self._measurement
        return latest[1]


def _first_order(x, force, coulomb, damping, decay, one_minus_decay, coulomb_full,
                 damping_full, one_minus_decay_full):
    """Exact step of ``M dx/dt = force - damping x - coulomb sgn(x)`` with sticking, per robot.

    As ``paperlib.robot._first_order``, elementwise (``one_minus_decay`` is
    ``1 - decay``; the ``*_full`` arrays are the constants broadcast to the
    state's shape); the sticking branch is evaluated only when a body is at
    rest or would cross zero speed.
    """
    sign = np.where(x > 0, 1.0, -1.0)
    new = x * decay + (force - coulomb * sign) / damping * one_minus_decay
    restart = (x == 0.0) | (new * sign < 0)
    if restart.any():
        size = np.abs(force)
        start = np.copysign(size - coulomb_full, force) / damping_full * one_minus_decay_full
        new = np.where(restart, np.where(size <= coulomb_full, 0.0, start), new)
    return new


# ------------------------------------------------------------------ footprints in the image
def footprint_corners(poses: ArrayLike, params: RobotParams = DEFAULT_PARAMS) -> np.ndarray:
    """Corners of each robot's square footprint, in metres (image axes, y down).

    Parameters
    ----------
    poses : array_like
        Shape ``(..., 3)``: ``x, y`` [px], ``theta`` [rad].
    params : RobotParams
        Supplies the robot size and the camera scales.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 4, 2)`` [m].
    """
    poses = np.asarray(poses, dtype=float)
    centre = np.stack([poses[..., 0] / params.px_per_m_x, poses[..., 1] / params.px_per_m_y], -1)
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    half = 0.5 * params.size
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * half
    dx = local[:, 0] * c[..., None] - local[:, 1] * s[..., None]
    dy = local[:, 0] * s[..., None] + local[:, 1] * c[..., None]
    return centre[..., None, :] + np.stack([dx, dy], -1)


def footprints_overlap(pose_a: ArrayLike, pose_b: ArrayLike,
                       params: RobotParams = DEFAULT_PARAMS) -> np.ndarray:
    """Whether two robots' square footprints overlap (separating-axis test), per sample.

    Parameters
    ----------
    pose_a, pose_b : array_like
        Shape ``(..., 3)``: ``x, y`` [px], ``theta`` [rad] of the two robots.
    params : RobotParams
        Robot size [m] and camera scales [px/m].

    Returns
    -------
    numpy.ndarray of bool
        True where the two squares share area (touching edges count as overlap).
    """
    a = footprint_corners(pose_a, params)
    b = footprint_corners(pose_b, params)
    separated = np.zeros(a.shape[:-2], dtype=bool)
    for corners in (a, b):
        for i in range(2):                       # two edge normals per square
            edge = corners[..., i + 1, :] - corners[..., i, :]
            axis = np.stack([-edge[..., 1], edge[..., 0]], -1)
            pa = np.einsum("...kj,...j->...k", a, axis)
            pb = np.einsum("...kj,...j->...k", b, axis)
            separated |= (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
    return ~separated
