"""The online predictors (paperlib.prediction): the paper's recursion and the Kalman filter."""

import numpy as np
import pytest

from paperlib import PAPER_MODEL
from paperlib.prediction import (
    ObserverPredictor,
    RecursivePredictor,
    ThetaObserver,
    camera_noise_std,
    predict_record,
    steady_state_gain,
)
from paperlib.signals import prbs


def _record(n=500, seed=1):
    u1 = prbs(n, 8, hold=5, seed=seed) + 6
    u2 = prbs(n, 8, hold=5, seed=seed + 1) + 6
    return PAPER_MODEL.simulate(u1, u2, initial=dict(x=100, y=100, theta=0.3))


@pytest.mark.parametrize("horizon", [1, 4, 7])
def test_online_recursion_equals_the_batch_predictor_of_section_5(horizon):
    data = _record()
    reference = PAPER_MODEL.predict(data, horizon)
    got = predict_record(RecursivePredictor(), data, horizon)
    rows = reference["x"].notna()
    for c in ("x", "y", "theta"):
        np.testing.assert_array_equal(got.loc[rows, c], reference.loc[rows, c])


def test_observer_on_noiseless_data_gives_the_papers_prediction():
    data = _record()
    reference = PAPER_MODEL.predict(data, 7)
    got = predict_record(ObserverPredictor(), data, 7)
    rows = reference["x"].notna()
    # x and theta lines have a1 + a2 = 1, so the robot at rest is their exact state: equal
    for c in ("x", "theta"):
        np.testing.assert_allclose(got.loc[rows, c], reference.loc[rows, c], atol=1e-9)
    # the printed y line has a1 + a2 = 0.9998: the state [y0, y0] is slightly wrong at the
    # start, and the filter's error decays (it converges to the paper's prediction)
    err = np.abs(got.loc[rows, "y"] - reference.loc[rows, "y"]).to_numpy()
    assert err[:20].max() > 1e-6
    assert err[-100:].max() < 1e-3 * err[:20].max()


def test_observer_converges_from_a_wrong_start():
    data = _record(300)
    observer = ObserverPredictor()
    z = data[["x", "y", "theta"]].to_numpy()
    u = data[["u1", "u2"]].to_numpy()
    observer.reset(z[0] + [20.0, -15.0, 0.5])               # far from the truth
    errors = []
    for k in range(1, len(data)):
        estimate = observer.update(z[k], u[k - 1])[0]
        errors.append(np.abs(estimate - z[k]))
    errors = np.array(errors)
    assert errors[0].min() > 0.01
    assert errors[-50:].max() < 1e-6


def test_observer_attenuates_camera_noise_where_the_papers_predictor_amplifies_it():
    data = _record(800)
    noisy = data.copy()
    rng = np.random.default_rng(0)
    r = camera_noise_std()
    noisy["theta"] += r["theta"] * rng.standard_normal(len(data))
    clean = PAPER_MODEL.predict(data, 7)["theta"]
    spread = {}
    for name, p in (("paper", RecursivePredictor()), ("observer", ObserverPredictor())):
        spread[name] = float(np.nanstd(predict_record(p, noisy, 7)["theta"] - clean))
    assert spread["paper"] > 2.3 * r["theta"]       # the 2.6x amplification of section 5
    assert spread["observer"] < 0.6 * spread["paper"]


def test_kalman_gain_solves_the_riccati_equation_and_orders_with_the_noise():
    a1, a2 = PAPER_MODEL.coefficients.loc[["a1", "a2"], "theta"]
    m = steady_state_gain(a1, a2, 0.02, 0.02)
    assert 0 < m[0] < 1
    # more trust in the model (smaller process noise) -> smaller gain
    low, high = steady_state_gain(a1, a2, 0.002, 0.02), steady_state_gain(a1, a2, 0.2, 0.02)
    assert low[0] < m[0] < high[0]
    # python-control's dlqe computes the predictor-form gain L = A M for the same system
    import control
    A = np.array([[a1, a2], [1.0, 0.0]])
    L, _, _ = control.dlqe(A, np.array([[1.0], [0.0]]), np.array([[1.0, 0.0]]),
                           np.array([[0.02 ** 2]]), np.array([[0.02 ** 2]]))
    np.testing.assert_allclose(np.asarray(L).ravel(), A @ m, rtol=1e-8)


def test_theta_only_predictor_for_the_orientation_loop():
    data = _record()
    p = ObserverPredictor(outputs=("theta",), n=1)
    full = ObserverPredictor()
    got = predict_record(p, data[["t", "u1", "u2", "x", "y", "theta"]], 7)
    ref = predict_record(full, data, 7)
    np.testing.assert_allclose(got["theta"], ref["theta"], atol=1e-12)


def test_mixed_batch_equals_separate_predictors():
    data = _record(200)
    z = data[["x", "y", "theta"]].to_numpy()
    u = data[["u1", "u2"]].to_numpy()
    model12 = PAPER_MODEL.with_changes(delay=12)
    batch = ObserverPredictor(n=3, delay=[8, 12, 12], filtered=[True, False, True])
    alone = [ObserverPredictor(), RecursivePredictor(model12), ObserverPredictor(model12)]
    batch.reset(np.tile(z[0], (3, 1)))
    for p in alone:
        p.reset(z[0])
    for k in range(1, len(data)):
        batch.update(np.tile(z[k], (3, 1)), u[k - 1])
        for p in alone:
            p.update(z[k], u[k - 1])
        got = batch.predict()
        for i, p in enumerate(alone):
            np.testing.assert_allclose(got[i], p.predict()[0], rtol=0, atol=1e-9)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="horizon"):
        RecursivePredictor(horizon=0)
    started = RecursivePredictor()
    started.reset([100.0, 100.0, 0.0])
    with pytest.raises(ValueError, match="horizon"):
        started.predict(0)
    with pytest.raises(ValueError, match="include 'theta'"):
        RecursivePredictor(outputs=("x", "y"))
    with pytest.raises(ValueError, match="before any measurement"):
        RecursivePredictor().predict()
    p = RecursivePredictor(n=2)
    with pytest.raises(ValueError, match="shape"):
        p.update(np.zeros((3, 3)), (0.0, 0.0))
    with pytest.raises(ValueError, match="NaN"):
        p.update(np.full((2, 3), np.nan), (0.0, 0.0))
    with pytest.raises(ValueError, match="process_std"):
        steady_state_gain(1.5, -0.5, 0.0, 0.02)


# ------------------------------------------------- the orientation loop's theta observer
def test_gain_is_the_limit_of_the_covariance_recursion():
    a1, a2 = PAPER_MODEL.coefficients.loc[["a1", "a2"], "theta"]
    F = np.array([[a1, a2], [1.0, 0.0]])
    H = np.array([[1.0, 0.0]])
    Q = np.diag([0.01 ** 2, 0.0])
    R = 0.02 ** 2
    P = np.eye(2)
    for _ in range(5000):                     # prior covariance, filter form
        K = P @ H.T / (H @ P @ H.T + R)
        P = F @ (P - K @ H @ P) @ F.T + Q
    np.testing.assert_allclose(steady_state_gain(a1, a2, 0.01, 0.02),
                               (P @ H.T / (H @ P @ H.T + R)).ravel(), rtol=1e-6)


def test_theta_observer_is_exact_on_noiseless_model_data_and_predicts_the_future():
    rng = np.random.default_rng(2)
    w1, w2 = PAPER_MODEL.theta_input_weights()
    u = 0.02 * rng.standard_normal(300)
    theta = PAPER_MODEL.simulate(w1 * u, w2 * u)["theta"].to_numpy()
    obs = ThetaObserver(PAPER_MODEL, measurement_std=0.02, process_std=0.01)
    h = PAPER_MODEL.delay - 1
    for k in range(250):
        assert obs.update(theta[k]) == pytest.approx(theta[k], abs=1e-12)
        assert obs.predict(h) == pytest.approx(theta[k + h], abs=1e-10)
        obs.push(u[k])


def test_theta_observer_attenuates_white_camera_noise_below_the_raw_predictor():
    obs = ThetaObserver(PAPER_MODEL, measurement_std=0.02, process_std=0.01)
    noise = 0.02 * np.random.default_rng(0).standard_normal(4000)
    out = []
    for y in noise:
        obs.update(y)
        out.append(obs.predict(7))
        obs.push(0.0)
    assert np.std(out[100:]) / 0.02 < 2.6 / 2        # the raw 7-step predictor gives 2.60


def test_theta_observer_refuses_bad_input():
    with pytest.raises(ValueError, match="measurement_std"):
        ThetaObserver(PAPER_MODEL, measurement_std=0.0)
    with pytest.raises(ValueError, match="process_std"):
        steady_state_gain(1.564, -0.564, -1.0, 0.02)
    with pytest.raises(ValueError, match="RobotModel"):
        ThetaObserver("eq5")


def _theta_filter_reference(y, u, horizon, a1, a2, g, d, gain):
    """The theta-line filter and prediction written out with floats, one case."""
    x0 = x1 = None
    sent = []
    filtered, predicted = [], []
    for k in range(len(y)):
        if x0 is None:
            x0 = x1 = float(y[k])
        else:
            acting = sent[-d] if len(sent) >= d else 0.0
            prior = a1 * x0 + a2 * x1 + g * acting
            x0, x1 = prior + gain[0] * (y[k] - prior), x0 + gain[1] * (y[k] - prior)
        t1, t2 = x0, x1
        for j in range(1, horizon + 1):
            lag = max(d - j, 1)
            u_j = sent[-lag] if len(sent) >= lag else 0.0
            t1, t2 = a1 * t1 + a2 * t2 + g * u_j, t1
        filtered.append(x0)
        predicted.append(t1)
        sent.append(float(u[k]))
    return np.array(filtered), np.array(predicted)


def test_batched_theta_observer_is_the_one_case_observer_per_case():
    rng = np.random.default_rng(4)
    horizons = np.array([0, 3, 7, 8, 10])              # past Dm: the last command held
    n = horizons.size
    y = np.cumsum(0.03 * rng.standard_normal((200, n)), axis=0)
    u = 0.1 * rng.standard_normal((200, n))
    batch = ThetaObserver(PAPER_MODEL, n, measurement_std=0.02, process_std=0.005)
    single = [ThetaObserver(PAPER_MODEL, measurement_std=0.02, process_std=0.005)
              for _ in range(n)]
    got_f, got_p = [], []
    for k in range(len(y)):
        got_f.append(batch.update(y[k]))
        got_p.append(batch.predict(horizons))
        batch.push(u[k])
        for i, obs in enumerate(single):
            assert obs.update(y[k, i])[0] == got_f[-1][i]
            assert obs.predict(horizons[i])[0] == got_p[-1][i]
            obs.push(u[k, i])
    assert batch.state[0].tolist() == [obs.state[0][0] for obs in single]
    o = single[0]
    for i, h in enumerate(horizons):
        ref_f, ref_p = _theta_filter_reference(y[:, i], u[:, i], int(h), o.a1, o.a2, o.gain,
                                               o.delay, o.kalman_gain)
        np.testing.assert_array_equal(np.array(got_f)[:, i], ref_f)
        np.testing.assert_array_equal(np.array(got_p)[:, i], ref_p)
    with pytest.raises(ValueError, match="n_cases"):
        ThetaObserver(PAPER_MODEL, 0)
    with pytest.raises(ValueError, match="whole number"):
        batch.predict(2.5)


def _one_call_per_sample(predictor, data, horizon):
    """predict_record as a loop of update() and predict() (the online use it replays)."""
    z = data[list(predictor.outputs)].to_numpy()
    u = data[["u1", "u2"]].to_numpy()
    out = np.full((len(data), len(predictor.outputs)), np.nan)
    predictor.reset(z[0])
    out[horizon] = predictor.predict(horizon)[0]
    for k in range(1, len(data) - horizon):
        predictor.update(z[k], u[k - 1])
        out[k + horizon] = predictor.predict(horizon)[0]
    return out


@pytest.mark.parametrize("horizon", [1, 7, 12])
@pytest.mark.parametrize("make", [lambda: RecursivePredictor(),
                                  lambda: ObserverPredictor(),
                                  lambda: RecursivePredictor(outputs=("theta",), delay=3)])
def test_predict_record_equals_update_and_predict_at_every_sample(make, horizon):
    # horizons past d - 1 hold the last command sent; all predictions from one batch of states
    rng = np.random.default_rng(3)
    data = _record(300)
    data[["x", "y", "theta"]] += rng.normal(0, [0.5, 0.5, 0.02], (len(data), 3))
    predictor = make()
    got = predict_record(predictor, data, horizon)[list(predictor.outputs)].to_numpy()
    np.testing.assert_array_equal(got, _one_call_per_sample(make(), data, horizon))


def test_observer_refuses_a_bare_number_for_the_noise_levels():
    with pytest.raises(ValueError, match="measurement_std must be a dict"):
        ObserverPredictor(measurement_std=0.5)
    with pytest.raises(ValueError, match="process_std must be a dict"):
        ObserverPredictor(process_std=0.5)
