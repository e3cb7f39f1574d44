"""Figures of notebook 07: root loci and the critical gain against the delay."""

import control
import matplotlib.pyplot as plt
import numpy as np
import pytest

from paperlib import figures
from paperlib.model import PAPER_MODEL
from paperlib.orientation.rootlocus import (
    dead_time_locus,
    delay_free_locus,
    locus_map,
    monic_theta_tf,
)
from paperlib.orientation.stability import critical_gain_vs_delay


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def critical_markers(ax):
    return next(line for line in ax.lines if line.get_label().startswith("poles at the critical"))


def test_fig6_draws_nine_branches_and_the_critical_poles_on_the_circle():
    fig = figures.fig6(dead_time_locus(PAPER_MODEL, extra_delay=1))
    ax = fig.axes[0]
    assert len(fig.axes) == 2                                 # the plane and the magnified part
    assert ax.get_xlim() == pytest.approx((-1.1, 1.1))
    assert ax.get_ylim() == pytest.approx((-1.1, 1.1))
    branches = [line for line in ax.lines if line.get_color() == "C0"]
    assert len(branches) == 9                                 # 7 poles at 0, and 1, 0.564
    assert "7 poles" in [t.get_text() for t in ax.texts]
    marker = critical_markers(ax)
    assert "0.0728" in marker.get_label()
    radius = np.hypot(marker.get_xdata(), marker.get_ydata())
    np.testing.assert_allclose(radius, 1.0, atol=1e-6)
    assert len(radius) == 2                                   # a complex pair crosses


def test_fig7_crosses_where_the_constant_term_reaches_one():
    ax = figures.fig7(delay_free_locus(PAPER_MODEL)).axes[0]
    marker = critical_markers(ax)
    assert "0.4360" in marker.get_label()
    np.testing.assert_allclose(marker.get_xdata(), 1.564 / 2, atol=1e-6)   # Re of the pair


def test_root_locus_branches_start_at_the_open_loop_poles():
    sys = monic_theta_tf(PAPER_MODEL.with_changes(delay=3))
    ax = figures.plot_root_locus(locus_map(sys)).axes[0]
    starts = sorted(complex(line.get_xdata()[0], line.get_ydata()[0]).real
                    for line in ax.lines if line.get_color() == "C0")
    np.testing.assert_allclose(starts, [0.0, 0.564, 1.0], atol=1e-9)


def test_root_locus_rejects_continuous_systems_bad_zoom_and_uncomputed_input():
    with pytest.raises(ValueError, match="discrete"):
        figures.plot_root_locus(locus_map(control.tf([1.0], [1.0, 1.0])))
    with pytest.raises(ValueError, match="zoom"):
        figures.plot_root_locus(locus_map(monic_theta_tf(PAPER_MODEL)), zoom=(1.0, 0.5, -0.2, 0.2))
    # the figures draw a computed locus: a transfer function or a model is refused, with the fix
    with pytest.raises(ValueError, match="locus_map"):
        figures.plot_root_locus(monic_theta_tf(PAPER_MODEL))
    with pytest.raises(ValueError, match="dead_time_locus"):
        figures.fig6(PAPER_MODEL)
    with pytest.raises(ValueError, match="delay_free_locus"):
        figures.fig7(locus_map(monic_theta_tf(PAPER_MODEL)))


def test_critical_gain_curve_plots_the_table_and_the_marks():
    table = critical_gain_vs_delay(PAPER_MODEL, np.arange(2, 18))
    fig = figures.plot_critical_gain_curve(table, marks=[(6, "d = 8")],
                                      paper_points=[(7, 0.07, "paper")])
    ax = fig.axes[0]
    curve = ax.lines[0]
    np.testing.assert_array_equal(curve.get_xdata(), np.arange(16))
    np.testing.assert_allclose(curve.get_ydata(), table["critical_gain"])
    assert any("d = 8: K = 0.0819" in t.get_text() for t in ax.texts)
