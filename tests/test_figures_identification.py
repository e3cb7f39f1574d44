"""Light tests of paperlib.figures.identification: each function returns the expected axes."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from paperlib import datasets, figures, paper, signals, studies  # noqa: E402
from paperlib.identify import fit_els, residual_correlations, sampling_time_check  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def fitted():
    data = datasets.load("prbs_identification")
    return data, fit_els(data)


def test_fig04_marks_the_dead_time_on_three_panels():
    step = datasets.load("step_response")
    fig = figures.fig4(step, 0.216)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    # the shaded band spans step time .. step time + dead time
    band = fig.axes[1].patches[0].get_bbox()
    assert band.x0 == pytest.approx(0.216)
    assert band.x1 == pytest.approx(0.432)
    assert fig.axes[2].get_xlim()[1] <= 2.5
    flat = step.assign(u1=0.0, u2=0.0)
    with pytest.raises(ValueError, match="no step"):
        figures.fig4(flat, 0.2)
    with pytest.raises(ValueError, match="no step"):
        figures.plot_dead_time_zoom(flat, 0.2)
    assert len(figures.plot_dead_time_zoom(step, 0.216).axes) == 1


def test_fig05_and_the_prbs_spectra():
    data = datasets.load("prbs_identification")
    fig = figures.fig5(data)
    assert len(fig.axes) == 3 and fig.axes[2].get_xlim()[1] <= 30.0
    u = signals.prbs(512, 10, hold=3, seed=0)
    step = signals.step(512, 10, start=256)
    fig = figures.plot_prbs_vs_step_spectra(signals.input_spectrum(u, paper.DT),
                                            signals.input_spectrum(step, paper.DT))
    assert len(fig.axes) == 3 and len(fig.axes[1].lines) == 2


def test_sampling_time_plot_has_one_axes_per_signal_plus_the_band():
    t = np.arange(4000) * 0.003
    y = np.sin(2 * np.pi * t / 0.6) + 0.2 * np.sin(2 * np.pi * t / 0.17)
    checks = {"a": sampling_time_check(y, 0.003), "b": sampling_time_check(y ** 3, 0.003)}
    fig = figures.plot_sampling_time(checks, T=paper.DT)
    assert len(fig.axes) == 3
    with pytest.raises(ValueError, match="empty"):
        figures.plot_sampling_time({})


def test_els_validation_and_residual_figures(fitted):
    data, els = fitted
    fig = figures.plot_els_convergence(els.history, paper.COEFFICIENTS)
    assert len(fig.axes) == 9
    first = fig.axes[0].lines[0].get_xydata()
    assert first[0, 0] == 0 and first[-1, 0] == 10
    corr = residual_correlations(els.residuals, data[["u1", "u2"]])
    fig = figures.plot_residual_tests(corr, title="t")
    assert len(fig.axes) == 6


def test_experiment_figures():
    loop = studies.open_closed_loop_study(seeds=[0], n=400)
    fig = figures.plot_open_closed_loop(loop)
    assert len(fig.axes) == 2 and len(fig.axes[0].patches) == 2


def test_the_considerations_figure_draws_the_summary():
    from paperlib import studies
    stored = studies.load_studies()
    summary = studies.considerations_summary(stored["open_closed_loop"], stored["amplitude"],
                                                 stored["walls"])
    fig = figures.plot_considerations(summary)
    assert len(fig.axes) == 3
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert "noise-free-els" in labels and "ELS" in labels
