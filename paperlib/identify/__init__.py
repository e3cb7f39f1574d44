"""Identification of the eq. (4) model: dead time, sampling time, LS and ELS, validation.

The order of the paper's section 3:

1. :func:`estimate_delay` reads the dead time off a step response (Fig. 4)
   and :func:`delay_samples` turns it into the delay ``d`` [samples].
2. :func:`sampling_time_check` is the sampling-time rule of Billings and
   Aguirre (1995), the paper's ref. [10].
3. :func:`fit_ls` and :func:`fit_els` estimate the twelve coefficients of
   eq. (4) by least squares and by extended least squares (the paper's
   method: 10 iterations, eq. 5). Every estimator and the structure scans
   build their regressors with the one ARX builder :func:`arx_regressors`
   (:func:`line_regressors` for a line of a dataset) and solve in its
   velocity basis (module ``regressors``).
4. :func:`fit_iv` (instrumental variables) and :func:`fit_pem` (the
   prediction-error method, ARMAX or output error) estimate the same
   structure without the bias that measurement noise gives least squares;
   :func:`fit_rls` and :func:`fit_rels` are the recursive forms of LS and
   ELS (forgetting, a wind-up remedy; module ``recursive``);
   :func:`fit_channel` fits the theta line in the loop's one signal ``u``,
   what closed-loop data can identify (module ``channel``, with
   :func:`channel_row` and :func:`applied_signal`);
   :func:`spr_margin` is the convergence condition of ELS
   (:func:`spr_margin_history`: at every iteration).
5. :func:`fit_metrics`, :func:`validate`, :func:`residual_correlations` and
   :func:`ljung_box` judge a model: one-step and free-run fit, residual
   whiteness and residual-input independence with their 95 % bands;
   :func:`validation_residuals`, :func:`whiteness_summary` and
   :func:`prediction_error_vs_horizon` are the same checks as tables;
   :func:`validation_scores` and :func:`whiteness_table` compare several models
   (all in module ``validation``).
6. :func:`delay_scan` and :func:`structure_scan` choose the delay and the
   structure by information criteria and validation error.

One file per estimator family: ``least_squares`` (LS, ELS), ``iv``, ``pem``,
``recursive``, ``channel``;
``regressors``, ``delay``, ``sampling``, ``validation``, ``selection``;
``common`` holds the helpers they share. Defaults such as the delay come from
:mod:`paperlib.paper`.
"""

from .channel import applied_signal, channel_row, fit_channel
from .common import INPUT_FACTOR, NA
from .delay import delay_samples, estimate_delay
from .iv import fit_iv, iv_instruments
from .least_squares import COND_LIMIT, NOISE_TOL, fit_els, fit_ls, spr_margin, spr_margin_history
from .pem import NOISE_MODELS, fit_pem, reflect_into_unit_circle
from .recursive import RecursiveFit, fit_rels, fit_rls
from .regressors import arx_regressors, line_regressors
from .sampling import SamplingTimeCheck, sampling_time_check
from .selection import (
    ESTIMATORS,
    arx_line_predict,
    delay_scan,
    fit_arx_line,
    information_criteria,
    noise_parameters,
    structure_scan,
)
from .validation import (
    ResidualCorrelations,
    fit_metrics,
    ljung_box,
    normalised_autocorrelation,
    prediction_error_vs_horizon,
    residual_correlations,
    validate,
    validation_residuals,
    validation_scores,
    whiteness_summary,
    whiteness_table,
)

__all__ = [
    "COND_LIMIT",
    "ESTIMATORS",
    "INPUT_FACTOR",
    "NA",
    "NOISE_MODELS",
    "NOISE_TOL",
    "RecursiveFit",
    "ResidualCorrelations",
    "SamplingTimeCheck",
    "applied_signal",
    "arx_line_predict",
    "arx_regressors",
    "channel_row",
    "delay_samples",
    "delay_scan",
    "estimate_delay",
    "fit_arx_line",
    "fit_channel",
    "fit_els",
    "fit_iv",
    "fit_ls",
    "fit_metrics",
    "fit_pem",
    "fit_rels",
    "fit_rls",
    "information_criteria",
    "noise_parameters",
    "iv_instruments",
    "line_regressors",
    "ljung_box",
    "normalised_autocorrelation",
    "reflect_into_unit_circle",
    "prediction_error_vs_horizon",
    "residual_correlations",
    "sampling_time_check",
    "spr_margin",
    "spr_margin_history",
    "structure_scan",
    "validate",
    "validation_residuals",
    "validation_scores",
    "whiteness_summary",
    "whiteness_table",
]
