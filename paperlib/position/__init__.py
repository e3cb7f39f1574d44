"""Position control beyond the paper: the go-to-goal law, its runs on the
simulated robot, and the motion the animations draw.
"""

from .law import (
    WaypointFollower,
    WheelMap,
    check_waypoints,
    polar_law,
    unicycle_go_to,
    vortex_avoidance,
)
from .motion import heading_gaps, heading_step_gains, heading_step_motion
from .runs import (
    PathRuns,
    cross_track,
    delay_sweep,
    follow_paths,
    overlap_report,
    path_cases,
    path_metrics,
    prediction_error,
    swap_cases,
    swap_waypoints,
)

__all__ = [
    "PathRuns",
    "WaypointFollower",
    "WheelMap",
    "check_waypoints",
    "cross_track",
    "delay_sweep",
    "follow_paths",
    "heading_gaps",
    "heading_step_gains",
    "heading_step_motion",
    "overlap_report",
    "path_cases",
    "path_metrics",
    "polar_law",
    "prediction_error",
    "swap_cases",
    "swap_waypoints",
    "unicycle_go_to",
    "vortex_avoidance",
]
