"""The paper's own numbers, in one place.

Every value here is *printed in the paper* (Pereira, Campos and Aguirre), with
the minus signs the paper's text lost restored as ``ERRATA.md`` explains. Notebooks and
``figures/summary.md`` import them from here, so a reported value is typed
exactly once. Nothing in this module is computed.
"""

import pandas as pd

__all__ = ["COEFFICIENTS", "COMMAND_LEVELS", "COMMAND_MAX", "COMMAND_MIN",
           "CRITICAL_GAIN_NO_DELAY", "CRITICAL_GAIN_WITH_DELAY", "DEAD_TIME_S", "DELAY", "DT",
           "ELS_ITERATIONS", "FRAME_RATE_HZ", "PREDICTION_HORIZON", "ROBOT_SIZE_CM",
           "SERVO_SPEED_RPM", "STEP_DURATION_S", "STEP_SETPOINT_RAD", "THETA_GAIN_K",
           "THETA_TF_DELAY", "TOP_SPEED_CM_S", "WHEEL_RADIUS_CM"]

#: Frame rate of the vision system [frames/s] (section 2).
FRAME_RATE_HZ = 40.0
#: Sampling time of the identified model [s] (section 3.1).
DT = 0.027
#: Dead time read off the step response, Fig. 4 [s].
DEAD_TIME_S = 0.215
#: Delay of the identified model [samples] (eq. 5).
DELAY = 8
#: Iterations of extended least squares that produced eq. (5).
ELS_ITERATIONS = 10
#: Gain K of the single-input orientation channel, eq. (6).
THETA_GAIN_K = 2.0
#: Pure delay printed in eq. (6) [samples]: z^-7.
THETA_TF_DELAY = 7
#: Stability-limit gain with the delay (Fig. 6) and without it (Fig. 7).
CRITICAL_GAIN_WITH_DELAY = 0.07
CRITICAL_GAIN_NO_DELAY = 0.44
#: Prediction horizon of Fig. 9 [samples] (10 steps = 270 ms).
PREDICTION_HORIZON = 10
#: Length of the orientation step of Fig. 10 [s] and its set-point [rad].
STEP_DURATION_S = 15.0
STEP_SETPOINT_RAD = 1.0
#: Commands are pulse widths discretised into 128 levels; 0 stops the wheel.
COMMAND_LEVELS = 128
COMMAND_MIN = -64
COMMAND_MAX = 63
#: Robot hardware (section 2).
SERVO_SPEED_RPM = 892.0
WHEEL_RADIUS_CM = 1.85
TOP_SPEED_CM_S = 172.8
ROBOT_SIZE_CM = 7.5

#: Eq. (5): rows a1, a2, b1 (u1, right motor), b2 (u2, left motor);
#: columns are the three lines of eq. (4).
COEFFICIENTS = pd.DataFrame(
    {
        "x": [1.6824, -0.6824, 0.0441, 0.0403],
        "y": [1.7150, -0.7152, 0.0336, 0.0318],
        "theta": [1.5640, -0.5640, -0.0063, 0.0065],
    },
    index=["a1", "a2", "b1", "b2"],
)
