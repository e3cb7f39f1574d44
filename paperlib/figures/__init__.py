"""Every figure of the repository, one function each; notebooks and
``make reproduce`` draw the same thing by calling them.

``fig4`` ... ``fig10`` draw the paper's figures; ``plot_*`` the others. Each
returns a :class:`matplotlib.figure.Figure` from results computed elsewhere
(no figure computes); :func:`save` writes it to ``figures/`` as PNG.
Submodules group the figures by paper section; everything public is
re-exported here.
"""

from .animation import (
    animate_heading_step,
    animate_path,
    plot_heading_step_filmstrip,
    plot_path_filmstrip,
)
from .common import save, set_style
from .compensation import (
    FIG10_WORDS,
    fig10,
    fig10_margins,
    plot_response_panels,
    plot_settling_vs_gain,
    plot_settling_vs_noise,
)
from .dead_time import fig6, fig7, plot_critical_gain_curve, plot_root_locus
from .identification import (
    fig4,
    fig5,
    plot_dead_time_zoom,
    plot_els_convergence,
    plot_open_closed_loop,
    plot_prbs_spectrum,
    plot_prbs_vs_step_spectra,
    plot_residual_tests,
    plot_sampling_time,
)
from .online import plot_adaptive_loops, plot_gain_tracking
from .position import plot_paths, plot_swap, plot_sweep
from .prediction import fig8, fig9, plot_prediction_error
from .records import plot_field_view, plot_record_panels
from .system import plot_manoeuvre
from .validation import (
    plot_considerations,
    plot_free_run_comparison,
    plot_monte_carlo,
    plot_whiteness_panels,
)
from .whatif import (
    interactive_panel,
    plot_delay_mismatch,
    plot_estimator_bias,
    plot_response_and_locus,
    plot_stability_limits_vs_delay,
    plot_stability_map,
)

__all__ = [
    "animate_heading_step",
    "animate_path",
    "FIG10_WORDS",
    "fig10",
    "fig10_margins",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "interactive_panel",
    "plot_considerations",
    "plot_critical_gain_curve",
    "plot_dead_time_zoom",
    "plot_delay_mismatch",
    "plot_adaptive_loops",
    "plot_els_convergence",
    "plot_estimator_bias",
    "plot_field_view",
    "plot_gain_tracking",
    "plot_free_run_comparison",
    "plot_heading_step_filmstrip",
    "plot_manoeuvre",
    "plot_monte_carlo",
    "plot_open_closed_loop",
    "plot_path_filmstrip",
    "plot_paths",
    "plot_prbs_spectrum",
    "plot_prbs_vs_step_spectra",
    "plot_prediction_error",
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
    "plot_swap",
    "plot_sweep",
    "plot_whiteness_panels",
    "save",
    "set_style",
]
