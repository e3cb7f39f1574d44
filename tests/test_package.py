"""Tests of the small shared pieces: summary records, figures primitives, dynamics, piecewise."""

import json

import matplotlib
import numpy as np
import pytest

import paperlib as pl
from paperlib.datasets import summary
from paperlib.figures import plot_field_view, plot_record_panels, save
from paperlib.signals import piecewise

matplotlib.use("Agg")


@pytest.fixture
def figures_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("PAPERLIB_FIGURES", str(tmp_path))
    return tmp_path


def test_summary_gathers_every_notebook_into_markdown(figures_tmp):
    summary.Summary("02_a").add("dead time", 215, 216.0, "ms").write()
    summary.Summary("01_b").add("frame rate", 40, 40.0, "frames/s", "from the camera").write()
    text = summary.write_markdown().read_text()
    assert text.index("## 01_b") < text.index("## 02_a")
    assert "| dead time | 215 | 216 | ms | - |" in text
    rows = json.loads((figures_tmp / "summary" / "01_b.json").read_text())
    assert rows[0]["note"] == "from the camera"


def test_save_writes_png_and_returns_a_relative_name(figures_tmp):
    data = pl.PAPER_MODEL.simulate(np.ones(50), -np.ones(50))
    name = save(plot_record_panels(data, t_max=1.0), "panel")
    assert name == "panel.png" and isinstance(name, str)
    assert (figures_tmp / "panel.png").read_bytes()[:4] == b"\x89PNG"
    # a cell ending in save(...) echoes no stray 'panel.png' under the figure
    from IPython.core.formatters import IPythonDisplayFormatter
    assert IPythonDisplayFormatter()(name) is True


def test_field_view_keeps_image_orientation():
    data = pl.PAPER_MODEL.simulate(np.full(80, 5.0), np.full(80, 5.0),
                                   initial=dict(x=100, y=100, theta=0.5))
    ax = plot_field_view(data, robot_px=(20, 15)).axes[0]
    bottom, top = ax.get_ylim()
    assert bottom > top          # y grows downwards, as in the camera image
    assert len(ax.patches) > 2   # field plus robot squares


def test_dynamics_of_eq5_match_the_notes():
    dyn = pl.PAPER_MODEL.dynamics()
    assert dyn.loc["x", "pole_integrator"] == pytest.approx(1.0)
    assert dyn.loc["theta", "pole_velocity"] == pytest.approx(0.564)
    assert dyn.loc["x", "time_constant_ms"] == pytest.approx(70.65, abs=0.05)
    both = dyn.loc["x", "rate_u1"] + dyn.loc["x", "rate_u2"]
    assert both * 10 == pytest.approx(2.66, abs=0.01)   # px per sample at u1 = u2 = 10


def test_dynamics_rate_is_the_simulated_steady_velocity():
    data = pl.PAPER_MODEL.simulate(np.full(400, -1.0), np.full(400, 1.0))
    rate = np.diff(data["theta"].to_numpy())[-1]
    dyn = pl.PAPER_MODEL.dynamics().loc["theta"]
    assert rate == pytest.approx(-dyn.rate_u1 + dyn.rate_u2, rel=1e-9)


def test_piecewise_segments_and_errors():
    u1, u2 = piecewise([(0.27, 5, 5), (0.054, -3, 3)], dt=0.027)
    assert list(u1) == [5.0] * 10 + [-3.0] * 2
    assert list(u2) == [5.0] * 10 + [3.0] * 2
    with pytest.raises(ValueError, match="at least one sample"):
        piecewise([(0.001, 1, 1)], dt=0.027)
    with pytest.raises(ValueError, match="positive sampling time"):
        piecewise([(1.0, 1, 1)], dt=0)


def test_versions_names_the_libraries():
    assert {"numpy", "scipy", "control", "pandas", "matplotlib"} <= set(pl.versions())
