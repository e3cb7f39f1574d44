"""Studies on the simulated robot, one module per idea, by section of the paper.

Section 3 (identification):

* :mod:`~paperlib.experiments.identification` - the dead time against the
  camera noise, closed- against open-loop data, the PRBS amplitude and the
  walls with the paper's estimator, and the coefficient tables.
* :mod:`~paperlib.experiments.sampling_time` - the sampling-time rule of
  ref. [10] on fast-sampled, noiseless records.
* :mod:`~paperlib.experiments.camera_noise` - the perfect-camera record, camera
  records of the same motion, and the Monte Carlo of the estimators over them.
* :mod:`~paperlib.experiments.robot_effects` - what the PRBS amplitude, the
  walls and the input lag do to the fits, against the noise-free reference.
* :mod:`~paperlib.experiments.stored_studies` - the tables of the long studies
  in ``data/studies/`` (``python -m paperlib.experiments [--check]``).

Section 6 (control):

* :mod:`~paperlib.experiments.orientation` - orientation steps of the PI loops
  on the VirtualRobot.
* :mod:`~paperlib.experiments.compensation` - the metrics of those steps
  (Fig. 10) and where the two compensators part.

Beyond the paper:

* :mod:`~paperlib.experiments.tuned_trials` - the loops of any controller model
  (eq. 5, or one identified from the data) tuned by one rule and run on the
  VirtualRobot, compared by medians over the camera seeds.

Every public name of these modules is importable from here; the model checks
:func:`validation_residuals`, :func:`validation_scores`, :func:`whiteness_summary`
and :func:`whiteness_table` live in :mod:`paperlib.identify` and are re-exported
for the section-3 notebooks.
"""

from ..identify.model_checks import (
    validation_residuals,
    validation_scores,
    whiteness_summary,
    whiteness_table,
)
from .camera_noise import (
    FINE_SCALE,
    STUDY_ESTIMATORS,
    MonteCarlo,
    camera_view,
    derived_numbers,
    estimator_monte_carlo,
    noise_free_record,
)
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
    heading_loop,
    open_closed_loop_study,
    prbs_run,
    speed_gain,
    turn_gain,
)
from .orientation import best_settling, robot_gain_sweep, robot_trials
from .robot_effects import (
    LAG_VARIANTS,
    amplitude_study,
    considerations_summary,
    input_lag_study,
    walls_study,
)
from .sampling_time import fast_sampled_record, sampling_time_records, sampling_time_study
from .stored_studies import (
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
    trial_summary,
    tune_and_trial,
    tune_schemes,
    with_theta_sum,
)

__all__ = [
    "ESTIMATORS",
    "FINE_SCALE",
    "LAG_VARIANTS",
    "MonteCarlo",
    "ROBOT_RULE",
    "STUDIES",
    "STUDY_ESTIMATORS",
    "SUMMARY_METRICS",
    "WALL_FREE_SCALE",
    "add_position_noise",
    "amplitude_study",
    "best_settling",
    "calibration_check",
    "camera_view",
    "check_studies",
    "compare_coefficients",
    "compensator_parting",
    "considerations_summary",
    "delay_noise_summary",
    "delay_vs_noise",
    "derived_numbers",
    "disturbance_torque",
    "estimator_monte_carlo",
    "excitation_study",
    "excitation_summary",
    "fast_sampled_record",
    "fig10_summary",
    "format_summary",
    "heading_loop",
    "input_lag_study",
    "integrator_leak",
    "load_studies",
    "model_ratios",
    "noise_free_record",
    "open_closed_loop_study",
    "prbs_run",
    "robot_gain_sweep",
    "robot_trials",
    "run_study",
    "sampling_time_records",
    "sampling_time_study",
    "seeds_lower",
    "speed_gain",
    "stored_or_run",
    "trial_metrics",
    "trial_summary",
    "tune_and_trial",
    "tune_schemes",
    "turn_gain",
    "validation_residuals",
    "validation_scores",
    "walls_study",
    "whiteness_summary",
    "whiteness_table",
    "with_theta_sum",
    "write_studies",
]
