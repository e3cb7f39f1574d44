"""Prediction of the delayed outputs (section 5): the recursive d-step predictor
and the steady-state Kalman filter. It stands below the orientation loop,
which uses it.
"""

from .observer import (
    ObserverPredictor,
    RecursivePredictor,
    ThetaObserver,
    ThetaObserverBatch,
    camera_noise_std,
    equation_noise_std,
    noise_gain,
    predict_record,
    steady_state_gain,
)

__all__ = [
    "ObserverPredictor",
    "RecursivePredictor",
    "ThetaObserver",
    "ThetaObserverBatch",
    "camera_noise_std",
    "equation_noise_std",
    "noise_gain",
    "predict_record",
    "steady_state_gain",
]
