"""Position control beyond the paper: the go-to-goal law, its runs on the
simulated robot, their metrics, the swap of several robots on many geometries,
and the motion the animations draw.
"""

from .heading import heading_delay_limit, heading_loop_root, unstable_radius
from .law import (
    WaypointFollower,
    WheelMap,
    check_waypoints,
    polar_law,
    unicycle_go_to,
    vortex_avoidance,
)
from .metrics import (
    MOTIONS,
    cross_track,
    cross_track_until,
    heading_cycle,
    path_metrics,
    path_progress,
    prediction_error,
    sweep_summary,
)
from .motion import heading_gaps, heading_step_gains, heading_step_motion
from .runs import (
    PathRuns,
    compare_feeds,
    delay_sweep,
    follow_paths,
    overlap_report,
    path_cases,
    swap_cases,
    swap_waypoints,
)
from .swap import SwapGeometries, goal_patterns, swap_failures, swap_geometries, swap_study

__all__ = [
    "MOTIONS",
    "PathRuns",
    "SwapGeometries",
    "WaypointFollower",
    "WheelMap",
    "check_waypoints",
    "compare_feeds",
    "cross_track",
    "cross_track_until",
    "delay_sweep",
    "follow_paths",
    "goal_patterns",
    "heading_cycle",
    "heading_gaps",
    "heading_delay_limit",
    "heading_loop_root",
    "heading_step_gains",
    "heading_step_motion",
    "overlap_report",
    "path_cases",
    "path_metrics",
    "path_progress",
    "polar_law",
    "prediction_error",
    "swap_cases",
    "swap_failures",
    "swap_geometries",
    "swap_study",
    "swap_waypoints",
    "sweep_summary",
    "unicycle_go_to",
    "unstable_radius",
    "vortex_avoidance",
]
