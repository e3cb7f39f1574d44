"""Figures of notebooks 09 and 10: Fig. 10 (by margin), the disturbance and mismatch panels."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from paperlib import figures
from paperlib.model import PAPER_MODEL
from paperlib.orientation import plants, runners


@pytest.fixture(scope="module")
def runs():
    plant = plants.ModelPlant(PAPER_MODEL)
    return {s: runners.closed_loop(plant, 0.02, 1e-4, s, duration=3.0)
            for s in ("none", "predictor", "smith")}


def test_fig10_axes_markers_and_limits(runs):
    fig = figures.fig10(runs)
    full, zoom = fig.axes
    assert full.get_ylim() == (-0.2, 1.2) and full.get_xlim() == (0.0, 15.0)
    assert zoom.get_xlim() == (0.0, 2.0)
    markers = {line.get_label(): line.get_marker() for line in full.get_lines()}
    assert markers["PI, no compensation"] == "^"
    assert markers["PI + predictor (eq. 5)"] == "o"
    assert markers["PI + Smith predictor"] == "s"
    np.testing.assert_array_equal(full.get_lines()[2].get_ydata(), runs["predictor"]["theta"])
    plt.close(fig)
    fig = figures.fig10(runs, zoom=None)
    assert len(fig.axes) == 1
    plt.close(fig)


def test_fig10_margins_draws_one_panel_per_margin_on_the_papers_axis(runs):
    big = runs["predictor"].assign(theta_true=runs["predictor"]["theta_true"] * 1.5)
    by_margin = {3.0: {"none": [runs["none"]] * 2, "predictor": [big, big]},
                 6.0: {"none": [runs["none"]], "predictor": [runs["predictor"]]}}
    fig = figures.fig10_margins(by_margin)
    assert len(fig.axes) == 2
    assert all(ax.get_ylim() == (-0.2, 1.2) for ax in fig.axes)
    assert "gain margin 3" in fig.axes[0].get_title()
    assert figures.FIG10_WORDS == fig._suptitle.get_text()
    first = fig.axes[0]
    markers = {line.get_label(): line.get_marker() for line in first.get_lines()}
    assert markers["PI, no compensation"] == "^" and markers["PI + predictor (eq. 5)"] == "o"
    # the camera's measurement of the first run, and the peak the axis cuts off, printed
    np.testing.assert_array_equal(first.get_lines()[2].get_ydata(), big["theta"])
    peak = float(big["theta_true"].max())
    assert any(f"median peak {peak:.2f}" in t.get_text() for t in first.texts)
    above = [df["theta_true"].max() > 1.2 for df in (runs["none"], runs["predictor"])]
    assert len(fig.axes[1].texts) == sum(above)
    plt.close(fig)
    with pytest.raises(ValueError, match="empty"):
        figures.fig10_margins({})
    with pytest.raises(ValueError, match="no run"):
        figures.fig10_margins({3.0: {"none": [runs["none"]], "predictor": []}})


def test_fig10_rejects_unknown_scheme_and_empty(runs):
    with pytest.raises(ValueError, match="unknown scheme"):
        figures.fig10({"pid": runs["none"]})
    with pytest.raises(ValueError, match="empty"):
        figures.fig10({})


def test_response_panels_one_axes_per_panel(runs):
    t = runs["none"]["t"]
    panels = {"a": {"none": (t, runs["none"]["theta"])},
              "b": {"delay 7": (t, runs["smith"]["theta"]), "delay 9": (t, 0 * t)}}
    fig = figures.plot_response_panels(panels, setpoint=1.0, xlim=(0, 3), marks={"b": 1.5})
    assert [ax.get_title() for ax in fig.axes] == ["a", "b"]
    labels = [ln.get_label() for ln in fig.axes[1].get_lines()
              if not ln.get_label().startswith("_")]
    assert labels == ["delay 7", "delay 9"]
    assert any(np.allclose(line.get_xdata(), 1.5) for line in fig.axes[1].get_lines())
    plt.close(fig)
    with pytest.raises(ValueError, match="empty"):
        figures.plot_response_panels({})


def test_settling_vs_noise_clips_inf_to_the_axis():
    table = pd.DataFrame({"heading_noise_rad": [0.0, 0.02, 0.0, 0.02],
                          "scheme": ["none", "none", "predictor", "predictor"],
                          "median": [1.0, 1.0, 0.5, 0.8], "min": [1.0, 0.9, 0.5, 0.7],
                          "max": [1.0, 1.1, 0.5, np.inf]})
    fig = figures.plot_settling_vs_noise(table)
    ax = fig.axes[0]
    top = ax.get_ylim()[1]
    assert np.isfinite(top) and top > 1.1
    assert len(ax.containers) == 2                    # one errorbar per scheme
    plt.close(fig)
    with pytest.raises(ValueError, match="columns"):
        figures.plot_settling_vs_noise(table.drop(columns="max"))


def test_settling_vs_gain_one_curve_per_loop_and_the_target_line():
    table = pd.DataFrame({"scheme": ["none"] * 2 + ["predictor"] * 4,
                          "horizon": [0, 0, 5, 5, 7, 7], "factor": 64.0,
                          "kp": [0.01, 0.02, 0.01, 0.02, 0.01, 0.02],
                          "settling_median": [0.8, np.inf, 0.6, 0.5, 0.7, 0.45],
                          "settled": [True, False, True, True, True, False]})
    fig = figures.plot_settling_vs_gain(table, ratio=2.0, y_max=2.0)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "PI, no compensation", "PI + predictor (eq. 5), h = 5", "PI + predictor (eq. 5), h = 7"]
    levels = sorted(line.get_ydata()[0] for line in ax.lines if len(line.get_ydata()) == 2
                    and line.get_ydata()[0] == line.get_ydata()[1])
    assert levels == pytest.approx([0.4, 0.8])        # best uncompensated and half of it
    assert max(np.max(line.get_ydata()) for line in ax.lines) <= 2.0   # inf drawn at the top
    plt.close(fig)
    with pytest.raises(ValueError, match="robot_gain_sweep"):
        figures.plot_settling_vs_gain(table.drop(columns="settled"))
    with pytest.raises(ValueError, match="ratio"):
        figures.plot_settling_vs_gain(table, ratio=0.0)


def test_settling_vs_gain_draws_a_wide_sweep():
    # exercise 5 of notebook 09: 7 horizons x 3 factors, more curves than line styles
    rows = [{"scheme": "predictor", "horizon": h, "factor": f, "kp": k, "settling_median": 0.5,
             "settled": True} for h in range(1, 8) for f in (4.0, 16.0, 64.0) for k in (0.01, 0.02)]
    rows.append({"scheme": "none", "horizon": 0, "factor": 4.0, "kp": 0.01,
                 "settling_median": 0.6, "settled": True})
    fig = figures.plot_settling_vs_gain(pd.DataFrame(rows))
    assert len(fig.axes[0].get_legend().get_texts()) == 22
    plt.close(fig)
