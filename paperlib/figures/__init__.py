"""Every figure of the repository, one function each; notebooks and
``make reproduce`` draw the same thing by calling them.

Each ``figN(...)`` returns a :class:`matplotlib.figure.Figure`; :func:`save`
writes it to ``figures/`` as PNG. Submodules group the figures by paper
section; everything public is re-exported here.
"""

from . import animation
from .animation import heading_step_filmstrip, heading_step_gif, path_filmstrip, path_gif
from .common import save, set_style
from .control import fig10, response_panels, settling_vs_gain, settling_vs_noise
from .dead_time import critical_gain_curve, fig6, fig7, root_locus
from .identification import (
    dead_time_zoom,
    els_convergence,
    excitation_plot,
    fig04_step_response,
    fig05_prbs_data,
    open_closed_loop_plot,
    prbs_vs_step_spectra,
    residual_tests_plot,
    sampling_time_plot,
    validation_plot,
)
from .position import plot_paths, plot_swap, plot_sweep
from .prediction import fig8, fig9, prediction_error
from .records import field_view, record_panels
from .system import manoeuvre
from .whatif import (
    delay_mismatch,
    estimator_bias,
    interactive_panel,
    response_and_locus,
    stability_limits_vs_delay,
    stability_map,
)

__all__ = [
    "animation",
    "heading_step_filmstrip",
    "heading_step_gif",
    "path_filmstrip",
    "path_gif",
    "plot_paths",
    "plot_swap",
    "plot_sweep",
    "critical_gain_curve",
    "dead_time_zoom",
    "delay_mismatch",
    "els_convergence",
    "estimator_bias",
    "excitation_plot",
    "field_view",
    "fig04_step_response",
    "fig05_prbs_data",
    "fig10",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "interactive_panel",
    "manoeuvre",
    "open_closed_loop_plot",
    "prbs_vs_step_spectra",
    "prediction_error",
    "record_panels",
    "residual_tests_plot",
    "response_and_locus",
    "response_panels",
    "root_locus",
    "sampling_time_plot",
    "save",
    "set_style",
    "settling_vs_gain",
    "settling_vs_noise",
    "stability_limits_vs_delay",
    "stability_map",
    "validation_plot",
]
