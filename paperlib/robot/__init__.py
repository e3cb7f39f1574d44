"""The simulated robot of section 2: its build parameters, one ``VirtualRobot``,
and the fleet twin that steps many robots at once (a copy of the same physics,
kept side by side for speed).
"""

from .fleet import RobotFleet, footprint_corners, footprints_overlap
from .params import DEFAULT_PARAMS, RobotParams, quantise_command, wrap_angle
from .virtual import POSE, VirtualRobot, step_constants

__all__ = [
    "DEFAULT_PARAMS",
    "POSE",
    "RobotFleet",
    "RobotParams",
    "VirtualRobot",
    "footprint_corners",
    "footprints_overlap",
    "quantise_command",
    "wrap_angle",
    "step_constants",
]
