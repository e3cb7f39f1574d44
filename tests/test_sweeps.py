"""Critical gain against delay and prediction error against horizon, against the paper's
numbers and independent computations."""

import numpy as np
import pytest

from paperlib import paper
from paperlib.identify import prediction_error_vs_horizon
from paperlib.model import PAPER_MODEL
from paperlib.orientation.stability import critical_gain_vs_delay
from paperlib.signals import prbs


def closed_loop_radius(model, delay, extra_delay, gain):
    """Largest |pole| of 1 + gain z^-n / ((z - 1)(z - p)) = 0, by numpy's roots."""
    a1, a2 = model.coefficients.loc[["a1", "a2"], "theta"]
    n = delay + extra_delay - 2
    den = np.polymul([1.0, -a1, -a2], np.r_[1.0, np.zeros(max(n, 0))])
    num = np.r_[1.0, np.zeros(max(-n, 0))]
    return np.abs(np.roots(np.polyadd(den, gain * num))).max()


def test_paper_limits_and_the_z6_limit():
    table = critical_gain_vs_delay(PAPER_MODEL, [2, 8], extra_delay=0)
    assert table["critical_gain"].iloc[0] == pytest.approx(0.436, abs=1e-4)       # Fig. 7
    assert table["critical_gain"].iloc[1] == pytest.approx(0.0819, abs=1e-4)      # z^-6
    paper_form = critical_gain_vs_delay(PAPER_MODEL, [paper.DELAY], extra_delay=1)
    assert paper_form["critical_gain"].iloc[0] == pytest.approx(0.0728, abs=1e-4)  # z^-7
    assert paper_form["dead_time"].iloc[0] == paper.THETA_TF_DELAY


def test_columns_follow_the_conventions():
    delays = np.arange(1, 16)
    table = critical_gain_vs_delay(PAPER_MODEL, delays, extra_delay=2)
    assert list(table.columns) == ["delay", "dead_time", "critical_gain", "controller_gain"]
    np.testing.assert_array_equal(table["delay"], delays)
    np.testing.assert_array_equal(table["dead_time"], delays + 2 - 2)
    np.testing.assert_allclose(table["controller_gain"] * PAPER_MODEL.theta_gain(),
                               table["critical_gain"])
    # shifting the delay by one is the same as one sample of extra delay
    shifted = critical_gain_vs_delay(PAPER_MODEL, delays + 1, extra_delay=1)
    np.testing.assert_allclose(shifted["critical_gain"], table["critical_gain"], rtol=1e-12)


def test_limit_separates_stable_from_unstable_and_falls_with_delay():
    table = critical_gain_vs_delay(PAPER_MODEL, range(1, 17))
    assert (np.diff(table["critical_gain"]) < 0).all()
    for d, k in zip(table["delay"], table["critical_gain"], strict=True):
        assert closed_loop_radius(PAPER_MODEL, d, 0, 0.999 * k) < 1.0
        assert closed_loop_radius(PAPER_MODEL, d, 0, 1.001 * k) > 1.0


@pytest.mark.parametrize("delays", [[0, 1], [1.5], [], [np.nan], [[1, 2]]])
def test_bad_delays_raise(delays):
    with pytest.raises(ValueError, match="delays"):
        critical_gain_vs_delay(PAPER_MODEL, delays)


@pytest.mark.parametrize("extra", [-1, 0.5])
def test_bad_extra_delay_raises(extra):
    with pytest.raises(ValueError, match="extra_delay"):
        critical_gain_vs_delay(PAPER_MODEL, [8], extra_delay=extra)


def noiseless_record(model, n=400, seed=0):
    u1 = prbs(n, 10.0, hold=3, seed=seed)
    u2 = prbs(n, 10.0, hold=3, seed=seed + 1)
    return model.simulate(u1, u2, initial=dict(x=100.0, y=80.0, theta=0.3))


def test_prediction_error_is_zero_on_the_model_own_data():
    data = noiseless_record(PAPER_MODEL)
    table = prediction_error_vs_horizon(PAPER_MODEL, data, range(1, 21))
    assert list(table.index) == list(range(1, 21))
    assert table.to_numpy().max() < 1e-8


def test_prediction_error_matches_a_direct_computation_on_common_rows():
    data = noiseless_record(PAPER_MODEL, seed=3)
    coefficients = PAPER_MODEL.coefficients.copy()
    coefficients.loc[["b1", "b2"]] *= 1.2
    wrong = PAPER_MODEL.with_changes(coefficients=coefficients)
    horizons = [1, 4, 12]
    table = prediction_error_vs_horizon(wrong, data, horizons)
    first = 12 + PAPER_MODEL.delay - 1
    assert table.attrs["samples"] == len(data) - first
    for h in horizons:
        error = (wrong.predict(data, h) - data)[["x", "y", "theta"]].iloc[first:]
        np.testing.assert_allclose(table.loc[h], np.sqrt((error ** 2).mean()), rtol=1e-12)
    # a gain error accumulates: the longer the horizon, the larger the error
    assert (np.diff(table.to_numpy(), axis=0) > 0).all()


def test_prediction_error_rejects_bad_horizons_and_short_records():
    data = noiseless_record(PAPER_MODEL, n=30)
    with pytest.raises(ValueError, match="horizons"):
        prediction_error_vs_horizon(PAPER_MODEL, data, [0, 3])
    with pytest.raises(ValueError, match="longer record"):
        prediction_error_vs_horizon(PAPER_MODEL, data, [25])


def test_loop_margins_exact_and_python_control():
    import pandas as pd

    from paperlib.orientation import cases, margins, runners, stability

    loops_table = pd.DataFrame({"scheme": ["none", "none", "predictor", "smith"],
                                "kp": [0.02, 0.0084, 0.0152, 0.0538],
                                "ki": [0.0, 3e-5, 1e-4, 0.0014]},
                               index=["P", "PI", "predictor", "smith"])
    m = margins.loop_margins(PAPER_MODEL, loops_table)
    # a P loop: the exact gain margin is the root-locus limit over Kp, python-control agrees
    k_c = stability.loop_critical_gain(PAPER_MODEL)
    assert m.loc["P", "gain_margin_exact"] == pytest.approx(k_c / 0.02, rel=1e-6)
    assert m.loc["P", "gain_margin"] == pytest.approx(k_c / 0.02, rel=1e-6)
    assert m.loc["PI", "gain_margin"] == pytest.approx(m.loc["PI", "gain_margin_exact"], rel=1e-6)
    # the exact delay margin: n extra samples stable, n + 1 not (P loop: the root locus)
    n = int(m.loc["P", "delay_margin_exact"])
    d = PAPER_MODEL.delay
    assert stability.loop_critical_gain(PAPER_MODEL.with_changes(delay=d + n)) > 0.02
    assert stability.loop_critical_gain(PAPER_MODEL.with_changes(delay=d + n + 1)) < 0.02
    assert (m["delay_margin_exact"] <= m["delay_margin"] + 1e-9).all()
    assert (m["delay_margin"] < m["delay_margin_exact"] + 1).all()
    # noise-to-command gain against a long noisy run (linear loop, no quantisation)
    c = cases.make_cases(PAPER_MODEL, kp=loops_table["kp"].to_numpy(),
                         ki=loops_table["ki"].to_numpy(),
                         scheme=loops_table["scheme"].to_numpy(), noise_std=0.02, seed=3)
    run = runners.simulate_cases(PAPER_MODEL, c, duration=400.0, record=True)
    late = run.t > 50.0
    rms = run.u[late].std(axis=0) / 0.02
    np.testing.assert_allclose(rms, m["noise_to_command"].to_numpy(), rtol=0.1)
    assert m.loc["predictor", "noise_to_command"] > m.loc["PI", "noise_to_command"]
