"""Every figure of the repository, one function each; notebooks and
``make reproduce`` draw the same thing by calling them.

``fig4`` ... ``fig10`` draw the paper's figures; ``plot_*`` the others. Each
returns a :class:`matplotlib.figure.Figure` from results computed elsewhere
(no figure computes); :func:`save` writes it to ``figures/`` as PNG.
Submodules group the figures by paper section; everything public is
re-exported here.

The names the identification notebooks used before the figures were renamed
(``fig04_step_response``, ``fig05_prbs_data``, ``record_panels``, ...) remain
as aliases of the new ones (:data:`FORMER_NAMES` lists them) until those notebooks move
to the new names.
"""

from .common import save, set_style
from .compensation import fig10, plot_response_panels, plot_settling_vs_gain, plot_settling_vs_noise
from .dead_time import fig6, fig7, plot_critical_gain_curve, plot_root_locus
from .identification import (
    fig4,
    fig5,
    plot_dead_time_zoom,
    plot_els_convergence,
    plot_excitation,
    plot_open_closed_loop,
    plot_prbs_spectrum,
    plot_prbs_vs_step_spectra,
    plot_residual_tests,
    plot_sampling_time,
    plot_validation,
)
from .prediction import fig8, fig9, plot_prediction_error
from .records import plot_field_view, plot_record_panels
from .system import plot_manoeuvre
from .whatif import (
    interactive_panel,
    plot_delay_mismatch,
    plot_estimator_bias,
    plot_response_and_locus,
    plot_stability_limits_vs_delay,
    plot_stability_map,
)

# Former names used by notebooks 01-03, kept as aliases until those notebooks use the new ones.
fig04_step_response = fig4
fig05_prbs_data = fig5
dead_time_zoom = plot_dead_time_zoom
els_convergence = plot_els_convergence
excitation_plot = plot_excitation
open_closed_loop_plot = plot_open_closed_loop
prbs_vs_step_spectra = plot_prbs_vs_step_spectra
residual_tests_plot = plot_residual_tests
sampling_time_plot = plot_sampling_time
validation_plot = plot_validation
record_panels = plot_record_panels
field_view = plot_field_view
manoeuvre = plot_manoeuvre
#: The aliases above: former name -> new name.
FORMER_NAMES = {
    "fig04_step_response": "fig4", "fig05_prbs_data": "fig5",
    "dead_time_zoom": "plot_dead_time_zoom", "els_convergence": "plot_els_convergence",
    "excitation_plot": "plot_excitation", "open_closed_loop_plot": "plot_open_closed_loop",
    "prbs_vs_step_spectra": "plot_prbs_vs_step_spectra",
    "residual_tests_plot": "plot_residual_tests", "sampling_time_plot": "plot_sampling_time",
    "validation_plot": "plot_validation", "record_panels": "plot_record_panels",
    "field_view": "plot_field_view", "manoeuvre": "plot_manoeuvre",
}

__all__ = [
    "FORMER_NAMES",
    "fig10",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "interactive_panel",
    "plot_critical_gain_curve",
    "plot_dead_time_zoom",
    "plot_delay_mismatch",
    "plot_els_convergence",
    "plot_estimator_bias",
    "plot_excitation",
    "plot_field_view",
    "plot_manoeuvre",
    "plot_open_closed_loop",
    "plot_prbs_vs_step_spectra",
    "plot_prediction_error",
    "plot_prbs_spectrum",
    "plot_record_panels",
    "plot_residual_tests",
    "plot_response_and_locus",
    "plot_response_panels",
    "plot_root_locus",
    "plot_sampling_time",
    "plot_settling_vs_gain",
    "plot_settling_vs_noise",
    "plot_stability_limits_vs_delay",
    "plot_stability_map",
    "plot_validation",
    "save",
    "set_style",
    # former names (aliases)
    "dead_time_zoom",
    "els_convergence",
    "excitation_plot",
    "field_view",
    "fig04_step_response",
    "fig05_prbs_data",
    "manoeuvre",
    "open_closed_loop_plot",
    "prbs_vs_step_spectra",
    "record_panels",
    "residual_tests_plot",
    "sampling_time_plot",
    "validation_plot",
]
