"""Tests of paperlib.model: simulation, k-step prediction, the theta channel, bad input."""

import control
import numpy as np
import pandas as pd
import pytest
from conftest import DT, prbs_inputs, stable_models
from hypothesis import given, settings
from hypothesis import strategies as st

from paperlib import paper
from paperlib.model import OUTPUTS, PAPER_MODEL, RobotModel

FAST = settings(max_examples=25, deadline=None)


def loop_simulation(model, u1, u2, initial):
    """Eq. (4) by a plain loop over time: an independent reference for simulate()."""
    n, d = len(u1), model.delay
    c = model.coefficients
    out = {k: np.zeros(n) for k in OUTPUTS}

    def past(k, j, line):
        return out[line][k - j] if k - j >= 0 else initial[line]

    for k in range(n):
        v1 = u1[k - d] if k - d >= 0 else 0.0
        v2 = u2[k - d] if k - d >= 0 else 0.0
        th = past(k, 1, "theta")
        for line, f in (("theta", 1.0), ("x", np.cos(th)), ("y", np.sin(th))):
            a1, a2, b1, b2 = c[line]
            out[line][k] = (a1 * past(k, 1, line) + a2 * past(k, 2, line)
                            + (b1 * v1 + b2 * v2) * f)
    return out


@FAST
@given(model=stable_models(), seed=st.integers(0, 10_000), n=st.integers(30, 300),
       x0=st.floats(-100, 100), theta0=st.floats(-3, 3))
def test_simulate_matches_loop(model, seed, n, x0, theta0):
    u1, u2 = prbs_inputs(n, seed)
    initial = {"x": x0, "y": 0.0, "theta": theta0}
    data = model.simulate(u1, u2, initial=initial)
    assert list(data.columns) == ["t", "u1", "u2", "x", "y", "theta"]
    np.testing.assert_allclose(data["t"], np.arange(n) * model.dt)
    reference = loop_simulation(model, u1, u2, initial)
    for line in OUTPUTS:
        np.testing.assert_allclose(data[line], reference[line], rtol=1e-9, atol=1e-9)


@FAST
@given(model=stable_models(), seed=st.integers(0, 10_000), n=st.integers(60, 400),
       horizon=st.integers(1, 20))
def test_predict_is_exact_on_noiseless_data(model, seed, n, horizon):
    u1, u2 = prbs_inputs(n, seed, hold=3)
    data = model.simulate(u1, u2, initial={"theta": 0.5})
    for h in sorted({1, horizon, model.delay}):
        predicted = model.predict(data, h)
        missing = h + max(1, model.delay - 1)
        assert predicted[list(OUTPUTS)].iloc[:missing].isna().all().all()
        assert predicted[list(OUTPUTS)].iloc[missing:].notna().all().all()
        for line in OUTPUTS:
            scale = max(1.0, data[line].abs().max())
            np.testing.assert_allclose(predicted[line].iloc[missing:], data[line].iloc[missing:],
                                       rtol=0, atol=1e-10 * scale)


def test_one_step_prediction_formula_on_noisy_data():
    rng = np.random.default_rng(1)
    u1, u2 = prbs_inputs(200, 1)
    data = PAPER_MODEL.simulate(u1, u2)
    data[list(OUTPUTS)] += rng.standard_normal((200, 3))
    predicted = PAPER_MODEL.predict(data, 1)
    k, d = 50, PAPER_MODEL.delay
    a1, a2, b1, b2 = PAPER_MODEL.coefficients["x"]
    expected = (a1 * data["x"][k - 1] + a2 * data["x"][k - 2]
                + (b1 * u1[k - d] + b2 * u2[k - d]) * np.cos(data["theta"][k - 1]))
    assert predicted["x"][k] == pytest.approx(expected, rel=1e-12)
    assert predicted.index.equals(data.index)


def test_theta_tf_poles_zeros_and_gain():
    g = PAPER_MODEL.theta_tf(single_input=True)
    poles = np.sort_complex(control.poles(g))
    expected = np.sort_complex(np.r_[np.zeros(PAPER_MODEL.delay - 2), 0.564, 1.0])
    np.testing.assert_allclose(poles, expected, atol=1e-6)
    assert len(control.zeros(g)) == 0
    assert PAPER_MODEL.theta_gain() == pytest.approx(paper.THETA_GAIN_K)
    np.testing.assert_allclose(g.num[0][0], [paper.THETA_GAIN_K])
    paper_form = PAPER_MODEL.theta_tf(extra_delay=1, single_input=True)
    assert len(control.poles(paper_form)) == paper.THETA_TF_DELAY + 2
    w1, w2 = PAPER_MODEL.theta_input_weights()
    assert w1 == pytest.approx(-1 / 0.0063) and w2 == pytest.approx(1 / 0.0065)


def test_theta_tf_matches_difference_equation():
    g = PAPER_MODEL.theta_tf(single_input=False)
    a1, a2, b1, b2 = PAPER_MODEL.coefficients["theta"]
    z = 0.7 + 0.4j
    expected = z ** -PAPER_MODEL.delay / (1 - a1 / z - a2 / z ** 2)
    response = np.asarray(g(z)).reshape(-1)
    np.testing.assert_allclose(response, [b1 * expected, b2 * expected], rtol=1e-10)


def test_dc_behaviour_stable_and_integrating():
    # stable theta line: DC gain b1 / (1 - a1 - a2) equals the steady state of a step
    coefficients = PAPER_MODEL.coefficients.copy()
    coefficients.loc[["a1", "a2"], "theta"] = [1.2, -0.35]
    model = RobotModel(coefficients, 8, DT)
    n = 400
    data = model.simulate(np.ones(n), np.zeros(n))
    dc = control.dcgain(model.theta_tf(single_input=False))
    b1 = coefficients.loc["b1", "theta"]
    assert np.ravel(dc)[0] == pytest.approx(b1 / (1 - 1.2 + 0.35))
    assert data["theta"].iloc[-1] == pytest.approx(np.ravel(dc)[0], rel=1e-9)
    # eq. (5) integrates: a step gives a ramp of slope b1 / (1 - 0.564) per sample
    data = PAPER_MODEL.simulate(np.ones(n), np.zeros(n))
    slope = np.diff(data["theta"].to_numpy())[-1]
    assert slope == pytest.approx(-0.0063 / (1 - 0.564), rel=1e-9)


def test_with_changes():
    changed = PAPER_MODEL.with_changes(delay=12)
    assert changed.delay == 12 and PAPER_MODEL.delay == paper.DELAY
    assert changed.method == "modified" and changed.stderr is None and changed.history is None
    assert changed.coefficients.equals(PAPER_MODEL.coefficients)
    u1, u2 = prbs_inputs(100, 0)
    a = PAPER_MODEL.simulate(u1, u2)
    b = changed.simulate(u1, u2)
    assert (b["x"].iloc[:12] == 0).all() and not (a["x"].iloc[8:12] == 0).all()
    with pytest.raises(ValueError, match="delay must be a whole number"):
        PAPER_MODEL.with_changes(delay=0)


def test_coefficient_order_is_normalised():
    shuffled = PAPER_MODEL.coefficients.loc[["b2", "a1", "b1", "a2"], ["theta", "x", "y"]]
    model = RobotModel(shuffled, 8, DT)
    assert model.coefficients.equals(PAPER_MODEL.coefficients)


def test_bad_inputs():
    u1, u2 = prbs_inputs(100, 0)
    data = PAPER_MODEL.simulate(u1, u2)
    with pytest.raises(ValueError, match="horizon must be a whole number of steps >= 1"):
        PAPER_MODEL.predict(data, 0)
    with pytest.raises(ValueError, match="horizon must be a whole number"):
        PAPER_MODEL.predict(data, 1.5)
    with pytest.raises(ValueError, match="wrong columns"):
        PAPER_MODEL.predict(data.rename(columns={"theta": "heading"}), 1)
    with pytest.raises(ValueError, match="model has dt = 27 ms"):
        PAPER_MODEL.predict(data.assign(t=data["t"] * 2), 1)
    with pytest.raises(ValueError, match="fewer than"):
        PAPER_MODEL.predict(data.iloc[:10], 5)
    bad = PAPER_MODEL.coefficients.copy()
    bad.loc["a1", "x"] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        RobotModel(bad, 8, DT)
    with pytest.raises(ValueError, match="must have index"):
        RobotModel(PAPER_MODEL.coefficients.rename(index={"a1": "a0"}), 8, DT)
    with pytest.raises(ValueError, match="must have index"):
        RobotModel(PAPER_MODEL.coefficients.drop(columns="y"), 8, DT)
    with pytest.raises(ValueError, match="dt must be a positive"):
        RobotModel(PAPER_MODEL.coefficients, 8, 0.0)
    with pytest.raises(ValueError, match="delay must be a whole number"):
        RobotModel(PAPER_MODEL.coefficients, 2.5, DT)
    with pytest.raises(ValueError, match="same, non-zero length"):
        PAPER_MODEL.simulate(u1, u2[:-1])
    with pytest.raises(ValueError, match="NaN or inf"):
        PAPER_MODEL.simulate(np.r_[np.nan, u1[1:]], u2)
    with pytest.raises(ValueError, match="unknown keys"):
        PAPER_MODEL.simulate(u1, u2, initial={"z": 1.0})
    with pytest.raises(ValueError, match="extra_delay"):
        PAPER_MODEL.theta_tf(extra_delay=-1)
    zero = PAPER_MODEL.coefficients.copy()
    zero.loc["b1", "theta"] = 0.0
    with pytest.raises(ValueError, match="non-zero"):
        RobotModel(zero, 8, DT).theta_gain()
    assert isinstance(PAPER_MODEL.coefficients, pd.DataFrame)
