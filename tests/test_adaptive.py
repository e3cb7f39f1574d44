"""The adaptive predictor and its parts: the theta line in ``u`` (paperlib.identify.channel),
the online gain estimate (paperlib.orientation.AdaptiveGain), the controller's new setters,
the "adaptive" scheme of fleet_closed_loop, set-point staircases and the online studies."""

import numpy as np
import pandas as pd
import pytest

from paperlib import PAPER_MODEL, studies
from paperlib.datasets import prbs_identification
from paperlib.identify import applied_signal, channel_row, fit_channel, fit_rls
from paperlib.orientation import AdaptiveGain
from paperlib.orientation.controller import LoopController
from paperlib.orientation.fleet_runner import fleet_closed_loop
from paperlib.prediction import channel_terms
from paperlib.robot import DEFAULT_PARAMS
from paperlib.signals import staircase

DT = DEFAULT_PARAMS.control_period
WEIGHTS = PAPER_MODEL.theta_input_weights()
A1, A2, G0, DELAY = channel_terms(PAPER_MODEL, WEIGHTS)
POLE = -A2
INPUTS = (float(PAPER_MODEL.coefficients["theta"]["b1"]),
          float(PAPER_MODEL.coefficients["theta"]["b2"]))
SLOW_SERVO = 0.6 * DEFAULT_PARAMS.servo_speed_per_unit


def channel_recursion(u, pole, gain, delay, noise=None):
    """``dtheta_k = p dtheta_{k-1} + g u_{k-d}`` from rest (``u`` zero before sample 0)."""
    n = len(u)
    velocity = np.zeros(n)
    for k in range(n):
        previous = velocity[k - 1] if k >= 1 else 0.0
        drive = u[k - delay] if k >= delay else 0.0
        velocity[k] = pole * previous + gain * drive
    theta = np.cumsum(velocity)
    return theta if noise is None else theta + noise


def run_adaptive(estimator, theta, u):
    """Feed an AdaptiveGain sample by sample; the estimate and variance after each update."""
    gains, variances = [], []
    for k in range(theta.shape[0]):
        gains.append(estimator.update(theta[k]))
        variances.append(estimator.variance)
        estimator.push(u[k])
    return np.array(gains), np.array(variances)


# ------------------------------------------------------------------- fit_channel


@pytest.mark.parametrize(("pole", "gain", "delay"), [(0.6, 1.7, 3), (0.564, 2.4, 8),
                                                      (-0.2, -0.9, 1)])
def test_fit_channel_recovers_pole_and_gain_of_noise_free_data(pole, gain, delay):
    u = np.random.default_rng(7).uniform(-0.3, 0.3, 300)
    theta = channel_recursion(u, pole, gain, delay)
    fit = fit_channel(theta, u, delay=delay)
    assert abs(fit["pole"] - pole) < 1e-10 and abs(fit["gain"] - gain) < 1e-10, fit
    assert fit["rows"] == 300 - max(delay, 2)
    assert fit["pole_se"] < 1e-8 and fit["gain_se"] < 1e-8
    held = fit_channel(theta, u, delay=delay, pole=pole)
    assert held["pole"] == pole and abs(held["gain"] - gain) < 1e-10, held
    assert np.isnan(held["pole_se"]) and held["rows"] == fit["rows"]


def test_fit_channel_with_a_wrong_held_pole_gives_a_wrong_gain():
    u = np.random.default_rng(3).uniform(-0.3, 0.3, 300)
    theta = channel_recursion(u, 0.564, 2.0, 8)
    assert abs(fit_channel(theta, u, delay=8, pole=0.3)["gain"] - 2.0) > 1e-3


def test_fit_channel_is_least_squares_on_noisy_data():
    rng = np.random.default_rng(11)
    u = rng.uniform(-0.3, 0.3, 400)
    theta = channel_recursion(u, 0.5, 1.5, 4, noise=0.002 * rng.standard_normal(400))
    fit = fit_channel(theta, u, delay=4)
    k = np.arange(4, 400)
    phi = np.column_stack([theta[k - 1] - theta[k - 2], u[k - 4]])
    coef = np.linalg.lstsq(phi, theta[k] - theta[k - 1], rcond=None)[0]
    np.testing.assert_allclose([fit["pole"], fit["gain"]], coef, rtol=0, atol=1e-12)
    assert fit["gain_se"] > 0 and abs(fit["pole"] - 0.5) > 1e-6   # the noise moved it


def test_channel_row_elementwise():
    phi, target = channel_row([3.0, 5.0], [2.0, 4.0], [0.5, 1.0], [0.1, 0.2])
    np.testing.assert_array_equal(phi, [[1.5, 0.1], [3.0, 0.2]])
    np.testing.assert_array_equal(target, [1.0, 1.0])
    phi, target = channel_row(3.0, 2.0, 0.5, 0.1, pole=0.4)
    np.testing.assert_array_equal(phi, [0.1])
    assert target == pytest.approx(1.0 - 0.4 * 1.5, abs=1e-15)


@pytest.mark.parametrize(("theta", "u", "kwargs", "word"), [
    (np.zeros(50), np.ones(49), {}, "length"),
    (np.zeros((50, 1)), np.ones((50, 1)), {}, "1-D"),
    (np.r_[np.zeros(49), np.nan], np.ones(50), {}, "finite"),
    (np.zeros(50), np.r_[np.ones(49), np.inf], {}, "finite"),
    (np.zeros(50), np.ones(50), {"delay": 0}, "delay"),
    (np.zeros(50), np.ones(50), {"delay": -2}, "delay"),
    (np.zeros(50), np.ones(50), {"delay": 2.5}, "delay"),
    (np.zeros(50), np.ones(50), {"delay": True}, "delay"),
    (np.zeros(10), np.ones(10), {"delay": 8}, "samples"),
    (np.zeros(10), np.ones(10), {"delay": 9, "pole": 0.5}, "samples"),
    (np.arange(50.0), np.zeros(50), {}, "rank"),
    (np.arange(50.0), np.zeros(50), {"pole": 0.5}, "rank"),
])
def test_fit_channel_refuses_bad_records(theta, u, kwargs, word):
    with pytest.raises(ValueError, match=word):
        fit_channel(theta, u, **kwargs)


def test_fit_channel_shortest_record_it_accepts():
    u = np.random.default_rng(0).uniform(-0.3, 0.3, 11)
    theta = channel_recursion(u, 0.5, 1.5, 8)
    with pytest.raises(ValueError, match="samples"):
        fit_channel(theta[:10], u[:10], delay=8)          # 2 rows for 2 parameters
    assert fit_channel(theta, u, delay=8)["rows"] == 3


# ---------------------------------------------------------------- applied_signal


def test_applied_signal_is_whole_commands_mapped_back():
    (w1, w2), (b1, b2) = WEIGHTS, INPUTS
    u = np.random.default_rng(5).uniform(-0.6, 0.6, 500)       # beyond the range too
    q1 = np.clip(np.rint(w1 * u), -64, 63)
    q2 = np.clip(np.rint(w2 * u), -64, 63)
    expected = (b1 * q1 + b2 * q2) / (b1 * w1 + b2 * w2)
    np.testing.assert_allclose(applied_signal(u, WEIGHTS, INPUTS), expected, rtol=0,
                               atol=1e-15)
    # the command range clips: u = 10 sends (-64, 63)
    assert applied_signal(10.0, WEIGHTS, INPUTS) == pytest.approx(
        (b1 * -64 + b2 * 63) / (b1 * w1 + b2 * w2), abs=1e-15)
    assert applied_signal(-10.0, WEIGHTS, INPUTS) == pytest.approx(
        (b1 * 63 + b2 * -64) / (b1 * w1 + b2 * w2), abs=1e-15)
    # a wider range does not clip
    wide = applied_signal(u, WEIGHTS, INPUTS, command_limits=(-1e6, 1e6))
    assert np.abs(wide - u).max() < 0.01 and np.abs(wide).max() > 0.5


def test_applied_signal_rounds_half_to_even_and_keeps_shape():
    got = applied_signal(np.array([[2.5, 3.5], [-2.5, 0.4]]), (1.0, 1.0), (0.5, 0.5))
    np.testing.assert_array_equal(got, [[2.0, 4.0], [-2.0, 0.0]])
    assert got.shape == (2, 2)


def test_applied_signal_is_zero_for_tiny_u():
    tiny = np.linspace(-0.003, 0.003, 61)        # |w u| < 0.5 for both wheels
    np.testing.assert_array_equal(applied_signal(tiny, WEIGHTS, INPUTS), 0.0)
    assert applied_signal(0.004, WEIGHTS, INPUTS) != 0.0


# ----------------------------------------------------------------- AdaptiveGain


def test_adaptive_gain_starts_at_the_model():
    est = AdaptiveGain(PAPER_MODEL, 3)
    assert est.pole == POLE and est.initial_gain == G0 and est.delay == DELAY
    np.testing.assert_array_equal(est.gain, [G0] * 3)
    np.testing.assert_array_equal(est.variance, [est.initial_variance] * 3)
    assert est.trace_limit is None


@pytest.mark.parametrize("noise_std", [0.0, 0.002])
def test_adaptive_gain_at_forgetting_one_is_fit_channel_with_the_pole_held(noise_std):
    rng = np.random.default_rng(21)
    n, true_gains = 400, (2.6, 1.3)
    u = rng.uniform(-0.35, 0.35, (n, 2))
    applied = applied_signal(u, WEIGHTS, INPUTS)
    theta = np.column_stack([
        channel_recursion(applied[:, i], POLE, g, DELAY, noise=noise_std * rng.standard_normal(n))
        for i, g in enumerate(true_gains)])
    est = AdaptiveGain(PAPER_MODEL, 2, forgetting=1.0, initial_variance=1e10)
    gains, _ = run_adaptive(est, theta, u)
    for i, g in enumerate(true_gains):
        fit = fit_channel(theta[:, i], applied[:, i], delay=DELAY, pole=POLE)
        assert abs(gains[-1, i] - fit["gain"]) < 1e-8, (gains[-1, i], fit["gain"])
        if noise_std == 0:
            assert abs(gains[-1, i] - g) < 1e-8
        else:
            assert abs(fit["gain"] - g) > 1e-6          # a real least-squares estimate
    # nothing to learn before u_0 reaches theta_d: the estimate stays at g0
    np.testing.assert_array_equal(gains[:DELAY], G0)
    assert (gains[DELAY] != G0).all()


def test_adaptive_gain_on_the_raw_signal_would_differ():
    """The estimator regresses on the applied (whole-command) signal, not on the raw u."""
    rng = np.random.default_rng(4)
    u = rng.uniform(-0.35, 0.35, 300)
    applied = applied_signal(u, WEIGHTS, INPUTS)
    theta = channel_recursion(applied, POLE, 2.2, DELAY)
    est = AdaptiveGain(PAPER_MODEL, 1, forgetting=1.0, initial_variance=1e10)
    gains, _ = run_adaptive(est, theta[:, None], u[:, None])
    raw = fit_channel(theta, u, delay=DELAY, pole=POLE)["gain"]
    assert abs(gains[-1, 0] - 2.2) < 1e-8 and abs(raw - 2.2) > 1e-5


def test_reset_returns_to_the_prior():
    rng = np.random.default_rng(2)
    u = rng.uniform(-0.3, 0.3, (60, 1))
    theta = channel_recursion(applied_signal(u[:, 0], WEIGHTS, INPUTS), POLE, 2.5, DELAY)
    est = AdaptiveGain(PAPER_MODEL, 1, forgetting=0.99)
    first, _ = run_adaptive(est, theta[:, None], u)
    assert first[-1, 0] != G0
    est.reset()
    assert est.k == 0 and est.gain[0] == G0 and est.variance[0] == est.initial_variance
    again, _ = run_adaptive(est, theta[:, None], u)
    np.testing.assert_array_equal(again, first)


def test_variance_winds_up_without_excitation():
    lam, p0, n = 0.95, 2.0, 40
    est = AdaptiveGain(PAPER_MODEL, 2, forgetting=lam, initial_variance=p0)
    gains, variances = run_adaptive(est, np.zeros((n, 2)), np.zeros((n, 2)))
    expected = p0 * lam ** -np.arange(n)                 # the first sample is no update
    np.testing.assert_allclose(variances, np.column_stack([expected, expected]), rtol=1e-12)
    np.testing.assert_array_equal(gains, G0)
    assert variances[-1, 0] > 7 * p0


@pytest.mark.parametrize("limit", [None, 3.0])
def test_constant_trace_holds_the_variance(limit):
    lam, p0, n = 0.95, 2.0, 40
    est = AdaptiveGain(PAPER_MODEL, 1, forgetting=lam, initial_variance=p0,
                       windup="constant_trace", trace_limit=limit)
    bound = p0 if limit is None else limit
    assert est.trace_limit == bound
    _, variances = run_adaptive(est, np.zeros((n, 1)), np.zeros((n, 1)))
    assert (variances <= bound * (1 + 1e-12)).all()
    assert variances[-1, 0] == pytest.approx(bound, rel=1e-12)   # reached and held
    if limit is not None:                                # grows like lam^-k until the bound
        k = np.arange(n)
        free = p0 * lam ** -k < limit
        np.testing.assert_allclose(variances[free, 0], p0 * lam ** -k[free], rtol=1e-12)


@pytest.mark.parametrize(("kwargs", "word"), [
    ({"forgetting": 0.0}, "forgetting"),
    ({"forgetting": 1.5}, "forgetting"),
    ({"forgetting": -0.5}, "forgetting"),
    ({"initial_variance": 0.0}, "initial_variance"),
    ({"initial_variance": -1.0}, "initial_variance"),
    ({"initial_variance": np.inf}, "initial_variance"),
    ({"windup": "clamp"}, "windup"),
    ({"trace_limit": 5.0}, "trace_limit"),
    ({"windup": "constant_trace", "trace_limit": -1.0}, "trace_limit"),
])
def test_adaptive_gain_refuses_bad_settings(kwargs, word):
    with pytest.raises(ValueError, match=word):
        AdaptiveGain(PAPER_MODEL, 2, **kwargs)


@pytest.mark.parametrize("n_cases", [0, 1.5, True])
def test_adaptive_gain_refuses_bad_case_counts(n_cases):
    with pytest.raises(ValueError, match="n_cases"):
        AdaptiveGain(PAPER_MODEL, n_cases)


def test_adaptive_gain_needs_a_model():
    with pytest.raises(ValueError, match="RobotModel"):
        AdaptiveGain(PAPER_MODEL.coefficients, 1)


# -------------------------------------------------------------- LoopController setters

SCHEMES3 = ["predictor", "none", "predictor"]
HORIZONS3 = [7, 0, 4]


def _controller(kp=(0.02, 0.03, 0.025), ki=(3e-5, 2e-5, 1e-5), a1=A1, a2=A2, gain=G0):
    return LoopController(list(kp), list(ki), SCHEMES3, HORIZONS3, a1=a1, a2=a2, gain=gain,
                          delay=DELAY, u_min=-0.39, u_max=0.4, n_cases=3)


def _drive(controller, n=40, seed=0):
    """Run a controller on a noisy fake measurement; its (u, fed) per sample."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        theta = 0.01 * k + 0.003 * rng.standard_normal(3)
        out.append(np.stack(controller.update(0.5, theta)))
    return np.array(out)


def test_set_predictor_model_to_the_same_model_changes_nothing():
    ctrl = _controller()
    alpha, beta, c = (np.array(v) for v in (ctrl.predictor_alpha, ctrl.predictor_beta,
                                            ctrl.predictor_c))
    ctrl.set_predictor_model([0, 2], A1, A2, G0)
    np.testing.assert_array_equal(ctrl.predictor_alpha, alpha)
    np.testing.assert_array_equal(ctrl.predictor_beta, beta)
    np.testing.assert_array_equal(ctrl.predictor_c, c)
    # and mid-run it keeps the inputs and the PI state
    a, b = _controller(), _controller()
    first = _drive(a, 15), _drive(b, 15)
    np.testing.assert_array_equal(*first)
    a.set_predictor_model([0, 2], A1, A2, G0)
    np.testing.assert_array_equal(_drive(a, 25, seed=1), _drive(b, 25, seed=1))


@pytest.mark.parametrize("cases", [[2], [0], [0, 2]])
def test_set_predictor_model_equals_a_fresh_controller(cases):
    a1_new, a2_new, g_new = 1.5, -0.5, 2.7
    ctrl = _controller()
    ctrl.set_predictor_model(cases, a1_new, a2_new, g_new)
    sel = np.isin(np.arange(3), cases)
    fresh = _controller(a1=np.where(sel, a1_new, A1), a2=np.where(sel, a2_new, A2),
                        gain=np.where(sel, g_new, G0))
    for name in ("predictor_alpha", "predictor_beta", "predictor_c"):
        np.testing.assert_allclose(getattr(ctrl, name), getattr(fresh, name), rtol=0,
                                   atol=1e-14, err_msg=name)
    np.testing.assert_array_equal(ctrl.gain, fresh.gain)
    np.testing.assert_array_equal(ctrl.a1, fresh.a1)
    np.testing.assert_allclose(_drive(ctrl), _drive(fresh), rtol=0, atol=1e-14)
    assert not np.allclose(_controller().predictor_c, fresh.predictor_c)


def test_set_predictor_model_per_case_values():
    ctrl = _controller()
    ctrl.set_predictor_model([2, 0], [1.5, 1.6], [-0.5, -0.6], [2.5, 1.5])
    fresh = _controller(a1=[1.6, A1, 1.5], a2=[-0.6, A2, -0.5], gain=[1.5, G0, 2.5])
    np.testing.assert_allclose(ctrl.predictor_c, fresh.predictor_c, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ctrl.predictor_alpha, fresh.predictor_alpha, rtol=0, atol=1e-14)


def test_set_predictor_model_with_delays_per_case():
    """A case with a shorter delay has a shorter input window inside the shared one."""
    def make(gain):
        return LoopController([0.02] * 3, [3e-5] * 3, SCHEMES3, [7, 0, 2], a1=A1, a2=A2,
                              gain=gain, delay=[DELAY, DELAY, 3], n_cases=3)

    ctrl = make(G0)
    ctrl.set_predictor_model([2], A1, A2, 2.7)
    fresh = make([G0, G0, 2.7])
    np.testing.assert_allclose(ctrl.predictor_c, fresh.predictor_c, rtol=0, atol=1e-14)
    assert ctrl.predictor_c[2, 0] == pytest.approx(2.7) and (ctrl.predictor_c[2, 2:] == 0).all()
    np.testing.assert_allclose(_drive(ctrl), _drive(fresh), rtol=0, atol=1e-14)


def test_set_predictor_model_refuses_other_cases_and_bad_values():
    ctrl = _controller()
    with pytest.raises(ValueError, match="predictor"):
        ctrl.set_predictor_model([1], A1, A2, G0)
    with pytest.raises(ValueError, match="predictor"):
        ctrl.set_predictor_model([0, 1], A1, A2, G0)
    with pytest.raises(ValueError, match="finite"):
        ctrl.set_predictor_model([0], A1, A2, np.nan)
    no_predictor = LoopController(0.02, 3e-5, "none", a1=A1, a2=A2, gain=G0, delay=DELAY)
    with pytest.raises(ValueError, match="predictor"):
        no_predictor.set_predictor_model([0], A1, A2, G0)


def test_set_gains_equals_a_fresh_controller_and_refuses_non_finite():
    ctrl = _controller()
    ctrl.set_gains([1, 2], [0.05, 0.04], 1e-4)
    fresh = _controller(kp=(0.02, 0.05, 0.04), ki=(3e-5, 1e-4, 1e-4))
    np.testing.assert_array_equal(ctrl.kp, fresh.kp)
    np.testing.assert_array_equal(ctrl.ki, fresh.ki)
    np.testing.assert_array_equal(_drive(ctrl), _drive(fresh))
    for kp, ki in ((np.nan, 1e-4), (0.02, np.inf), (-np.inf, 0.0)):
        with pytest.raises(ValueError, match="finite"):
            ctrl.set_gains([0], kp, ki)
    np.testing.assert_array_equal(ctrl.kp, fresh.kp)     # a refused call changes nothing


# ------------------------------------------------------ fleet_closed_loop, "adaptive"

DURATION = 4.0
N_SAMPLES = int(round(DURATION / DT))


@pytest.fixture(scope="module")
def frozen():
    """Adaptive trials whose estimate cannot move, next to predictor and camera trials."""
    return fleet_closed_loop([0.02, 0.02, 0.03, 0.03, 0.02], [3e-5, 3e-5, 2e-5, 2e-5, 3e-5],
                             ["predictor", "adaptive", "predictor", "adaptive", "none"],
                             seeds=[1, 1, 4, 4, 2], duration=DURATION, forgetting=1.0,
                             initial_variance=1e-12, retune=False)


def test_frozen_adaptive_trial_is_the_predictor_trial(frozen):
    for pred, ad in ((0, 1), (2, 3)):
        for name in ("theta", "theta_true", "u", "theta_fed", "x", "y"):
            np.testing.assert_allclose(getattr(frozen, name)[:, ad],
                                       getattr(frozen, name)[:, pred], rtol=0, atol=1e-9,
                                       err_msg=name)
    np.testing.assert_allclose(frozen.gain_estimate[:, [1, 3]], G0, rtol=0, atol=1e-9)
    # the two pairs are different trials (a different seed and gains)
    assert np.abs(frozen.theta[:, 1] - frozen.theta[:, 3]).max() > 1e-3


def test_gain_estimate_is_nan_for_other_schemes(frozen):
    assert frozen.gain_estimate.shape == frozen.gain_variance.shape == (N_SAMPLES, 5)
    for record in (frozen.gain_estimate, frozen.gain_variance):
        assert np.isnan(record[:, [0, 2, 4]]).all()
        assert np.isfinite(record[:, [1, 3]]).all()
    assert list(frozen.cases["scheme"]) == ["predictor", "adaptive", "predictor", "adaptive",
                                            "none"]
    assert "gain_estimate" in frozen.frame(1) and "gain_estimate" not in frozen.frame(0)
    np.testing.assert_array_equal(frozen.frame(3)["gain_estimate"], frozen.gain_estimate[:, 3])
    assert frozen.frame(1).attrs["scheme"] == "adaptive"


def test_no_adaptive_trial_records_no_gain():
    runs = fleet_closed_loop(0.02, 3e-5, "predictor", duration=1.0)
    assert runs.gain_estimate is None and runs.gain_variance is None
    assert "gain_estimate" not in runs.frame(0)


def test_adaptive_estimate_moves_with_the_default_settings():
    runs = fleet_closed_loop([0.02, 0.02], [3e-5, 3e-5], ["adaptive", "adaptive"],
                             seeds=[1, 1], duration=DURATION, forgetting=0.98)
    g = runs.gain_estimate[:, 0]
    assert g[0] == G0 and np.abs(g - G0).max() > 1e-3
    np.testing.assert_array_equal(runs.gain_estimate[:, 0], runs.gain_estimate[:, 1])
    assert (np.diff(runs.gain_variance[:DELAY, 0]) > 0).all()  # no excitation yet: winds up


def test_retune_scales_the_pi_by_g0_over_the_estimate():
    """Replay the velocity PI on the record: ``du_k = s_k (Kp de_k + Ki e_k)``,
    ``s_k = g0 / g_k`` with ``retune`` and 1 without it (per trial)."""
    kp, ki = 0.02, 3e-5
    runs = fleet_closed_loop(kp, ki, "adaptive", seeds=[5, 5], duration=DURATION,
                             forgetting=0.98, retune=[True, False],
                             changes=[(1.0, {"servo_speed_per_unit": SLOW_SERVO})])
    g = runs.gain_estimate
    assert np.abs(g[-1] - G0).min() > 0.05              # the estimates moved
    e = runs.setpoint - runs.theta_fed
    de = np.diff(e, axis=0, prepend=0.0)
    du = np.diff(runs.u, axis=0, prepend=0.0)
    inside = np.abs(runs.u) < 0.39                      # the PI did not saturate
    for i, scale in enumerate((G0 / g[:, 0], np.ones(len(g)))):
        expected = scale * (kp * de[:, i] + ki * e[:, i])
        np.testing.assert_allclose(du[inside[:, i], i], expected[inside[:, i]], rtol=0,
                                   atol=1e-12, err_msg=f"trial {i}")
        assert inside[:, i].mean() > 0.5
    assert not np.array_equal(runs.u[:, 0], runs.u[:, 1])
    with pytest.raises(ValueError, match="retune"):
        fleet_closed_loop(kp, ki, "adaptive", duration=1.0, retune=[True, False, True],
                          seeds=[1, 2])


def test_adaptive_estimate_is_fit_channel_on_what_the_robot_received():
    """At forgetting 1 the loop's estimate is the held-pole fit of the record's applied input."""
    runs = fleet_closed_loop(0.5, 1e-3, "adaptive", seeds=0, setpoint=1.0, duration=3.0,
                             forgetting=1.0, initial_variance=1e4, retune=False)
    received = applied_signal(runs.u[:, 0], WEIGHTS, INPUTS)
    fit = fit_channel(runs.theta[:, 0], received, delay=DELAY, pole=POLE)
    assert abs(runs.gain_estimate[-1, 0] - fit["gain"]) < 1e-3, (runs.gain_estimate[-1], fit)


def test_unsaturated_pi_estimator_still_sees_the_robots_command_range():
    runs = fleet_closed_loop(0.5, 1e-3, "adaptive", seeds=0, setpoint=1.0, duration=3.0,
                             forgetting=1.0, initial_variance=1e4, retune=False,
                             command_limits=None)
    assert np.abs(runs.u).max() > 1.0                   # far beyond what the robot sends
    received = applied_signal(runs.u[:, 0], WEIGHTS, INPUTS)   # the robot clips to -64..63
    fit = fit_channel(runs.theta[:, 0], received, delay=DELAY, pole=POLE)
    assert abs(runs.gain_estimate[-1, 0] - fit["gain"]) < 1e-3, (runs.gain_estimate[-1], fit)


def test_setpoint_profile_length_is_checked():
    for bad in (np.zeros(N_SAMPLES - 1), np.zeros(N_SAMPLES + 1), np.zeros((N_SAMPLES, 1))):
        with pytest.raises(ValueError, match="setpoint"):
            fleet_closed_loop(0.02, 3e-5, "adaptive", duration=DURATION, setpoint=bad)
    with pytest.raises(ValueError, match="finite"):
        fleet_closed_loop(0.02, 3e-5, "none", duration=DURATION,
                          setpoint=np.r_[np.zeros(N_SAMPLES - 1), np.nan])


def test_scalar_setpoint_is_the_constant_profile():
    args = ([0.02, 0.02], [3e-5, 3e-5], ["adaptive", "predictor"])
    kwargs = {"seeds": [3, 3], "duration": 2.0}
    n = int(round(2.0 / DT))
    scalar = fleet_closed_loop(*args, setpoint=0.7, **kwargs)
    profile = fleet_closed_loop(*args, setpoint=np.full(n, 0.7), **kwargs)
    assert scalar.setpoint == 0.7 and profile.setpoint.shape == (n,)
    for name in ("theta", "theta_true", "u", "theta_fed", "gain_estimate"):
        np.testing.assert_array_equal(getattr(scalar, name), getattr(profile, name),
                                      err_msg=name)
    pd.testing.assert_frame_equal(scalar.frame(0), profile.frame(0))


STAIR_TIMES = (0.5, 3.0)
STAIR_LEVELS = (0.5, -0.2)
STAIR_DURATION = 6.0
CHANGE_TIME = 2.0


@pytest.fixture(scope="module")
def stairs():
    """A staircase for three schemes, on today's robot and on one whose servos slow down."""
    n = int(round(STAIR_DURATION / DT))
    reference = staircase(STAIR_TIMES, STAIR_LEVELS, n, DT)
    kwargs = {"seeds": [1, 2, 3], "duration": STAIR_DURATION, "setpoint": reference,
              "forgetting": 0.98}
    args = ([0.02] * 3, [3e-5] * 3, ["predictor", "adaptive", "none"])
    same = fleet_closed_loop(*args, **kwargs)
    slow = fleet_closed_loop(*args, changes=[(CHANGE_TIME, {"servo_speed_per_unit": SLOW_SERVO})],
                             **kwargs)
    return same, slow


def test_changes_act_after_the_change_time_not_before(stairs):
    same, slow = stairs
    k = int(np.ceil(CHANGE_TIME / DT))               # the first sample at or after the change
    for name in ("theta", "theta_true", "u", "x", "y"):
        np.testing.assert_array_equal(getattr(slow, name)[:k + 1], getattr(same, name)[:k + 1],
                                      err_msg=name)
    np.testing.assert_array_equal(slow.gain_estimate[:k + 1], same.gain_estimate[:k + 1])
    for i in range(3):
        assert np.abs(slow.theta_true[k + 1:, i] - same.theta_true[k + 1:, i]).max() > 1e-3
    # a slower servo is a smaller channel gain: the adaptive estimate follows it down
    assert slow.gain_estimate[-1, 1] < same.gain_estimate[-1, 1] - 0.2
    assert slow.gain_estimate[-1, 1] < G0


# ------------------------------------------------------------------- staircase


def test_staircase_values_around_the_steps():
    r = staircase([0.3, 0.7], [1.0, -2.0], 10, 0.1, start=0.5)
    np.testing.assert_array_equal(r, [0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0, -2.0, -2.0, -2.0])
    # between samples: the first sample after the time takes the level
    np.testing.assert_array_equal(staircase([0.25], [1.0], 5, 0.1), [0, 0, 0, 1, 1])
    # a step at a sample time whose k dt rounds just below it still starts at that sample
    t = np.arange(20) * 0.027
    assert t[15] < 0.405
    r = staircase([0.405], [1.0], 20, 0.027)
    assert r[14] == 0.0 and r[15] == 1.0 and (r[15:] == 1.0).all()
    # a step at 0 acts from sample 0; a step beyond the end never
    np.testing.assert_array_equal(staircase([0.0, 5.0], [2.0, 3.0], 4, 0.1, start=9.0), 2.0)
    np.testing.assert_array_equal(staircase([], [], 3, 0.1, start=4.0), 4.0)


def test_staircase_docstring_example():
    r = staircase(range(5, 40, 5), [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0], 1481, 0.027)
    t = np.arange(1481) * 0.027
    assert r.shape == (1481,)
    assert (r[t < 5] == 0).all() and (r[(t >= 5) & (t < 10)] == 1).all()
    assert (r[(t >= 10) & (t < 15)] == 0).all() and (r[t >= 35] == 1).all()


@pytest.mark.parametrize(("args", "word"), [
    (([1.0, 2.0], [1.0], 10, 0.1), "length"),
    (([[1.0]], [[1.0]], 10, 0.1), "1-D"),
    (([2.0, 1.0], [1.0, 0.0], 10, 0.1), "increase"),
    (([1.0, 1.0], [1.0, 0.0], 10, 0.1), "increase"),
    (([1.0, np.nan], [1.0, 0.0], 10, 0.1), "finite"),
    (([1.0], [1.0], 0, 0.1), "n"),
    (([1.0], [1.0], 2.5, 0.1), "n"),
    (([1.0], [1.0], 10, 0.0), "dt"),
    (([1.0], [1.0], 10, -0.1), "dt"),
])
def test_staircase_refuses_bad_arguments(args, word):
    with pytest.raises(ValueError, match=word):
        staircase(*args)


# -------------------------------------------------------------- studies.online


def test_step_metrics_one_row_per_trial_and_step(stairs):
    same, _ = stairs
    table = studies.step_metrics(same, STAIR_TIMES, ["pred", "adapt", "camera"])
    assert len(table) == 3 * len(STAIR_TIMES)
    assert list(table["label"]) == ["pred", "adapt", "camera"] * 2
    assert list(table["trial"]) == [0, 1, 2] * 2
    assert list(table["seed"]) == [1, 2, 3] * 2
    assert list(table["step_time"]) == [0.5] * 3 + [3.0] * 3
    np.testing.assert_allclose(table["step"], [0.5] * 3 + [-0.7] * 3, rtol=0, atol=1e-12)
    assert (table["overshoot"] >= 0).all()
    assert np.isfinite(table["iae"]).all() and (table["iae"] > 0).all()
    for column in ("rise_time", "settling_time", "overshoot", "iae", "final_error"):
        assert column in table
    # the uncompensated PI overshoots more than the predictor on the first step
    first = table[table["step_time"] == 0.5].set_index("label")
    assert first.loc["camera", "overshoot"] > first.loc["pred", "overshoot"] + 5


def test_step_metrics_measures_each_step_as_a_unit_step(stairs):
    same, _ = stairs
    table = studies.step_metrics(same, STAIR_TIMES, ["a", "b", "c"])
    t = same.t
    k0 = int(np.argmax(t >= 3.0 - 1e-9))
    y = (same.theta_true[k0:, 0] - 0.5) / (-0.2 - 0.5)
    row = table[(table["trial"] == 0) & (table["step_time"] == 3.0)].iloc[0]
    assert row["final_error"] == pytest.approx(1.0 - y[-1], abs=1e-9)
    assert row["overshoot"] == pytest.approx(max(0.0, 100 * (y.max() - 1.0)), abs=1e-9)


@pytest.mark.parametrize(("times", "word"), [
    ([0.5, 3.0, 10.0], "inside"),          # after the end
    ([0.0, 3.0], "inside"),                # at the first sample: no value before it
    ([-1.0], "inside"),
    ([0.5, 2.0], "does not step"),         # no step of the set-point at 2 s
])
def test_step_metrics_refuses_steps_outside_the_run(stairs, times, word):
    with pytest.raises(ValueError, match=word):
        studies.step_metrics(stairs[0], times, ["a", "b", "c"])


def test_step_metrics_needs_one_label_per_trial(stairs):
    with pytest.raises(ValueError, match="label"):
        studies.step_metrics(stairs[0], STAIR_TIMES, ["a", "b"])


def _exponential_paths(lams, before, after, n=2000, k_change=800):
    t = np.arange(n) * DT
    j = np.maximum(np.arange(n) - k_change, 0)
    paths = {}
    for lam in lams:
        values = np.where(np.arange(n) < k_change, before,
                          after + (before - after) * lam ** j)
        paths[lam] = pd.Series(values, index=pd.Index(t, name="t"))
    return paths, t[k_change]


@pytest.mark.parametrize(("before", "after"), [(2.0, 1.2), (1.0, 3.0)])
def test_tracking_table_on_noise_free_exponentials(before, after):
    lams = (0.95, 0.98, 0.99, 0.999, 1.0)
    paths, change = _exponential_paths(lams, before, after)
    table = studies.tracking_table(paths, change, before, after)
    assert list(table.index) == list(lams) and table.index.name == "forgetting"
    for lam in (0.95, 0.98, 0.99):
        row = table.loc[lam]
        expected = np.log(0.1) / np.log(lam) * DT
        assert row["expected_track_s"] == pytest.approx(expected, rel=1e-12)
        assert 0 <= row["track_s"] - row["expected_track_s"] < DT + 1e-12, row
        assert row["memory_samples"] == pytest.approx(1 / (1 - lam), rel=1e-12)
        assert row["memory_s"] == pytest.approx(DT / (1 - lam), rel=1e-12)
        assert row["spread_before"] == 0.0
        # the last 20 s start about 460 samples after the change
        assert abs(row["mean_end"] - after) <= abs(after - before) * lam ** 450
        assert (row["mean_end"] - after) * (before - after) > 0   # still on the way
    # 0.999 needs 2301 samples, the record has 1200 after the change; 1 never moves
    assert np.isinf(table.loc[0.999, "track_s"]) and np.isfinite(
        table.loc[0.999, "expected_track_s"])
    assert np.isinf(table.loc[1.0, "track_s"]) and np.isinf(table.loc[1.0, "expected_track_s"])
    assert np.isinf(table.loc[1.0, "memory_samples"])
    assert table.loc[1.0, "mean_end"] == before
    assert table.loc[0.999, "spread_end"] > table.loc[0.95, "spread_end"]


def test_tracking_table_fraction_sets_the_goal():
    paths, change = _exponential_paths([0.98], 2.0, 1.0)
    half = studies.tracking_table(paths, change, 2.0, 1.0, fraction=0.5).loc[0.98]
    assert 0 <= half["track_s"] - np.log(0.5) / np.log(0.98) * DT < DT + 1e-12
    assert half["track_s"] < studies.tracking_table(paths, change, 2.0, 1.0).loc[0.98, "track_s"]


@pytest.mark.parametrize("change", [-1.0, 0.0, 1e3])
def test_tracking_table_refuses_a_change_outside_the_record(change):
    paths, _ = _exponential_paths([0.98], 2.0, 1.0)
    with pytest.raises(ValueError, match="outside"):
        studies.tracking_table(paths, change, 2.0, 1.0)


@pytest.mark.parametrize("fraction", [0.0, 1.0, 1.5])
def test_tracking_table_refuses_a_bad_fraction(fraction):
    paths, change = _exponential_paths([0.98], 2.0, 1.0)
    with pytest.raises(ValueError, match="fraction"):
        studies.tracking_table(paths, change, 2.0, 1.0, fraction=fraction)


# ------------------------------------------------------------ prbs_identification


@pytest.fixture(scope="module")
def short_prbs():
    return prbs_identification(n=200)


def test_prbs_without_changes_is_the_default_record(short_prbs):
    pd.testing.assert_frame_equal(prbs_identification(n=200, changes=None), short_prbs,
                                  check_exact=True)
    pd.testing.assert_frame_equal(prbs_identification(n=200, changes=[]), short_prbs,
                                  check_exact=True)


def test_prbs_changes_reach_the_robot(short_prbs):
    changed = prbs_identification(n=200, changes=[(2.0, {"servo_speed_per_unit": SLOW_SERVO})])
    k = int(np.ceil(2.0 / DT))
    pd.testing.assert_frame_equal(changed.iloc[:k + 1], short_prbs.iloc[:k + 1],
                                  check_exact=True)
    assert not np.allclose(changed["theta"].iloc[k + 1:], short_prbs["theta"].iloc[k + 1:])
    np.testing.assert_array_equal(changed[["u1", "u2"]], short_prbs[["u1", "u2"]])


def test_gain_path_is_the_channel_gain_of_the_trajectory(short_prbs):
    fit = fit_rls(short_prbs)
    path = studies.gain_path(fit, WEIGHTS)
    assert path.name == "gain" and len(path) == len(fit.trajectory)
    np.testing.assert_array_equal(path.index, fit.trajectory.index)
    b = fit.coefficients["theta"]
    assert path.iloc[-1] == pytest.approx(b["b1"] * WEIGHTS[0] + b["b2"] * WEIGHTS[1],
                                          rel=1e-12)
    assert 1.0 < path.iloc[-1] < 3.5                   # near the model's 2 rad per u


def test_input_checks_found_in_review():
    """Non-finite delays, poles and sampling times, empty case lists, non-bool retune."""
    theta, u = np.zeros(50), np.ones(50)
    for delay in (np.inf, np.nan):
        with pytest.raises(ValueError, match="delay"):
            fit_channel(theta, u, delay=delay)
    with pytest.raises(ValueError, match="pole"):
        fit_channel(theta, u, delay=8, pole=np.nan)
    with pytest.raises(ValueError, match="dt"):
        staircase([1.0], [1.0], 10, np.nan)
    with pytest.raises(ValueError, match="retune"):
        fleet_closed_loop(0.02, 3e-5, "adaptive", duration=0.3, retune="False")


def test_windup_per_trial_equals_one_call_per_remedy():
    """One fleet with a remedy per trial gives each trial what a call per remedy gives."""
    common = dict(seeds=[3, 3], duration=2.0, forgetting=0.9, initial_variance=50.0)
    both = fleet_closed_loop(0.04, 1e-3, "adaptive", windup=[None, "constant_trace"],
                             **common)
    for i, remedy in enumerate((None, "constant_trace")):
        alone = fleet_closed_loop(0.04, 1e-3, "adaptive", windup=remedy, **common)
        np.testing.assert_array_equal(both.gain_variance[:, i], alone.gain_variance[:, 0])
        np.testing.assert_array_equal(both.theta[:, i], alone.theta[:, 0])
    assert np.nanmax(both.gain_variance[:, 1]) <= 50.0 * (1 + 1e-12)
    assert np.nanmax(both.gain_variance[:, 0]) > 50.0
    with pytest.raises(ValueError, match="windup"):
        fleet_closed_loop(0.04, 1e-3, "adaptive", windup=[None], seeds=[1, 2], duration=0.3)
