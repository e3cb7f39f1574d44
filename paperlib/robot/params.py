"""The build of the simulated robot: every physical parameter, and its command range.

:class:`RobotParams` holds the masses, servo, friction, link latencies, camera
scales and noise of :class:`paperlib.robot.VirtualRobot` (and of
:class:`paperlib.robot.fleet.RobotFleet`); :data:`DEFAULT_PARAMS` is the calibrated
robot that ``data/`` was made with (see :mod:`paperlib.robot` for the
calibration). :func:`quantise_command` is the radio link's rounding of a
command to the robot's integer levels. :func:`schedule_changes` checks a
schedule of changes of the build during a run (``VirtualRobot(changes=...)``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import paper

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = ["DEFAULT_PARAMS", "FIXED_IN_RUN", "RobotParams", "due_build", "quantise_command",
           "schedule_changes", "wrap_angle"]


@dataclass(frozen=True)
class RobotParams:
    """Every physical parameter of the simulated robot, camera and link.

    Times are in seconds; latencies and periods must be whole multiples of
    ``integration_step`` (the simulation runs on that time grid).

    Parameters
    ----------
    mass : float
        Mass of the robot [kg].
    inertia : float
        Moment of inertia about the vertical axis through the centre [kg m^2].
    wheel_base : float
        Distance between the two wheels' contact points [m].
    wheel_radius : float
        Wheel radius [m] (paper: 1.85 cm).
    size : float
        Side of the cube the robot fits in [m] (paper: 7.5 cm); used for the walls.
    servo_speed_per_unit : float
        No-load wheel angular speed per command unit [rad/s per unit]; the paper's
        892 rpm at the top command 63 gives 1.48.
    servo_gain_right, servo_gain_left : float
        Relative gain of the right (``u1``) and left (``u2``) servo [-]: two
        real servos are never identical.
    servo_time_constant : float
        First-order lag of the servo's speed set-point [s].
    motor_damping : float
        Force at the wheel per m/s of difference between the set-point rim speed
        and the wheel's ground speed [N s/m] (the motor's torque-speed slope
        divided by the squared wheel radius).
    viscous_friction : float
        Linear viscous friction of the bearings [N s/m].
    angular_viscous_friction : float
        Viscous friction torque against yawing [N m s/rad].
    coulomb_friction : float
        Coulomb (dry) friction force against moving [N].
    angular_coulomb_friction : float
        Coulomb (dry) friction torque against yawing [N m].
    integration_step : float
        Step of the continuous-time integration [s].
    frame_rate : float
        Camera frame rate [frames/s] (paper: 40).
    frame_phase : float
        Capture instant of the first frame after t = 0 [s], in ``[0, 1/frame_rate)``.
    camera_latency : float
        Time from a frame's capture to its arrival at the control host:
        acquisition, transfer and image processing [s].
    network_latency : float
        TCP/IP hop from the control host to the transmitter [s].
    transmitter_latency : float
        R/C transmitter and receiver, until the servo gets the pulse [s].
    control_period : float
        Sampling time of the control loop [s] (paper: 27 ms).
    px_per_m_x, px_per_m_y : float
        Camera scale along the image x and y axes [px/m].
    position_noise_px : float
        Standard deviation of the Gaussian noise on x and y [px], before the
        rounding to whole pixels.
    heading_noise_rad : float
        Standard deviation of the Gaussian noise on the heading [rad].
    field_width_px, field_height_px : float
        Inside size of the walled field [px]; x in ``[0, width]``, y in ``[0, height]``.
    wall_restitution : float
        Fraction of the normal velocity kept (reversed) after hitting a wall [-].
    command_min, command_max : int
        Saturation of the integer commands [command units] (paper: -64, 63).
    """

    mass: float = 0.095                    # kg
    inertia: float = 1.8e-5                # kg m^2
    wheel_base: float = 0.040              # m
    wheel_radius: float = paper.WHEEL_RADIUS_CM / 100.0   # m
    size: float = paper.ROBOT_SIZE_CM / 100.0             # m
    servo_speed_per_unit: float = paper.SERVO_SPEED_RPM * 2 * math.pi / 60 / paper.COMMAND_MAX
    servo_gain_right: float = 1.015        # -
    servo_gain_left: float = 0.985         # -
    servo_time_constant: float = 0.008     # s
    motor_damping: float = 0.57            # N s/m
    viscous_friction: float = 0.10         # N s/m
    angular_viscous_friction: float = 1.0e-4   # N m s/rad
    coulomb_friction: float = 0.005        # N
    angular_coulomb_friction: float = 1.0e-5   # N m
    integration_step: float = 0.001        # s
    frame_rate: float = paper.FRAME_RATE_HZ    # frames/s
    frame_phase: float = 0.0               # s
    camera_latency: float = 0.080          # s
    network_latency: float = 0.020         # s
    transmitter_latency: float = 0.062     # s
    control_period: float = paper.DT       # s
    px_per_m_x: float = 520.0              # px/m
    px_per_m_y: float = 430.0              # px/m
    position_noise_px: float = 0.35        # px
    heading_noise_rad: float = 0.02        # rad
    field_width_px: float = 480.0          # px
    field_height_px: float = 360.0         # px
    wall_restitution: float = 0.2          # -
    command_min: int = paper.COMMAND_MIN   # command units
    command_max: int = paper.COMMAND_MAX   # command units

    def __post_init__(self) -> None:
        positive = ("mass", "inertia", "wheel_base", "wheel_radius", "size",
                    "servo_speed_per_unit", "servo_gain_right", "servo_gain_left",
                    "servo_time_constant", "motor_damping", "integration_step", "frame_rate",
                    "control_period", "px_per_m_x", "px_per_m_y", "field_width_px",
                    "field_height_px")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"RobotParams.{name} must be a positive finite number, "
                                 f"got {value!r}; give it in the units of its docstring.")
        non_negative = ("viscous_friction", "angular_viscous_friction", "coulomb_friction",
                        "angular_coulomb_friction", "frame_phase", "camera_latency",
                        "network_latency", "transmitter_latency", "position_noise_px",
                        "heading_noise_rad", "wall_restitution")
        for name in non_negative:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"RobotParams.{name} must be a finite number >= 0, "
                                 f"got {value!r}; use 0 to switch the effect off.")
        if self.wall_restitution > 1:
            raise ValueError(f"RobotParams.wall_restitution must lie in [0, 1], got "
                             f"{self.wall_restitution!r}; 0 stops at the wall, 1 bounces fully.")
        if self.frame_phase >= 1.0 / self.frame_rate:
            raise ValueError(f"RobotParams.frame_phase ({self.frame_phase} s) must be smaller "
                             f"than the frame period {1.0 / self.frame_rate} s.")
        for name in ("frame_phase", "camera_latency", "network_latency", "transmitter_latency",
                     "control_period"):
            self.ticks(getattr(self, name), name)
        self.ticks(1.0 / self.frame_rate, "1/frame_rate")
        if int(self.command_min) != self.command_min or int(self.command_max) != self.command_max \
                or self.command_min >= 0 or self.command_max <= 0:
            raise ValueError(f"command limits must be integers with command_min < 0 < command_max, "
                             f"got {self.command_min!r}, {self.command_max!r}.")
        if self.size * max(self.px_per_m_x, self.px_per_m_y) * math.sqrt(2) >= \
                min(self.field_width_px, self.field_height_px):
            raise ValueError("the field is too small for the robot; enlarge field_width_px and "
                             "field_height_px or shrink size.")

    def ticks(self, seconds: float, name: str) -> int:
        """``seconds`` as a whole number of integration steps (ValueError otherwise).

        Parameters
        ----------
        seconds : float
            A duration [s] of the build (a latency, the control or frame period).
        name : str
            What it is, for the error message.

        Returns
        -------
        int
            ``seconds / integration_step`` rounded [integration steps].

        Raises
        ------
        ValueError
            When ``seconds`` is not a whole multiple of the integration step (to 1e-6).
        """
        ticks = seconds / self.integration_step
        if abs(ticks - round(ticks)) > 1e-6:
            raise ValueError(f"{name} = {seconds} s is not a whole multiple of the integration "
                             f"step {self.integration_step} s; round it or change the step.")
        return int(round(ticks))

    @property
    def field_px(self) -> tuple[float, float]:
        """Field size ``(width, height)`` [px]."""
        return (self.field_width_px, self.field_height_px)

    @property
    def nominal_dead_time(self) -> float:
        """Sum of the lags between a command and its first visible effect [s].

        Camera latency + network + transmitter + servo time constant + the mean
        age of the latest frame at a control sample (half a frame period).
        """
        return (self.camera_latency + self.network_latency + self.transmitter_latency
                + self.servo_time_constant + 0.5 / self.frame_rate)

    @property
    def linear_time_constant(self) -> float:
        """Time constant of the forward speed, ``m / (2 c_m + c_v)`` [s]."""
        return self.mass / (2 * self.motor_damping + self.viscous_friction)

    @property
    def yaw_time_constant(self) -> float:
        """Time constant of the yaw rate, ``J / (c_m L^2 / 2 + c_w)`` [s]."""
        return self.inertia / (self.motor_damping * self.wheel_base ** 2 / 2
                               + self.angular_viscous_friction)

    @property
    def stall_force(self) -> float:
        """Force of one wheel held still at the top command [N] (times the wheel radius
        it is the servo's stall torque; the paper's servo gives 0.186 kgf cm = 0.018 N m)."""
        return self.motor_damping * self.wheel_radius * self.servo_speed_per_unit \
            * self.command_max

    def steady_speed_px(self, command: float = 1.0) -> float:
        """Steady straight-line speed [px/s along x] for ``u1 = u2 = command``.

        Ignores the servo gain mismatch (the average servo is used).

        Parameters
        ----------
        command : float
            Command on both wheels [command units].

        Returns
        -------
        float
            Speed [px/s].
        """
        rim = self.wheel_radius * self.servo_speed_per_unit * abs(command)
        drive = self.motor_damping * rim * (self.servo_gain_right + self.servo_gain_left)
        v = max(drive - self.coulomb_friction, 0.0) / (2 * self.motor_damping
                                                        + self.viscous_friction)
        v = math.copysign(v, command)
        return v * self.px_per_m_x

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (for JSON sidecars).

        Returns
        -------
        dict of str to Any
            Field name -> value (``dataclasses.asdict``), in the units of each field.
        """
        return asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> RobotParams:
        """Build from a dict such as :meth:`to_dict` returns (unknown keys raise ValueError).

        Parameters
        ----------
        values : mapping of str to Any
            Field name -> value; missing fields take their defaults.

        Returns
        -------
        RobotParams
        """
        names = {f.name for f in fields(cls)}
        unknown = set(values) - names
        if unknown:
            raise ValueError(f"unknown RobotParams fields {sorted(unknown)}; valid fields are "
                             f"{sorted(names)}.")
        return cls(**values)

    def with_changes(self, **changes: Any) -> RobotParams:
        """A copy with some fields changed (``dataclasses.replace``).

        Parameters
        ----------
        **changes : Any
            Field name -> new value.

        Returns
        -------
        RobotParams
            A new instance; ``self`` is unchanged.
        """
        return replace(self, **changes)


#: The calibrated robot (see the module docstring).
DEFAULT_PARAMS = RobotParams()


#: :class:`RobotParams` fields a schedule of changes may not touch: they fix the
#: time grid, the frames and commands already on their way, and the command range.
FIXED_IN_RUN = ("integration_step", "control_period", "frame_rate", "frame_phase",
                "camera_latency", "network_latency", "transmitter_latency",
                "command_min", "command_max")


def schedule_changes(changes: Sequence[tuple[float, Mapping[str, Any]]] | None,
                     params: RobotParams
                     ) -> tuple[tuple[int, float, dict[str, Any], RobotParams], ...]:
    """Check a schedule of build changes and turn it into the builds in force from each sample.

    Parameters
    ----------
    changes : sequence of (float, mapping of str to Any), or None
        ``(time_s, {name: value})`` pairs: from the first control sample at or
        after ``time_s`` [s] (measured from sample 0), the :class:`RobotParams`
        fields ``name`` take ``value`` (in the units of the field's docstring).
        Any order; changes at the same time are applied in the order given.
        None or empty: no change.
    params : RobotParams
        The build at the start of the run.

    Returns
    -------
    tuple of (int, float, dict, RobotParams)
        Sorted by time: the control sample the change takes effect at
        (``ceil(time_s / control_period)``, to 1e-9 of a sample), its time
        [s], the change ``{name: value}`` and the whole build from then on
        (every earlier change included).

    Raises
    ------
    ValueError
        When an entry is not a ``(time, dict)`` pair, a time is not a finite
        number >= 0, a name is not a :class:`RobotParams` field or is in
        :data:`FIXED_IN_RUN`, or a value is refused by :class:`RobotParams`.
        A time after the end of a run can only be found by
        :meth:`paperlib.robot.VirtualRobot.run`, which raises then.
    """
    if changes is None:
        return ()
    if isinstance(changes, Mapping | str) or not hasattr(changes, "__iter__"):
        raise ValueError(f"changes must be a sequence of (time_s, {{name: value}}) pairs, "
                         f"got {changes!r}; e.g. [(20.0, {{'servo_gain_left': 0.7}})].")
    valid = [f.name for f in fields(RobotParams) if f.name not in FIXED_IN_RUN]
    entries = []
    for i, item in enumerate(changes):
        try:
            time_s, change = item
        except (TypeError, ValueError):
            raise ValueError(f"changes[{i}] must be a pair (time_s, {{name: value}}), "
                             f"got {item!r}.") from None
        if isinstance(time_s, bool) or not isinstance(time_s, numbers.Real) \
                or not math.isfinite(time_s) or time_s < 0:
            raise ValueError(f"changes[{i}]: the time must be a finite number of seconds >= 0 "
                             f"from the start of the run, got {time_s!r}.")
        if not isinstance(change, Mapping) or not change:
            raise ValueError(f"changes[{i}] at t = {time_s} s: give a non-empty dict "
                             f"{{name: value}} of RobotParams fields, got {change!r}.")
        for name in change:
            if name in FIXED_IN_RUN:
                raise ValueError(
                    f"changes[{i}] at t = {time_s} s: {name!r} fixes the time grid or the "
                    f"command range and cannot change during a run; build another robot with "
                    f"params.with_changes({name}=...) instead. Fields that can change: {valid}.")
            if name not in valid:
                raise ValueError(f"changes[{i}] at t = {time_s} s: unknown parameter {name!r}; "
                                 f"valid names are {valid}.")
        entries.append((float(time_s), i, dict(change)))
    entries.sort(key=lambda entry: entry[:2])
    schedule = []
    current = params
    for time_s, i, change in entries:
        try:
            current = current.with_changes(**change)
        except ValueError as error:
            raise ValueError(f"changes[{i}] at t = {time_s} s: {error}") from None
        sample = math.ceil(round(time_s / params.control_period, 9))
        schedule.append((sample, time_s, change, current))
    return tuple(schedule)


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to ``[-pi, pi)`` [rad]: the camera's heading, the law's errors.

    Parameters
    ----------
    angle : float or numpy.ndarray
        Angle(s) [rad], any range.

    Returns
    -------
    float or numpy.ndarray
        The same angle(s) in ``[-pi, pi)`` [rad], a float for a float (the single
        robot wraps one heading per camera frame, where a numpy call would cost
        more than the arithmetic).
    """
    return (angle + math.pi) % (2 * math.pi) - math.pi


def quantise_command(u: ArrayLike,
                     params: RobotParams = DEFAULT_PARAMS) -> float | np.ndarray:
    """Commands as the transmitter sends them: nearest integer, saturated.

    Parameters
    ----------
    u : float or array_like
        Requested command [command units].
    params : RobotParams
        Supplies ``command_min`` and ``command_max``.

    Returns
    -------
    float or numpy.ndarray
        ``clip(rint(u), command_min, command_max)`` (halves round to even).
    """
    q = np.clip(np.rint(np.asarray(u, dtype=float)), params.command_min, params.command_max)
    return float(q) if q.ndim == 0 else q


def due_build(schedule: tuple, start: int, k: int) -> tuple[RobotParams | None, int]:
    """The build a schedule puts in force at control sample ``k``, if a change is due.

    Parameters
    ----------
    schedule : tuple
        The sorted schedule of :func:`schedule_changes`.
    start : int
        Index of the first change not yet applied.
    k : int
        The control sample now.

    Returns
    -------
    build : RobotParams or None
        The build from the last change due at ``k`` (each entry carries the whole
        build, every earlier change included); None when no change is due.
    start : int
        Index of the first change still to come.
    """
    due = start
    while due < len(schedule) and schedule[due][0] <= k:
        due += 1
    return (schedule[due - 1][3] if due > start else None), due
