"""Studies on the simulated robot, one module per section of the paper.

* :mod:`~paperlib.experiments.identification` - section 3: the dead time,
  the sampling time, closed- against open-loop data, the PRBS amplitude.
* :mod:`~paperlib.experiments.orientation` - section 6: orientation steps
  of the PI loops on the VirtualRobot.
* :mod:`~paperlib.experiments.compensation` - section 6: the metrics of
  those steps (Fig. 10) and where the two compensators part.

Every public name of each is importable from here; the model checks
:func:`validation_residuals` and :func:`whiteness_summary` live in
:mod:`paperlib.identify` and are re-exported for the section-3 notebooks.
"""

from ..identify.model_checks import validation_residuals, whiteness_summary
from .compensation import compensator_parting, fig10_summary, trial_metrics
from .identification import (
    ESTIMATORS,
    WALL_FREE_SCALE,
    add_position_noise,
    calibration_check,
    compare_coefficients,
    delay_noise_summary,
    delay_vs_noise,
    disturbance_torque,
    excitation_study,
    excitation_summary,
    fast_sampled_record,
    heading_loop,
    open_closed_loop_study,
    prbs_run,
    sampling_time_study,
    speed_gain,
    turn_gain,
)
from .orientation import best_settling, robot_gain_sweep, robot_trials

__all__ = [
    "ESTIMATORS",
    "WALL_FREE_SCALE",
    "calibration_check",
    "add_position_noise",
    "best_settling",
    "compare_coefficients",
    "compensator_parting",
    "delay_noise_summary",
    "delay_vs_noise",
    "disturbance_torque",
    "excitation_study",
    "excitation_summary",
    "fast_sampled_record",
    "fig10_summary",
    "heading_loop",
    "open_closed_loop_study",
    "prbs_run",
    "robot_gain_sweep",
    "robot_trials",
    "sampling_time_study",
    "speed_gain",
    "trial_metrics",
    "turn_gain",
    "validation_residuals",
    "whiteness_summary",
]
