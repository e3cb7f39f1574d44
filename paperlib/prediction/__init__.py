"""Prediction of the delayed outputs (section 5): the recursive d-step predictor
and the steady-state Kalman filter. It stands below the orientation loop,
which uses it.

- :mod:`~paperlib.prediction.kstep`: the k-step recursion of the lines of
  eq. (4) (the one implementation every predictor calls), its closed form for
  the theta line (:func:`predictor_coefficients`) and the theta line in the
  loop signal ``u`` (:func:`channel_terms`);
- :mod:`~paperlib.prediction.history`: the inputs already sent (:class:`InputHistory`);
- :mod:`~paperlib.prediction.recursive`: the paper's online predictor
  (:class:`RecursivePredictor`), its replay over a record and its noise gain;
- :mod:`~paperlib.prediction.kalman`: the steady-state Kalman filter
  (:class:`ObserverPredictor`), its adapter to the orientation loop
  (:class:`ThetaObserver`) and the noise levels it assumes.

The adaptive predictor's online estimate of its gain is
:class:`paperlib.orientation.AdaptiveGain` (it needs the estimators of :mod:`paperlib.identify`).
"""

from .history import InputHistory
from .kalman import (
    PROCESS_STD,
    ObserverPredictor,
    ThetaObserver,
    camera_noise_std,
    equation_noise_std,
    steady_state_gain,
)
from .kstep import (
    channel_terms,
    default_horizon,
    input_term,
    line_recursion,
    predictor_coefficients,
)
from .recursive import RecursivePredictor, noise_gain, predict_record

__all__ = [
    "PROCESS_STD",
    "InputHistory",
    "ObserverPredictor",
    "RecursivePredictor",
    "ThetaObserver",
    "camera_noise_std",
    "channel_terms",
    "default_horizon",
    "equation_noise_std",
    "input_term",
    "line_recursion",
    "noise_gain",
    "predict_record",
    "predictor_coefficients",
    "steady_state_gain",
]
