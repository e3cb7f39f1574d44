"""The ELS convergence margin per iteration, and the figures of notebooks 03 and 04 that use it."""

import numpy as np
import pandas as pd
import pytest

from paperlib import PAPER_MODEL, datasets, figures, paper
from paperlib.identify import fit_els, spr_margin, spr_margin_history


@pytest.fixture(scope="module")
def els():
    return fit_els(datasets.load("prbs_identification").iloc[:1500])


def test_each_iteration_has_the_margin_of_its_own_noise_model(els):
    margins = spr_margin_history(els.history)
    assert list(margins.index) == list(range(1, 11))
    assert list(margins.columns) == ["x", "y", "theta"]
    last = spr_margin(els)["margin"]
    np.testing.assert_allclose(margins.loc[10].to_numpy(), last.to_numpy())
    h = els.history
    third = h[(h["iteration"] == 3) & h["coefficient"].isin(["c1", "c2"])]
    table = third.pivot(index="coefficient", columns="line", values="value")
    np.testing.assert_allclose(margins.loc[3, "theta"], spr_margin(table).loc["theta", "margin"])


def test_the_model_itself_may_be_passed(els):
    pd.testing.assert_frame_equal(spr_margin_history(els), spr_margin_history(els.history))
    with pytest.raises(ValueError, match="no iteration history"):
        spr_margin_history(PAPER_MODEL)


def test_margin_of_a_first_order_model_is_positive_when_invertible():
    # Re(1/C) - 1/2 = (1 - c^2) / (2 |C|^2) for C = 1 + c q^-1; |C|^2 is largest, (1 + |c|)^2,
    # at w = pi for c < 0 and at w = 0 for c > 0 (the notebook 04 exercise)
    for c, omega in ((-0.6, np.pi), (0.9, 0.0)):
        table = pd.DataFrame({"x": [c]}, index=["c1"])
        row = spr_margin(table).loc["x"]
        assert row["margin"] == pytest.approx((1 - c**2) / (2 * (1 + abs(c)) ** 2), rel=1e-9)
        assert row["omega"] == pytest.approx(omega)


def test_history_without_noise_terms_is_refused():
    ls_history = pd.DataFrame({"iteration": [0], "line": ["x"], "coefficient": ["a1"],
                               "value": [1.0]})
    with pytest.raises(ValueError, match="no noise coefficients"):
        spr_margin_history(ls_history)
    with pytest.raises(ValueError, match="columns"):
        spr_margin_history(pd.DataFrame({"a": [1]}))


def test_convergence_figure_with_margins_adds_a_row(els):
    margins = spr_margin_history(els.history)
    fig = figures.plot_els_convergence(els.history, paper.COEFFICIENTS, margins=margins)
    assert len(fig.axes) == 12
    line = fig.axes[-1].lines[-1].get_xydata()
    np.testing.assert_allclose(line[:, 1], margins["theta"].to_numpy())


def test_prbs_spectrum_figure_marks_both_frequencies():
    f = np.linspace(0, 18, 50)
    fig = figures.plot_prbs_spectrum(f, np.ones_like(f), np.ones_like(f), 5.7, 12.3)
    xs = [ln.get_xdata()[0] for ln in fig.axes[0].lines[3:]]
    assert xs == [5.7, 12.3]


def test_margin_stderr_is_the_delta_method_with_a_numerical_gradient():
    """The margin's standard error: a finite-difference gradient of min Re(1/C) - 1/2
    through the covariance fit_els keeps of c1, c2."""
    from paperlib import datasets
    from paperlib.identify import fit_els, spr_margin

    model = fit_els(datasets.load("prbs_identification").iloc[:1500])
    table = spr_margin(model)
    for line in table.index:
        c = model.noise[line].to_numpy(float)
        grad = np.zeros(len(c))
        for k in range(len(c)):
            step = np.zeros(len(c))
            step[k] = 1e-6
            up = spr_margin(pd.DataFrame({line: c + step}, index=model.noise.index))
            down = spr_margin(pd.DataFrame({line: c - step}, index=model.noise.index))
            grad[k] = (up["margin"].iloc[0] - down["margin"].iloc[0]) / 2e-6
        cov = np.asarray(model.info["noise_covariance"][line])
        assert table.loc[line, "stderr"] == pytest.approx(np.sqrt(grad @ cov @ grad), rel=1e-3)
    assert np.isnan(spr_margin(model.noise)["stderr"]).all()     # a bare table has none
