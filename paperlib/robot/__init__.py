"""The simulated robot of section 2: its build parameters, one ``VirtualRobot``,
and the fleet twin that steps many robots at once (a copy of the same physics,
kept side by side for speed). Both take a schedule of build changes during a
run (``changes=[(time_s, {name: value}), ...]``, see :func:`schedule_changes`).
"""

from .fleet import RobotFleet, footprint_corners, footprints_overlap
from .params import (
    DEFAULT_PARAMS,
    FIXED_IN_RUN,
    RobotParams,
    due_build,
    quantise_command,
    schedule_changes,
    wrap_angle,
)
from .virtual import POSE, VirtualRobot, step_constants

__all__ = [
    "DEFAULT_PARAMS",
    "FIXED_IN_RUN",
    "POSE",
    "RobotFleet",
    "RobotParams",
    "VirtualRobot",
    "footprint_corners",
    "footprints_overlap",
    "due_build",
    "quantise_command",
    "schedule_changes",
    "wrap_angle",
    "step_constants",
]
