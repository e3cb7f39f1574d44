"""The one theta plant, the case table, the runners' event times, the predictor-Smith identity."""

import numpy as np
import pandas as pd
import pytest
from conftest import case_closed_loop

from paperlib import signals
from paperlib.model import PAPER_MODEL
from paperlib.orientation import cases as case_tables
from paperlib.orientation import controller, metrics, plants, runners
from paperlib.robot import quantise_command


def _reference_theta_line(a1, a2, b1, b2, delay, u1, u2, torque, jump, quantise):
    """The theta line of eq. (4) written out sample by sample (no arrays over cases)."""
    n = len(u1)
    theta = [0.0, 0.0]                       # theta_{k-1}, theta_k
    out = [0.0]
    for k in range(n - 1):
        i = k + 1 - delay                    # the command sent at i acts now
        c1 = u1[i] if i >= 0 else 0.0
        c2 = u2[i] if i >= 0 else 0.0
        if quantise:
            c1 = min(max(round(c1), -64), 63)
            c2 = min(max(round(c2), -64), 63)
        w1, w2 = PAPER_MODEL.theta_input_weights()
        new = (a1 * theta[1] + a2 * theta[0] + b1 * (c1 + w1 * torque[k])
               + b2 * (c2 + w2 * torque[k]))
        theta = [theta[1] + jump[k], new + jump[k]]
        out.append(theta[1])
    return np.array(out)


@pytest.mark.parametrize("quantise", [False, True])
def test_theta_plant_is_the_step_by_step_difference_equation(quantise):
    rng = np.random.default_rng(4)
    n, delays = 120, np.array([1, 5, 8, 11])
    a1, a2, b1, b2 = PAPER_MODEL.coefficients["theta"]
    u1 = 12 * rng.standard_normal((n, delays.size))
    u2 = 12 * rng.standard_normal((n, delays.size))
    torque = np.where(np.arange(n)[:, None] >= 30, 0.02 * (1 + np.arange(delays.size)), 0.0)
    jump = np.zeros((n, delays.size))
    jump[70] = [0.3, -0.2, 0.1, 0.5]
    plant = plants.ThetaPlant(a1, a2, b1, b2, delays, weights=PAPER_MODEL.theta_input_weights(),
                             quantise=quantise)
    got = [plant.theta.copy()]
    for k in range(n - 1):
        got.append(plant.step(u1[k], u2[k], torque[k], jump[k]).copy())
    got = np.array(got)
    for j, d in enumerate(delays):
        ref = _reference_theta_line(a1, a2, b1, b2, int(d), u1[:, j], u2[:, j], torque[:, j],
                                    jump[:, j], quantise)
        np.testing.assert_allclose(got[:, j], ref, rtol=0, atol=1e-12)


def test_theta_plant_noise_is_the_counter_generator():
    a1, a2, b1, b2 = PAPER_MODEL.coefficients["theta"]
    plant = plants.ThetaPlant(a1, a2, b1, b2, [8, 8, 8], weights=(1.0, 1.0),
                             noise_std=[0.0, 0.02, 0.5], seeds=[3, 4, 5])
    for k in range(5):
        expected = np.array([0.0, 0.02, 0.5]) * signals.gaussian_noise([3, 4, 5], k)
        np.testing.assert_array_equal(plant.measure() - plant.theta, np.r_[0.0, expected[1:]])
        plant.step(np.zeros(3), np.zeros(3))


def test_quantisation_is_the_robot_law():
    u = np.array([-80.0, -2.5, -0.5, 0.49, 1.5, 2.5, 70.0])
    np.testing.assert_array_equal(quantise_command(u), [-64, -2, -0, 0, 2, 2, 63])


def test_distinct_event_times_are_each_applied_at_their_own_time():
    """Disturbance at 2.5 s, output jump at 5 s: swapping the two times must fail this test."""
    gains = dict(kp=0.02, ki=0.0002)
    cases = case_tables.make_cases(PAPER_MODEL, scheme=["none", "predictor", "smith"] * 2,
                                   disturbance=[0.01] * 3 + [0.0] * 3,
                                   output_step=[0.0] * 3 + [0.3] * 3,
                                   disturbance_time=2.5, output_step_time=5.0, **gains)
    run = runners.simulate_cases(PAPER_MODEL, cases, duration=8.0, record=True)
    plain = runners.simulate_cases(PAPER_MODEL, cases.assign(disturbance=0.0, output_step=0.0),
                                   duration=8.0, record=True)
    t = run.t
    for i in range(6):
        ref = case_closed_loop(PAPER_MODEL, cases.iloc[i], duration=8.0)
        np.testing.assert_allclose(run.theta_true[:, i], ref["theta_true"], rtol=0, atol=1e-12)
        changed = np.flatnonzero(np.abs(run.theta_true[:, i] - plain.theta_true[:, i]) > 1e-12)
        event = 2.5 if i < 3 else 5.0
        assert t[changed[0]] == pytest.approx(event + (PAPER_MODEL.dt if i < 3 else 0.0),
                                              abs=PAPER_MODEL.dt)
    # the step metrics stop at each case's own event; the disturbance metrics start there
    m = run.metrics
    assert (m["iae"].to_numpy()[:3] < m["iae"].to_numpy()[3:]).all()
    np.testing.assert_allclose(
        m["iae_disturbance"],
        [metrics.iae(t, run.theta_true[:, i], 1.0, start=2.5 if i < 3 else 5.0)[0]
         for i in range(6)], rtol=1e-12)


def test_make_cases_owns_the_defaults_and_the_horizon_rule():
    table = case_tables.make_cases(PAPER_MODEL, kp=[0.1, 0.2, 0.3],
                                   scheme=["none", "predictor", "smith"])
    assert list(table.columns) == list(case_tables.CASE_COLUMNS)
    assert list(table["horizon"]) == [0, PAPER_MODEL.delay - 1, PAPER_MODEL.delay - 1]
    assert (table["true_delay"] == PAPER_MODEL.delay).all() and (table["ki"] == 0).all()
    given = case_tables.make_cases(PAPER_MODEL, kp=0.1, scheme=["none", "predictor"], horizon=3)
    assert list(given["horizon"]) == [0, 3]
    np.testing.assert_array_equal(controller.scheme_horizon(["smith", "none"], [9, 9]), [8, 0])
    with pytest.raises(ValueError, match="kp"):
        case_tables.make_cases(PAPER_MODEL, scheme="none")
    with pytest.raises(ValueError, match="one length"):
        case_tables.make_cases(PAPER_MODEL, kp=[0.1, 0.2], seed=[1, 2, 3])


def test_loop_batch_unpacks_and_converts_to_pandas():
    cases = case_tables.make_cases(PAPER_MODEL, kp=[0.05, 0.1], scheme="predictor")
    run = runners.simulate_cases(PAPER_MODEL, cases, duration=1.0, record=True)
    table, traj = run
    assert table is run.metrics and set(traj) == {"t", "theta", "theta_true", "theta_fed", "u"}
    long = run.to_pandas()
    assert len(long) == 2 * run.t.size
    np.testing.assert_array_equal(long.loc[long.case == 1, "u"], run.u[:, 1])
    assert runners.simulate_cases(PAPER_MODEL, cases, duration=1.0).u is None


def test_predictor_and_smith_are_identical_on_the_nominal_loop():
    """Same PI, exact noise-free model: both feed theta_{k+h}, so the responses coincide."""
    cases = case_tables.make_cases(PAPER_MODEL, kp=[0.05, 0.1, 0.15] * 2, ki=0.002,
                                   scheme=["predictor"] * 3 + ["smith"] * 3)
    run = runners.simulate_cases(PAPER_MODEL, cases, record=True)
    assert np.abs(run.theta_true[:, :3] - run.theta_true[:, 3:]).max() < 1e-12
    assert np.abs(run.u[:, :3] - run.u[:, 3:]).max() < 1e-12
    # and they part as soon as the model is wrong
    wrong = runners.simulate_cases(PAPER_MODEL, cases.assign(gain_error=0.3), record=True)
    assert np.abs(wrong.theta_true[:, :3] - wrong.theta_true[:, 3:]).max() > 1e-3


def test_metrics_take_the_band_and_compute_iae_offset_and_variance():
    t = np.arange(200) * 0.05
    y = 1 - np.exp(-t)                      # first order, time constant 1 s
    for band in (0.02, 0.05, 0.1):
        s = metrics.step_metrics(t, y, 1.0, band=band)
        assert s["settling_time"] == pytest.approx(-np.log(band), abs=1e-3)
    assert metrics.iae(t, y, 1.0)[0] == pytest.approx(np.sum(np.exp(-t)) * 0.05)
    assert metrics.steady_offset(t, y, 1.0, start=5.0)[0] == pytest.approx(
        np.exp(-t[t >= 5.0]).mean())
    u = np.sin(t)[:, None] * [1.0, 2.0]
    np.testing.assert_allclose(metrics.command_variance(t, u), np.var(u, axis=0))
    with pytest.raises(ValueError, match="band"):
        metrics.step_metrics(t, y, 1.0, band=5.0)
    with pytest.raises(ValueError, match="no sample"):
        metrics.iae(t, y, 1.0, start=100.0)


def test_model_plant_theta_is_the_batch_plant():
    case = case_tables.make_cases(PAPER_MODEL, kp=0.08, ki=0.002, scheme="smith",
                                  noise_std=0.02, seed=9, true_delay=9)
    one = case_closed_loop(PAPER_MODEL, case.iloc[0], quantise=True)
    batch = runners.simulate_cases(PAPER_MODEL, case, quantise=True, record=True)
    np.testing.assert_array_equal(one["theta"], batch.theta[:, 0])
    np.testing.assert_array_equal(one["u"], batch.u[:, 0])
    assert isinstance(one, pd.DataFrame)
