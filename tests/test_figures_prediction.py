"""Figures of notebook 08: the block diagram, the predicted trajectory, the error curves."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from paperlib import figures
from paperlib.identify import prediction_error_vs_horizon
from paperlib.model import PAPER_MODEL
from paperlib.signals import prbs


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture
def record():
    u1 = prbs(300, 10.0, hold=3, seed=1) + 5
    u2 = prbs(300, 10.0, hold=3, seed=2) + 5
    return PAPER_MODEL.simulate(u1, u2, initial=dict(x=60.0, y=60.0, theta=0.2))


@pytest.mark.parametrize("delay", [8, 12])
def test_fig8_labels_the_prediction_with_the_delay(delay):
    fig = figures.fig8(delay=delay)
    texts = " ".join(t.get_text() for t in fig.axes[0].texts)
    assert f"x(k+{delay})" in texts and f"d = {delay} samples" in texts
    for block in ("controller", "robot", "vision", "predictor"):
        assert block in texts
    assert not fig.axes[0].axison


def test_fig9_one_panel_per_prediction_in_image_coordinates(record):
    predictions = {"a": PAPER_MODEL.predict(record, 10), "b": PAPER_MODEL.predict(record, 3)}
    fig = figures.fig9(record, predictions, field_px=(480.0, 360.0), robot_px=(39.0, 32.0))
    assert len(fig.axes) == 2
    for ax, predicted in zip(fig.axes, predictions.values(), strict=True):
        assert ax.get_xlim() == (0.0, 350.0) and ax.get_ylim() == (200.0, 0.0)   # y down
        dotted = next(line for line in ax.lines if line.get_label() == "predicted")
        assert dotted.get_linestyle() == ":"
        np.testing.assert_array_equal(dotted.get_xdata(), predicted["x"])
    with pytest.raises(ValueError, match="predictions"):
        figures.fig9(record, {}, field_px=(480.0, 360.0), robot_px=(39.0, 32.0))


def test_prediction_error_draws_each_table_in_three_panels(record):
    tables = {"model": prediction_error_vs_horizon(PAPER_MODEL, record, range(1, 6)),
              "other": prediction_error_vs_horizon(PAPER_MODEL.with_changes(delay=7), record,
                                                   range(1, 6))}
    fig = figures.plot_prediction_error(tables, marks=[(3, "three")])
    assert len(fig.axes) == 3
    for ax, column in zip(fig.axes, ["x", "y", "theta"], strict=True):
        curves = [line for line in ax.lines if line.get_label() in tables]
        assert [c.get_label() for c in curves] == list(tables)
        np.testing.assert_allclose(curves[1].get_ydata(), tables["other"][column])
