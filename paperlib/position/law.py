"""Position control of the differential drive seen by the camera: a nonlinear law for the unicycle.

The law is the polar-coordinate go-to-goal law of Aicardi, Casalino, Bicchi
and Balestrino, *Closed loop steering of unicycle-like vehicles via Lyapunov
techniques*, IEEE Robotics & Automation Magazine 2(1), 27-35, 1995 (the
form without a final heading; see also Siegwart and Nourbakhsh,
*Introduction to Autonomous Mobile Robots*, sec. 3.6). With ``rho`` the
distance to the goal and ``alpha`` the angle from the heading to the goal,
Aicardi et al.'s law is ``v = k_rho rho cos(alpha)``, ``omega = k_alpha alpha +
k_rho cos(alpha) sin(alpha)``. This package caps the speed at ``v_max`` (an
addition, not theirs: far from the goal ``k_rho rho`` would exceed what the
wheels can give) and lets the turn use the same capped speed::

    v     = min(v_max, k_rho rho) cos(alpha)
    omega = k_alpha alpha + (v / rho) sin(alpha)

which is their law wherever ``k_rho rho <= v_max``. For a fixed goal
``d alpha / dt = v sin(alpha) / rho - omega``, so the second term cancels the
bearing drift and the heading error decays exactly as designed,
``alpha(t) = alpha(0) exp(-k_alpha t)``, whatever the speed, capped or not;
``d rho / dt = -v cos(alpha) <= 0``, so the distance never grows. (Aicardi
et al. derive it from the Lyapunov function ``rho^2 / 2 + alpha^2 / 2``.)
``v / rho`` is computed as ``min(v_max / rho, k_rho) cos(alpha)``, finite at
the goal.

Behind a dead time the exact decay is lost: :func:`heading_loop_root` gives
the linearised heading loop's largest root on the theta line of eq. (5), and
:func:`unstable_radius` the distance to a waypoint within which that loop is
unstable (the bearing term ``v / rho`` grows as the waypoint nears).

Coordinates are the image's (x right, y down, theta from the x axis towards
the y axis, the convention of the data schema). The camera has different
scales along x and y, and the vision system reports theta in metric axes,
so the law works in *isotropic* image coordinates ``(x, y * s_x / s_y)``
[px along x]; distances and speeds below are in those units.

:class:`WheelMap` turns ``(v, omega)`` into the robot's integer wheel
commands with the steady gains of the identified model (eq. 5), saturated
with priority to turning. :class:`WaypointFollower` drives ``n`` robots
through waypoints, switching to the next one within an acceptance radius,
with an optional avoidance rule for several robots in one field
(:func:`vortex_avoidance`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..model import PAPER_MODEL, RobotModel
from ..robot import DEFAULT_PARAMS, RobotParams, quantise_command, wrap_angle

__all__ = ["WaypointFollower", "WheelMap", "check_waypoints", "polar_law", "unicycle_go_to",
           "vortex_avoidance"]


def polar_law(position: ArrayLike, theta: ArrayLike, goal: ArrayLike, k_rho: float,
              k_alpha: float, v_max: float, direction: ArrayLike | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The go-to-goal law of Aicardi et al. (1995) for ``n`` unicycles, its speed capped.

    ``v = min(v_max, k_rho rho) cos(alpha)`` (the cap is this package's addition,
    see the module's docstring), ``omega = k_alpha alpha + (v / rho) sin(alpha)``.

    Parameters
    ----------
    position : array_like
        Shape ``(n, 2)`` (or ``(2,)``): robot positions in isotropic
        coordinates [px].
    theta : array_like
        Headings [rad], shape ``(n,)``.
    goal : array_like
        Goals, shape ``(n, 2)`` or ``(2,)`` [px].
    k_rho : float
        Speed per unit of distance [1/s].
    k_alpha : float
        Decay rate of the heading error [1/s].
    v_max : float
        Largest forward speed [px/s].
    direction : array_like, optional
        Shape ``(n, 2)``: a direction to steer along instead of the bearing
        to the goal (an avoidance rule's); ``alpha`` is then measured to it.

    Returns
    -------
    v : numpy.ndarray
        Forward speed [px/s], shape ``(n,)``.
    omega : numpy.ndarray
        Heading rate [rad/s] (image convention: positive turns from x towards y).
    rho, alpha : numpy.ndarray
        Distance to the goal [px] and heading error [rad].
    """
    for name, value in (("k_rho", k_rho), ("k_alpha", k_alpha), ("v_max", v_max)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}.")
    position = np.atleast_2d(np.asarray(position, dtype=float))
    goal = np.broadcast_to(np.asarray(goal, dtype=float), position.shape)
    delta = goal - position
    rho = np.hypot(delta[:, 0], delta[:, 1])
    aim = delta if direction is None else np.asarray(direction, dtype=float)
    alpha = wrap_angle(np.arctan2(aim[:, 1], aim[:, 0]) - np.asarray(theta, dtype=float))
    with np.errstate(divide="ignore"):
        rate = np.minimum(v_max / rho, k_rho)          # min(v_max, k_rho rho) / rho, finite at 0
    v = np.minimum(v_max, k_rho * rho) * np.cos(alpha)
    omega = k_alpha * alpha + rate * np.cos(alpha) * np.sin(alpha)
    return v, omega, rho, alpha


def unicycle_go_to(start: ArrayLike, goal: ArrayLike, k_rho: float, k_alpha: float,
                   v_max: float, duration: float, dt: float = 1e-3) -> dict[str, np.ndarray]:
    """The law on the ideal unicycle (no delay, no noise, no quantisation), integrated finely.

    The reference for the closed form: ``alpha(t) = alpha(0) exp(-k_alpha t)``.
    Integrated with the classical fourth-order Runge-Kutta method (a few lines,
    and it keeps the test independent of any robot code).

    Parameters
    ----------
    start : tuple
        ``(x, y, theta)`` [px, px, rad] in isotropic coordinates.
    goal : tuple
        ``(x, y)`` [px].
    k_rho, k_alpha, v_max : float
        Gains of :func:`polar_law`.
    duration, dt : float
        Length and step of the integration [s].

    Returns
    -------
    dict
        ``t`` [s] and, per sample, ``x, y, theta, rho, alpha``.
    """
    goal = np.asarray(goal, dtype=float)

    def field(state):
        """Time derivative of the unicycle state under :func:`polar_law`.

        Parameters
        ----------
        state : numpy.ndarray, shape (3,)
            ``x, y`` [px] and ``theta`` [rad].

        Returns
        -------
        numpy.ndarray, shape (3,)
            ``dx/dt, dy/dt`` [px/s] and ``dtheta/dt`` [rad/s].
        """
        v, omega, _, _ = polar_law(state[None, :2], state[2:3], goal, k_rho, k_alpha, v_max)
        return np.array([v[0] * math.cos(state[2]), v[0] * math.sin(state[2]), omega[0]])

    n = int(round(duration / dt)) + 1
    states = np.empty((n, 3))
    states[0] = start
    for k in range(n - 1):
        s = states[k]
        k1 = field(s)
        k2 = field(s + 0.5 * dt * k1)
        k3 = field(s + 0.5 * dt * k2)
        k4 = field(s + dt * k3)
        states[k + 1] = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    _, _, rho, alpha = polar_law(states[:, :2], states[:, 2], goal, k_rho, k_alpha, v_max)
    return {"t": np.arange(n) * dt, "x": states[:, 0], "y": states[:, 1],
            "theta": states[:, 2], "rho": rho, "alpha": alpha}


class WheelMap:
    """``(v, omega)`` to integer wheel commands through the steady gains of a model.

    In steady state a line of eq. (4) moves ``b1 u1 + b2 u2`` divided by
    ``1 - p`` per sample (``p`` its velocity pole, :meth:`RobotModel.dynamics`):
    the x line gives the forward speed [px along x per sample], the theta line
    the turn rate [rad per sample]. Inverting that 2 x 2 map gives the
    commands for a wanted ``(v, omega)``.

    Parameters
    ----------
    model : RobotModel
        Eq. (5) by default.
    command_limit : int
        Largest command magnitude used [command units] (the paper's
        experiments stay within about 15; the robot takes up to 63).

    Attributes
    ----------
    matrix : numpy.ndarray
        ``[[v per u1, v per u2], [omega per u1, omega per u2]]`` [px/s, rad/s per unit].
    """

    def __init__(self, model: RobotModel = PAPER_MODEL, command_limit: int = 15) -> None:
        if not isinstance(model, RobotModel):
            raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
        if int(command_limit) != command_limit or command_limit < 1:
            raise ValueError(f"command_limit must be a whole number >= 1, got {command_limit!r}.")
        dyn = model.dynamics()
        self.matrix = np.array([[dyn.loc["x", "rate_u1"], dyn.loc["x", "rate_u2"]],
                                [dyn.loc["theta", "rate_u1"], dyn.loc["theta", "rate_u2"]]]
                               ) / model.dt
        self._inverse = np.linalg.inv(self.matrix)
        self.command_limit = int(command_limit)
        # the transmitter's levels, saturated at the law's own limit
        self._levels = DEFAULT_PARAMS.with_changes(command_min=-self.command_limit,
                                                   command_max=self.command_limit)

    def commands(self, v: ArrayLike, omega: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Integer commands ``(u1, u2)`` for each ``(v, omega)``, saturated, turning first.

        The turning part alone is clipped to the limit; the forward part is
        then scaled down until both wheels fit, so a large heading error is
        corrected before the robot speeds on. Rounded to the nearest integer
        (the transmitter's levels).

        Parameters
        ----------
        v : array_like
            Forward speed [px/s].
        omega : array_like
            Heading rate [rad/s].

        Returns
        -------
        u1, u2 : numpy.ndarray
            Right and left commands [command units], whole numbers.
        """
        v = np.atleast_1d(np.asarray(v, dtype=float))
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        limit = float(self.command_limit)
        turn = self._inverse[:, 1:2] * omega                # (2, n)
        scale = np.minimum(1.0, limit / np.maximum(np.abs(turn).max(axis=0), 1e-12))
        turn = turn * scale
        drive = self._inverse[:, 0:1] * v
        # largest s in [0, 1] with |s drive + turn| <= limit on both wheels
        with np.errstate(divide="ignore", invalid="ignore"):
            upper = np.where(drive > 0, (limit - turn) / drive,
                             np.where(drive < 0, (-limit - turn) / drive, np.inf))
        s = np.clip(upper.min(axis=0), 0.0, 1.0)
        u = quantise_command(s * drive + turn, self._levels)
        return u[0], u[1]


def check_waypoints(waypoints: ArrayLike, params: RobotParams = DEFAULT_PARAMS,
                    margin: float | None = None) -> np.ndarray:
    """Waypoints as an array, refused with a clear error if empty, not finite or off the field.

    Parameters
    ----------
    waypoints : array_like
        Shape ``(w, 2)``: ``x, y`` [px] in image coordinates.
    params : RobotParams
        The field and the robot's size.
    margin : float, optional
        Closest a waypoint may be to a wall [px]; default half the robot's
        diagonal (it could not reach a point closer than that).

    Returns
    -------
    numpy.ndarray
        Shape ``(w, 2)`` [px].
    """
    if not isinstance(params, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {type(params).__name__}.")
    points = np.asarray(waypoints, dtype=float)
    if points.size == 0:
        raise ValueError("no waypoints: give at least one (x, y) point in pixels.")
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"waypoints must have shape (w, 2): x, y in pixels; got {points.shape}.")
    if not np.isfinite(points).all():
        raise ValueError("waypoints contain NaN or inf; give finite pixel coordinates.")
    if margin is None:
        margin = 0.5 * params.size * math.sqrt(2) * max(params.px_per_m_x, params.px_per_m_y)
    width, height = params.field_px
    outside = (points[:, 0] < margin) | (points[:, 0] > width - margin) \
        | (points[:, 1] < margin) | (points[:, 1] > height - margin)
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise ValueError(f"waypoint {i} at ({points[i, 0]:g}, {points[i, 1]:g}) px is outside the "
                         "field the robot can reach: keep x in "
                         f"[{margin:.0f}, {width - margin:.0f}] and y in "
                         f"[{margin:.0f}, {height - margin:.0f}] px.")
    return points


def vortex_avoidance(position: ArrayLike, goal_direction: ArrayLike, others: ArrayLike,
                     influence: ArrayLike, strength: float = 1.0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Steering direction with a vortex repulsion from nearby robots (De Luca and Oriolo, 1994).

    The rotational ("vortex") potential field of A. De Luca and G. Oriolo,
    *Local incremental planning for nonholonomic mobile robots*, ICRA 1994:
    the repulsion of an ordinary potential field (Khatib, 1986) rotated by
    90 degrees, so a robot passes *around* a neighbour instead of being pushed
    back by it, and two robots heading at each other turn the same way (as at
    a roundabout) instead of stopping in a local minimum. Each neighbour
    closer than ``influence`` adds ``strength (influence / d - 1)`` times the
    unit vector tangent to the circle around it (turning towards negative
    image angles, counter-clockwise as seen from above) to the unit goal
    direction.

    Parameters
    ----------
    position : array_like
        Shape ``(n, 2)``: positions of the robots steered [px, isotropic].
    goal_direction : array_like
        Shape ``(n, 2)``: their directions to their goals (any length).
    others : array_like
        Shape ``(n, m, 2)``: the positions of the robots each one avoids
        (the others of the fleet; its own entry may be NaN to skip it).
    influence : float or array_like
        Distance below which a neighbour counts [px], one for all or one per
        robot steered (0: no avoidance).
    strength : float
        Weight of the vortex against the unit goal direction.

    Returns
    -------
    direction : numpy.ndarray
        Shape ``(n, 2)``: the direction to steer along.
    nearest : numpy.ndarray
        Distance to the nearest neighbour [px], shape ``(n,)``.
    """
    position = np.asarray(position, dtype=float)
    goal = np.asarray(goal_direction, dtype=float)
    norm = np.maximum(np.hypot(goal[:, 0], goal[:, 1]), 1e-12)[:, None]
    direction = goal / norm
    away = position[:, None, :] - np.asarray(others, dtype=float)      # (n, m, 2)
    dist = np.hypot(away[..., 0], away[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        influence = np.asarray(influence, dtype=float)
        reach = influence[:, None] if influence.ndim else influence
        weight = np.where(dist < reach, strength * (reach / dist - 1.0), 0.0)
        weight = np.nan_to_num(weight, nan=0.0, posinf=0.0)
        unit = away / dist[..., None]
    unit = np.nan_to_num(unit)
    tangent = np.stack([unit[..., 1], -unit[..., 0]], axis=-1)          # rotate by -90 degrees
    direction = direction + (weight[..., None] * tangent).sum(axis=1)
    nearest = np.nanmin(np.where(np.isfinite(dist), dist, np.inf), axis=1)
    return direction, nearest


class WaypointFollower:
    """Drive ``n`` robots through waypoints with :func:`polar_law` and integer wheel commands.

    Each robot aims at its current waypoint and switches to the next one when
    the pose it is fed comes within ``radius``; the last waypoint is a goal
    the law stops at.

    Parameters
    ----------
    waypoints : array_like
        Shape ``(w, 2)`` (the same path for every robot) or ``(n, w, 2)``
        [px, image coordinates]; checked by :func:`check_waypoints`.
    n : int
        Number of robots.
    model : RobotModel
        Model of the wheel map (:class:`WheelMap`), eq. (5) by default.
    params : RobotParams
        The field (waypoint check) and the camera scales (isotropic axes).
    k_rho : float
        [1/s], see :func:`polar_law`.
    k_alpha : float
        [1/s].
    v_max : float
        [px/s along x].
    radius : float
        Acceptance radius of the intermediate waypoints [px].
    stop_radius : float, optional
        A robot whose fed pose comes this close to its last waypoint stops
        there for good [px]; default ``radius / 2``. (At the goal the bearing,
        and with it the law's heading error, is set by the camera's noise.)
    command_limit : int
        Largest command magnitude [command units].
    avoid : float or array_like, optional
        Influence distance of :func:`vortex_avoidance` [px], one for all or
        one per robot (NaN: that robot does not avoid); None: no avoidance.
        With avoidance a robot also slows down when a neighbour is ahead of
        it (within 45 degrees of its heading) and closer than ``clearance +
        slow_zone``, in proportion to the free distance, and stops
        ``clearance`` from it.
    clearance : float
        Centre distance at which a robot stops behind a neighbour ahead [px];
        default 60 px, above the robot's diagonal (55 px along x): two
        squares closer than their diagonal may touch.
    slow_zone : float
        Width of the band beyond ``clearance`` in which a robot slows down [px].
    vortex_strength : float
        ``strength`` of :func:`vortex_avoidance`.
    fields : array_like of int, optional
        Field of each robot (default all in one): a robot avoids only the
        robots of its own field, so independent trials can share one batch.
    """

    def __init__(self, waypoints: ArrayLike, n: int = 1, *, model: RobotModel = PAPER_MODEL,
                 params: RobotParams = DEFAULT_PARAMS, k_rho: float = 2.0, k_alpha: float = 4.0,
                 v_max: float = 100.0, radius: float = 15.0, stop_radius: float | None = None,
                 command_limit: int = 15, avoid: ArrayLike | None = None,
                 clearance: float = 60.0, slow_zone: float = 30.0,
                 vortex_strength: float = 2.0, fields: ArrayLike | None = None) -> None:
        points = np.asarray(waypoints, dtype=float)
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a whole number of robots >= 1, got {n!r}.")
        n = int(n)
        if points.ndim == 3:
            if points.shape[0] != n:
                raise ValueError(f"waypoints of shape {points.shape} are for {points.shape[0]} "
                                 f"robots, not {n}.")
            paths = np.stack([check_waypoints(p, params) for p in points])
        else:
            paths = np.broadcast_to(check_waypoints(points, params), (n, *points.shape)).copy()
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"radius must be a positive distance in px, got {radius!r}.")
        if avoid is not None:
            avoid = np.broadcast_to(np.asarray(avoid, dtype=float), (n,)).copy()
            if not ((avoid > 0) | np.isnan(avoid)).all() or np.isinf(avoid).any():
                raise ValueError(f"avoid must be positive distances in px (NaN: no avoidance) "
                                 f"or None, got {avoid!r}.")
            if np.isnan(avoid).all():
                avoid = None
        stop_radius = radius / 2 if stop_radius is None else stop_radius
        if not (np.isfinite(stop_radius) and stop_radius > 0):
            raise ValueError(f"stop_radius must be a positive distance in px, got {stop_radius!r}.")
        self.stop_radius = float(stop_radius)
        polar_law(np.zeros((1, 2)), [0.0], [1.0, 0.0], k_rho, k_alpha, v_max)   # checks gains
        self.n = n
        self.paths = paths                                   # image px, (n, w, 2)
        self.aspect = params.px_per_m_x / params.px_per_m_y  # y px -> isotropic px
        self.k_rho, self.k_alpha, self.v_max = float(k_rho), float(k_alpha), float(v_max)
        self.radius = float(radius)
        self.avoid = avoid
        if avoid is not None and not (0 < clearance < np.nanmin(avoid)):
            raise ValueError(f"clearance must lie between 0 and avoid ({np.nanmin(avoid)} px), "
                             f"got {clearance!r}.")
        self.clearance = float(clearance)
        if not (np.isfinite(slow_zone) and slow_zone > 0):
            raise ValueError(f"slow_zone must be a positive distance in px, got {slow_zone!r}.")
        self.slow_zone = float(slow_zone)
        self.vortex_strength = float(vortex_strength)
        self.fields = np.zeros(n, dtype=int) if fields is None else np.asarray(fields)
        if self.fields.shape != (n,):
            raise ValueError(f"fields must give one field number per robot ({n}).")
        # each robot's neighbours: the other robots of its field (index -1 pads short rows), so
        # the avoidance looks at a few robots, not at every pair of a large batch
        same = self.fields[:, None] == self.fields[None, :]
        np.fill_diagonal(same, False)                  # nobody avoids itself
        width = int(same.sum(axis=1).max()) if n else 0
        order = np.argsort(~same, axis=1, kind="stable")[:, :width]
        self._neighbours = np.where(np.take_along_axis(same, order, axis=1), order, -1)
        self.wheels = WheelMap(model, command_limit)
        self.reset()

    def isotropic(self, xy: ArrayLike) -> np.ndarray:
        """Image positions [px] to isotropic ones (y scaled to x pixels), shape ``(..., 2)``.

        Parameters
        ----------
        xy : array_like, shape (..., 2)
            Image positions ``x, y`` [px].

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            ``x`` unchanged and ``y * aspect`` [isotropic px, x-pixel units].
        """
        xy = np.asarray(xy, dtype=float)
        return np.stack([xy[..., 0], xy[..., 1] * self.aspect], axis=-1)

    def reset(self) -> None:
        """Every robot back to its first waypoint."""
        self.target = np.zeros(self.n, dtype=int)
        self.stopped = np.zeros(self.n, dtype=bool)

    @property
    def done(self) -> np.ndarray:
        """True for the robots aiming at their last waypoint."""
        return self.target == self.paths.shape[1] - 1

    def command(self, pose: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Wheel commands for the poses the controller is fed.

        Parameters
        ----------
        pose : array_like
            Shape ``(n, 3)``: ``x, y`` [px], ``theta`` [rad] (measured or predicted).

        Returns
        -------
        u1, u2 : numpy.ndarray
            Integer commands [command units], shape ``(n,)``.
        """
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (self.n, 3):
            raise ValueError(f"pose must have shape ({self.n}, 3), got {pose.shape}.")
        position = self.isotropic(pose[:, :2])
        rows = np.arange(self.n)
        last = self.paths.shape[1] - 1
        goal = self.isotropic(self.paths[rows, self.target])
        reached = (np.hypot(*(goal - position).T) < self.radius) & (self.target < last)
        self.target = self.target + reached
        goal = self.isotropic(self.paths[rows, self.target])
        self.stopped |= (self.target == last) & (np.hypot(*(goal - position).T) < self.stop_radius)
        direction = None
        slow = np.ones(self.n)
        if self.avoid is not None and self._neighbours.shape[1] > 0:
            others = np.where((self._neighbours >= 0)[..., None], position[self._neighbours],
                              np.nan)                  # (n, neighbours, 2)
            influence = np.nan_to_num(self.avoid, nan=0.0)
            direction, _ = vortex_avoidance(position, goal - position, others, influence,
                                            self.vortex_strength)
            ahead = others - position[:, None, :]
            dist = np.hypot(ahead[..., 0], ahead[..., 1])
            heading = np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], -1)
            front = np.einsum("nmk,nk->nm", ahead, heading) > math.cos(math.pi / 4) * dist
            zone = self.slow_zone
            free = np.where(front & (influence[:, None] > 0), (dist - self.clearance) / zone, 1.0)
            slow = np.clip(np.nan_to_num(free, nan=1.0), 0.0, 1.0).min(axis=1)
        v, omega, _, _ = polar_law(position, pose[:, 2], goal, self.k_rho, self.k_alpha,
                                   self.v_max, direction=direction)
        u1, u2 = self.wheels.commands(v * slow, omega)
        return np.where(self.stopped, 0.0, u1), np.where(self.stopped, 0.0, u2)
