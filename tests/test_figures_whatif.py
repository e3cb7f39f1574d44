"""Figures of notebook 11: each returns a Figure with the expected panels and contents."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from paperlib import figures, paper, studies
from paperlib.model import PAPER_MODEL
from paperlib.orientation import stability
from paperlib.studies import whatif


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_stability_map_one_panel_per_scheme_and_markers():
    table = whatif.stability_map(PAPER_MODEL, np.geomspace(0.005, 2.0, 8), [1e-4, 1e-3],
                             duration=2.0)
    fig = figures.plot_stability_map(table, markers={"tuned": ("predictor", 0.16, 0.0)},
                                critical={"none": stability.loop_critical_gain(PAPER_MODEL)})
    assert isinstance(fig, Figure)
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["PI alone", "PI + predictor"]
    assert len(fig.axes) == 3                                   # and the colour bar
    labels = panels[1].get_legend_handles_labels()[1]
    assert labels == ["tuned, Ki = 0 (at the edge)"]           # Ki = 0 drawn at the edge
    marker = [ln for ln in panels[1].get_lines() if ln.get_label() == labels[0]][0]
    assert marker.get_ydata()[0] == pytest.approx(1e-4)


def test_delay_mismatch_marks_the_unstable_loops():
    table = whatif.delay_mismatch(PAPER_MODEL, {"pred": ("predictor", 0.16, 0.0)}, [-1, 0, 1],
                              duration=3.0)
    fig = figures.plot_delay_mismatch(table)
    ax = fig.axes[0]
    open_circles = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and ln.get_xdata().size]
    assert sorted(open_circles[0].get_xdata()) == [-1, 1]      # only the mismatched loops
    assert ax.get_yscale() == "log"


def test_critical_gain_figure_shows_the_paper_values():
    table = stability.critical_gain_table(PAPER_MODEL, range(1, 10))
    fig = figures.plot_stability_limits_vs_delay(table)
    assert len(fig.axes) == 2
    star = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "paper, Fig. 6"][0]
    assert (star.get_xdata()[0], star.get_ydata()[0]) == (paper.DELAY,
                                                          paper.CRITICAL_GAIN_WITH_DELAY)
    curve = fig.axes[0].get_lines()[1]                          # the paper's z^-(d-1)
    assert curve.get_ydata()[7] == pytest.approx(0.0728, abs=1e-4)


def test_estimator_bias_one_panel_per_line():
    mc = studies.estimator_monte_carlo(
        studies.coloured_records(noise_levels=(0.0, 1.0), seeds=range(3), n_samples=400),
        methods=("ls", "els"), derived=False)
    fig = figures.plot_estimator_bias(studies.bias_summary(mc))
    assert [ax.get_title() for ax in fig.axes] == ["a1 of the theta line", "a1 of the x line",
                                                   "a1 of the y line"]


def test_response_and_locus_says_whether_the_loop_is_stable():
    k_c = stability.loop_critical_gain(PAPER_MODEL)
    calm = figures.plot_response_and_locus(
        whatif.loop_response_and_poles(PAPER_MODEL, 0.5 * k_c, 0.0, predictor=False))
    wild = figures.plot_response_and_locus(
        whatif.loop_response_and_poles(PAPER_MODEL, 1.2 * k_c, 0.0, predictor=False))
    assert calm.axes[0].get_title().startswith("stable")
    assert wild.axes[0].get_title().startswith("UNSTABLE")
    assert f"{k_c:.4f}" in calm.axes[1].get_title()
    crosses = [ln for ln in wild.axes[1].get_lines() if ln.get_marker() == "x"][0]
    assert np.hypot(crosses.get_xdata(), crosses.get_ydata()).max() > 1.0


def _controls(panel):
    return [c for row in panel.children[:-1] for c in row.children]


def test_interactive_panel_has_the_controls(capsys):
    pytest.importorskip("ipywidgets")
    panel = figures.interactive_panel(PAPER_MODEL, kp=0.02)
    sliders = _controls(panel)
    names = [c.description for c in sliders]
    assert names == ["plant delay D", "assumed delay Dm", "horizon", "predictor", "Kp [u/rad]",
                     "Ki [u/rad/sample]", "model gain error"]
    assert sliders[0].value == PAPER_MODEL.delay and sliders[4].value == pytest.approx(0.02)
    # redrawn when a slider is released, not at every step of a drag
    assert not any(getattr(c, "continuous_update", False) for c in sliders)


def test_interactive_panel_has_fixed_widget_ids(capsys):
    pytest.importorskip("ipywidgets")
    first = figures.interactive_panel(PAPER_MODEL, kp=0.02)
    ids = [first.model_id, first.children[-1].model_id] + [c.model_id for c in _controls(first)]
    assert first.model_id == f"{figures.whatif.PANEL_ID}-box"
    second = figures.interactive_panel(PAPER_MODEL, kp=0.02)
    assert [second.model_id, second.children[-1].model_id] + [
        c.model_id for c in _controls(second)] == ids
    assert first.comm is None and second.comm is not None     # the first one closed
    bundle = second._repr_mimebundle_()
    assert bundle["application/vnd.jupyter.widget-view+json"]["model_id"] == ids[0]


def test_interactive_panel_sliders_act_over_their_whole_range(capsys):
    pytest.importorskip("ipywidgets")
    panel = figures.interactive_panel(PAPER_MODEL, kp=0.02, predictor=False)
    c = {s.description: s for s in _controls(panel)}
    horizon, assumed = c["horizon"], c["assumed delay Dm"]
    assert horizon.max == assumed.value == PAPER_MODEL.delay    # no longer horizon than Dm
    for name in ("assumed delay Dm", "horizon", "model gain error"):
        assert c[name].disabled                                 # they act on the predictor only
    c["predictor"].value = True
    assert not any(s.disabled for s in _controls(panel))
    horizon.value = assumed.value
    assumed.value = 4
    assert (horizon.max, horizon.value) == (4, 4)
    # the delay moves sample by sample: at least 12 px of track a sample (besides the
    # description and the readout, about 150 px)
    width = int(c["plant delay D"].layout.width.removesuffix("px"))
    assert (width - 150) / (c["plant delay D"].max - c["plant delay D"].min) >= 12


def test_interactive_panel_redraws_in_place(capsys):
    pytest.importorskip("ipywidgets")
    panel = figures.interactive_panel(PAPER_MODEL, kp=0.02)
    image = panel.children[-1]
    before = image.value
    assert before[:8] == b"\x89PNG\r\n\x1a\n"
    c = {s.description: s for s in _controls(panel)}
    c["plant delay D"].value = 12
    after = image.value
    assert after != before and after[:8] == b"\x89PNG\r\n\x1a\n"
    c["plant delay D"].value = PAPER_MODEL.delay                # back: the same picture
    assert image.value == before


def test_interactive_panel_stores_a_picture_for_pages_without_a_kernel(capsys):
    pytest.importorskip("ipywidgets")
    import base64

    from paperlib.figures.picture_box import RUN_TO_MOVE

    bundle = figures.interactive_panel(PAPER_MODEL, kp=0.02)._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle   # a live kernel: the widget
    png = base64.b64decode(bundle["image/png"])                    # no kernel: the picture
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) < 150_000
    assert bundle["text/plain"] == RUN_TO_MOVE and "VBox" not in bundle["text/plain"]
