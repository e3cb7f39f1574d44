"""The steady-state Kalman filter of the theta line and its predictor."""

import numpy as np
import pytest

from paperlib.model import PAPER_MODEL
from paperlib.observer import ThetaObserver, steady_state_gain


def test_gain_is_the_limit_of_the_covariance_recursion():
    a1, a2 = PAPER_MODEL.coefficients.loc[["a1", "a2"], "theta"]
    F = np.array([[a1, a2], [1.0, 0.0]])
    H = np.array([[1.0, 0.0]])
    Q = np.diag([0.01 ** 2, 1e-12 * 0.01 ** 2])
    R = 0.02 ** 2
    P = np.eye(2)
    for _ in range(5000):                     # prior covariance, filter form
        K = P @ H.T / (H @ P @ H.T + R)
        P = F @ (P - K @ H @ P) @ F.T + Q
    np.testing.assert_allclose(steady_state_gain(a1, a2, 0.02, 0.01),
                               (P @ H.T / (H @ P @ H.T + R)).ravel(), rtol=1e-6)


def test_exact_on_noiseless_model_data_and_predicts_the_future():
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


def test_attenuates_white_camera_noise_below_the_raw_predictor():
    obs = ThetaObserver(PAPER_MODEL, measurement_std=0.02, process_std=0.01)
    noise = 0.02 * np.random.default_rng(0).standard_normal(4000)
    out = []
    for y in noise:
        obs.update(y)
        out.append(obs.predict(7))
        obs.push(0.0)
    assert np.std(out[100:]) / 0.02 < 2.6 / 2        # the raw 7-step predictor gives 2.60


def test_bad_input():
    with pytest.raises(ValueError, match="measurement_std"):
        ThetaObserver(PAPER_MODEL, measurement_std=0.0)
    with pytest.raises(ValueError, match="process_std"):
        steady_state_gain(1.564, -0.564, 0.02, -1.0)
    with pytest.raises(ValueError, match="RobotModel"):
        ThetaObserver("eq5")
