"""Studies on the simulated robot and sweeps of the linear model, one module per idea,
by section of the paper.

Every study starts from the records of :mod:`.records` (the PRBS run seen by a
perfect camera and through the robot's camera, the step of Fig. 4, the wall-free
trick and the starting pose, records of eq. (4) with coloured noise).

Section 3 (identification): :mod:`.identification` (the dead time against the
camera noise, closed- against open-loop data, coefficient tables),
:mod:`.sampling_time` (the rule of ref. [10] on fast-sampled records),
:mod:`.monte_carlo` (the estimators the studies compare and their Monte Carlo, on
camera records of the robot or on coloured-noise records of eq. 4),
:mod:`.robot_effects` (PRBS amplitude, walls, input lag) and
:mod:`.stored` (the tables of the long studies in ``data/studies/``,
``python -m paperlib.studies [--check]``).

Section 6 (control): :mod:`.robot_loops` (orientation steps of the PI loops on the
VirtualRobot) and :mod:`.compensation` (their metrics, Fig. 10).

Beyond the paper: :mod:`.tuned_trials` (any controller model tuned by one rule and
run on the VirtualRobot), :mod:`.whatif` (sweeps of the linear model: stability
maps, delay mismatch, prediction noise) and :mod:`.online` (the robot that changes
mid-run: recursive estimates tracking it, the adaptive loop's steps).
"""

from .compensation import compensator_parting, fig10_summary, trial_metrics
from .identification import (
    add_position_noise,
    calibration_check,
    compare_coefficients,
    delay_noise_summary,
    delay_vs_noise,
    disturbance_torque,
    heading_loop,
    open_closed_loop_study,
    speed_gain,
    turn_gain,
)
from .monte_carlo import (
    MonteCarlo,
    bias_summary,
    camera_records,
    check_methods,
    coloured_records,
    derived_numbers,
    estimator_monte_carlo,
)
from .online import TRACK_FRACTION, gain_path, step_metrics, tracking_table
from .records import (
    FINE_SCALE,
    WALL_FREE_SCALE,
    camera_view,
    field_offset,
    noise_free_record,
    perfect_camera,
    simulate_coloured,
    start_pose,
    step_record,
    study_params,
    wall_free,
)
from .robot_effects import (
    LAG_VARIANTS,
    amplitude_study,
    considerations_summary,
    input_lag_study,
    walls_study,
)
from .robot_loops import FLEET_MIN_RUNS, best_settling, robot_gain_sweep, robot_trials
from .sampling_time import fast_sampled_record, sampling_time_records, sampling_time_study
from .stored import (
    STUDIES,
    check_studies,
    load_studies,
    run_study,
    stored_or_run,
    write_studies,
)
from .tuned_trials import (
    ROBOT_RULE,
    SUMMARY_METRICS,
    format_summary,
    integrator_leak,
    model_ratios,
    seeds_lower,
    theta_sum_stderr,
    trial_summary,
    tune_and_trial,
    tune_schemes,
    with_theta_sum,
)
from .whatif import (
    delay_mismatch,
    loop_response_and_poles,
    prediction_noise_gain,
    stability_map,
    stability_map_extent,
    what_if_summary,
)

__all__ = [
    "FINE_SCALE",
    "FLEET_MIN_RUNS",
    "LAG_VARIANTS",
    "MonteCarlo",
    "ROBOT_RULE",
    "STUDIES",
    "SUMMARY_METRICS",
    "TRACK_FRACTION",
    "WALL_FREE_SCALE",
    "add_position_noise",
    "gain_path",
    "step_metrics",
    "tracking_table",
    "amplitude_study",
    "best_settling",
    "bias_summary",
    "calibration_check",
    "camera_records",
    "camera_view",
    "check_methods",
    "check_studies",
    "coloured_records",
    "compare_coefficients",
    "compensator_parting",
    "considerations_summary",
    "delay_mismatch",
    "delay_noise_summary",
    "delay_vs_noise",
    "derived_numbers",
    "disturbance_torque",
    "estimator_monte_carlo",
    "fast_sampled_record",
    "field_offset",
    "fig10_summary",
    "format_summary",
    "heading_loop",
    "input_lag_study",
    "integrator_leak",
    "load_studies",
    "loop_response_and_poles",
    "model_ratios",
    "noise_free_record",
    "open_closed_loop_study",
    "perfect_camera",
    "prediction_noise_gain",
    "robot_gain_sweep",
    "robot_trials",
    "run_study",
    "sampling_time_records",
    "sampling_time_study",
    "seeds_lower",
    "simulate_coloured",
    "speed_gain",
    "stability_map",
    "stability_map_extent",
    "start_pose",
    "step_record",
    "stored_or_run",
    "study_params",
    "theta_sum_stderr",
    "trial_metrics",
    "trial_summary",
    "tune_and_trial",
    "tune_schemes",
    "turn_gain",
    "wall_free",
    "walls_study",
    "what_if_summary",
    "with_theta_sum",
    "write_studies",
]
