"""The k-step recursion of section 5 (paperlib.prediction.kstep) and the layering of
paperlib.prediction below the orientation loop."""

import subprocess
import sys

import numpy as np
import pytest

from paperlib import PAPER_MODEL
from paperlib.prediction import (
    InputHistory,
    RecursivePredictor,
    ThetaObserver,
    channel_terms,
    default_horizon,
    line_recursion,
    predictor_coefficients,
    steady_state_gain,
)
from paperlib.robot import DEFAULT_PARAMS


def _hand_iterated(a1, a2, g, delay, horizon, theta_k, theta_km1, past):
    """The theta line iterated with plain floats; ``past[i - 1]`` is ``u_{k-i}``."""
    t_now, t_prev = theta_k, theta_km1
    for j in range(1, horizon + 1):
        age = delay - j                        # u_{k+j-D} is u_{k-age}
        u = past[age - 1] if age >= 1 else past[0]     # not sent yet: the last one, u_{k-1}
        t_now, t_prev = a1 * t_now + a2 * t_prev + g * u, t_now
    return t_now


@pytest.mark.parametrize("delay", [1, 2, 3, 8, 9])
def test_predictor_coefficients_at_the_full_delay_horizon_match_the_hand_iterated_recursion(
        delay):
    # horizon == delay: the last step needs u_k, not sent yet, and holds u_{k-1} instead
    rng = np.random.default_rng(delay)
    a1, a2, g, _ = channel_terms(PAPER_MODEL)
    alpha, beta, c = predictor_coefficients(a1, a2, g, delay, delay)
    assert c.shape == (1, delay)
    for _ in range(5):
        theta_k, theta_km1 = rng.normal(0.0, 1.0, 2)
        past = rng.normal(0.0, 0.2, delay)
        closed = alpha[0] * theta_k + beta[0] * theta_km1 + c[0] @ past
        reference = _hand_iterated(a1, a2, g, delay, delay, theta_k, theta_km1, past)
        assert closed == pytest.approx(reference, rel=1e-12, abs=1e-12)


def test_predictor_coefficients_per_case_match_the_hand_iterated_recursion():
    rng = np.random.default_rng(7)
    a1 = np.array([1.564, 1.3, 1.8, 1.564])
    a2 = 1.0 - a1
    g = np.array([2.0, 1.5, 0.7, 2.0])
    delay = np.array([8, 3, 5, 1])
    horizon = np.array([5, 3, 0, 1])
    alpha, beta, c = predictor_coefficients(a1, a2, g, delay, horizon)
    for i in range(a1.size):
        theta_k, theta_km1 = rng.normal(0.0, 1.0, 2)
        past = rng.normal(0.0, 0.2, c.shape[1])
        closed = alpha[i] * theta_k + beta[i] * theta_km1 + c[i] @ past
        reference = _hand_iterated(a1[i], a2[i], g[i], delay[i], horizon[i], theta_k,
                                   theta_km1, past)
        assert closed == pytest.approx(reference, rel=1e-12, abs=1e-12)
    with pytest.raises(ValueError, match="0..delay"):
        predictor_coefficients(a1, a2, g, delay, delay + 1)


def test_line_recursion_per_column_horizons_pick_each_column_at_its_step():
    a1, a2 = np.array([[1.5], [1.2]]), np.array([[-0.5], [-0.3]])
    now, prev = np.array([[1.0, 2.0, 3.0], [0.5, 0.0, -1.0]]), np.zeros((2, 3))

    def forcing(j, state):
        return 0.1 * j + 0.0 * state

    got = line_recursion(a1, a2, now, prev, forcing, [0, 2, 3])
    for col, h in enumerate((0, 2, 3)):
        c_now, c_prev = now[:, col], prev[:, col]
        for j in range(1, h + 1):
            c_now, c_prev = a1[:, 0] * c_now + a2[:, 0] * c_prev + 0.1 * j, c_now
        np.testing.assert_array_equal(got[:, col], c_now)
    np.testing.assert_array_equal(line_recursion(a1, a2, now, prev, forcing, 0), now)


def test_default_horizon_is_dm_minus_one_everywhere_and_zero_for_one_sample():
    assert default_horizon(PAPER_MODEL.delay) == PAPER_MODEL.delay - 1
    assert isinstance(default_horizon(9), int) and default_horizon(1) == 0
    np.testing.assert_array_equal(default_horizon(np.array([1, 8, 9])), [0, 7, 8])
    # the online predictor keeps at least one step; the loop's rule allows 0
    assert RecursivePredictor(PAPER_MODEL.with_changes(delay=1)).horizon.tolist() == [1]
    assert RecursivePredictor(PAPER_MODEL).horizon.tolist() == [PAPER_MODEL.delay - 1]


def test_batch_filter_is_update_at_every_sample():
    rng = np.random.default_rng(5)
    z = np.cumsum(rng.normal(0.0, [0.5, 0.5, 0.02], (60, 3)), axis=0)
    u = rng.normal(6.0, 2.0, (60, 2))
    batch, loop = RecursivePredictor(), RecursivePredictor()
    now, prev = batch.batch_filter(z, u)
    for k in range(len(z)):
        np.testing.assert_array_equal(loop.update(z[k], u[k]), now[k])
    np.testing.assert_array_equal(loop.state[1], prev[-1])
    with pytest.raises(ValueError, match="one entry per sample"):
        batch.batch_filter(z, u[:-1])


def test_theta_observer_defaults_to_the_robots_camera_noise():
    a1, a2, _, _ = channel_terms(PAPER_MODEL)
    default = ThetaObserver(PAPER_MODEL)
    expected = steady_state_gain(a1, a2, 0.002, DEFAULT_PARAMS.heading_noise_rad)
    np.testing.assert_array_equal(default.kalman_gain, expected)


def test_input_history_lags_and_window():
    h = InputHistory(3, 2)
    for v in (1.0, 2.0, 3.0, 4.0):
        h.push([v, -v])
    np.testing.assert_array_equal(h.lag(1), [4.0, -4.0])
    np.testing.assert_array_equal(h.lag(np.array([3, 1])), [2.0, -4.0])
    np.testing.assert_array_equal(h.window(3), [[2.0, -2.0], [3.0, -3.0], [4.0, -4.0]])


def test_prediction_stands_below_the_orientation_loop():
    code = ("import sys, paperlib.prediction; "
            "print([m for m in sys.modules if m.startswith('paperlib.orientation')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
