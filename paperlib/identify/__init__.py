"""Identification of the eq. (4) model: dead time, sampling time, LS and ELS, validation.

The order of the paper's section 3:

1. :func:`estimate_delay` reads the dead time off a step response (Fig. 4)
   and :func:`delay_samples` turns it into the delay ``d`` [samples].
2. :func:`sampling_time_check` is the sampling-time rule of Billings and
   Aguirre (1995), the paper's ref. [10].
3. :func:`fit_ls` and :func:`fit_els` estimate the twelve coefficients of
   eq. (4) by least squares and by extended least squares (the paper's
   method: 10 iterations, eq. 5). Both build their regressors with the one
   single-output ARX builder :func:`arx_regressors`.
4. :func:`fit_metrics`, :func:`validate` and :func:`residual_correlations`
   judge a model: one-step and free-run fit, residual whiteness and
   residual-input independence with their 95 % bands;
   :func:`validation_residuals`, :func:`whiteness_summary` and
   :func:`prediction_error_vs_horizon` are the same checks as tables.
"""

from .common import INPUT_FACTOR, NA
from .delay import delay_samples, estimate_delay
from .least_squares import COND_LIMIT, NOISE_TOL, fit_els, fit_ls
from .model_checks import prediction_error_vs_horizon, validation_residuals, whiteness_summary
from .regressors import arx_regressors, line_regressors
from .sampling import SamplingTimeCheck, sampling_time_check
from .validation import ResidualCorrelations, fit_metrics, residual_correlations, validate

__all__ = [
    "COND_LIMIT",
    "INPUT_FACTOR",
    "NA",
    "NOISE_TOL",
    "ResidualCorrelations",
    "SamplingTimeCheck",
    "arx_regressors",
    "delay_samples",
    "estimate_delay",
    "fit_els",
    "fit_ls",
    "fit_metrics",
    "line_regressors",
    "prediction_error_vs_horizon",
    "residual_correlations",
    "sampling_time_check",
    "validate",
    "validation_residuals",
    "whiteness_summary",
]
