"""PI, predictor, Smith predictor, the closed-loop runner and the step metrics."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from paperlib import paper, prediction, signals
from paperlib.model import PAPER_MODEL
from paperlib.orientation import controller, metrics, plants, runners, stability


def test_pi_velocity_form_hand_computed():
    kp, ki = 0.5, 0.1
    errors = [1.0, 0.5, -0.2, 0.0]
    # du = kp (e - e_prev) + ki e, e_{-1} = 0, u_{-1} = 0
    expected = [0.5 * 1.0 + 0.1, None, None, None]
    expected[1] = expected[0] + 0.5 * (0.5 - 1.0) + 0.1 * 0.5
    expected[2] = expected[1] + 0.5 * (-0.2 - 0.5) + 0.1 * -0.2
    expected[3] = expected[2] + 0.5 * (0.0 + 0.2) + 0.0
    u, e_prev, out = 0.0, 0.0, []
    for e in errors:
        u = float(controller.pi_velocity_step(e, e_prev, u, kp, ki))
        e_prev = e
        out.append(u)
    assert out == pytest.approx(expected, abs=1e-15)
    # the controller object does the same with fed = measurement (scheme "none")
    c = controller.LoopController(kp, ki, a1=1.5, a2=-0.5, gain=2.0, delay=3)
    got = [float(c.update(1.0, 1.0 - e)[0][0]) for e in errors]
    assert got == pytest.approx(expected, abs=1e-15)
    # positional equivalent: kp e + ki sum(e)
    assert out[-1] == pytest.approx(kp * errors[-1] + ki * sum(errors), abs=1e-15)


def test_command_limits_in_u():
    w = PAPER_MODEL.theta_input_weights()
    lo, hi = controller.command_limits_u(w)
    for u in (lo, hi):
        assert paper.COMMAND_MIN - 1e-9 <= w[0] * u <= paper.COMMAND_MAX + 1e-9
        assert paper.COMMAND_MIN - 1e-9 <= w[1] * u <= paper.COMMAND_MAX + 1e-9
    # at least one command sits at its limit at each end
    assert min(abs(w[0] * hi - paper.COMMAND_MIN), abs(w[1] * hi - paper.COMMAND_MAX)) < 1e-9
    with pytest.raises(ValueError, match="non-zero"):
        controller.command_limits_u((0.0, 1.0))


def test_commands_stay_within_limits_and_no_windup():
    plant = plants.ModelPlant(PAPER_MODEL)
    df = runners.closed_loop(plant, 0.02, 0.002, setpoint=20.0, duration=30.0)
    assert df["u1"].between(paper.COMMAND_MIN - 1e-9, paper.COMMAND_MAX + 1e-9).all()
    assert df["u2"].between(paper.COMMAND_MIN - 1e-9, paper.COMMAND_MAX + 1e-9).all()
    # narrow limits (+-4 commands): the PI saturates for seconds on a 10 rad step
    limits = (-4, 4)
    df = runners.closed_loop(plant, 0.02, 0.002, setpoint=10.0, duration=30.0,
                         command_limits=limits)
    lo, hi = controller.command_limits_u(PAPER_MODEL.theta_input_weights(), *limits)
    assert (df["u"] == hi).sum() > 100                   # long saturation happened
    # a positional PI without anti-windup, same gains and limits, overshoots far more
    a1, a2, g, d = prediction.channel_terms(PAPER_MODEL)
    th, u_hist, s = [0.0, 0.0], [0.0] * d, 0.0
    naive = []
    for _ in range(len(df)):
        e = 10.0 - th[0]
        s += e
        u = min(max(0.02 * e + 0.002 * s, lo), hi)
        u_hist.append(u)
        naive.append(th[0])
        th = [a1 * th[0] + a2 * th[1] + g * u_hist[-d], th[0]]
    over_velocity = df["theta"].max() - 10.0
    over_naive = max(naive) - 10.0
    assert over_naive > 3 * max(over_velocity, 0.05)


def test_predictor_on_perfect_model_is_the_true_future():
    plant = plants.ModelPlant(PAPER_MODEL)
    d = PAPER_MODEL.delay
    df = runners.closed_loop(plant, 0.1, 0.002, "predictor")      # horizon d - 1
    fed, theta = df["theta_fed"].to_numpy(), df["theta"].to_numpy()
    np.testing.assert_allclose(fed[:-(d - 1)], theta[d - 1:], atol=1e-12)
    # a shorter horizon predicts fewer samples ahead
    df3 = runners.closed_loop(plant, 0.05, 0.001, "predictor", horizon=3)
    np.testing.assert_allclose(df3["theta_fed"].to_numpy()[:-3], df3["theta"].to_numpy()[3:],
                               atol=1e-12)


def test_closed_form_equals_recursion_of_robotmodel_predict():
    rng = np.random.default_rng(1)
    n = 200
    u = rng.normal(0, 0.05, n)
    w1, w2 = PAPER_MODEL.theta_input_weights()
    data = PAPER_MODEL.simulate(w1 * u, w2 * u)
    theta = data["theta"].to_numpy()
    d = PAPER_MODEL.delay
    a1, a2, g, _ = prediction.channel_terms(PAPER_MODEL)
    alpha, beta, c = prediction.predictor_coefficients(a1, a2, g, d, d - 1)
    k = np.arange(d + 2, n - d)
    closed = alpha[0] * theta[k] + beta[0] * theta[k - 1] + sum(
        c[0, i - 1] * u[k - i] for i in range(1, d + 1))
    reference = PAPER_MODEL.predict(data, d - 1)["theta"].to_numpy()
    np.testing.assert_allclose(closed, reference[k + d - 1], atol=1e-10)


def test_smith_on_perfect_model_is_undelayed_loop_delayed():
    d = PAPER_MODEL.delay
    kp, ki = 0.2, 0.01
    smith = runners.closed_loop(plants.ModelPlant(PAPER_MODEL), kp, ki, "smith",
                                command_limits=None)
    fast = PAPER_MODEL.with_changes(delay=1)
    undelayed = runners.closed_loop(plants.ModelPlant(fast), kp, ki, "none", command_limits=None)
    shift = d - 1
    np.testing.assert_allclose(smith["theta"].to_numpy()[shift:],
                               undelayed["theta"].to_numpy()[:-shift], atol=1e-12)
    # and on a perfect model, without disturbance, it matches the recursive predictor
    pred = runners.closed_loop(plants.ModelPlant(PAPER_MODEL), kp, ki, "predictor",
                            command_limits=None)
    np.testing.assert_allclose(pred["theta"], smith["theta"], atol=1e-12)


def test_predictor_settles_faster_than_plain_loop_same_gains():
    plant = plants.ModelPlant(PAPER_MODEL)
    # gains at 3/4 of the plain loop's critical gain (0.041)
    plain = metrics.step_metrics(runners.closed_loop(plant, 0.03, 0.0005, "none"))
    pred = metrics.step_metrics(runners.closed_loop(plant, 0.03, 0.0005, "predictor"))
    assert pred["settling_time"] < 0.5 * plain["settling_time"]
    assert pred["overshoot"] < plain["overshoot"]


def test_disturbance_predictor_recovers_faster_than_smith():
    plant = plants.ModelPlant(PAPER_MODEL)
    out = {}
    for scheme in ("predictor", "smith"):
        df = runners.closed_loop(plant, 0.1, 0.004, scheme, disturbance=0.02, disturbance_time=5.0,
                             duration=15.0)
        out[scheme] = metrics.disturbance_metrics(df["t"], df["theta"], 1.0, 5.0).iloc[0]
    assert out["predictor"]["peak_deviation"] < out["smith"]["peak_deviation"]
    assert out["predictor"]["iae"] < out["smith"]["iae"]


def test_step_metrics_first_order():
    tau, dt = 0.5, 0.001
    t = np.arange(0, 10, dt)
    m = metrics.step_metrics(t, 1 - np.exp(-t / tau), 1.0)
    assert m["rise_time"] == pytest.approx(tau * math.log(9), rel=1e-4)
    assert m["settling_time"] == pytest.approx(tau * math.log(20), rel=1e-4)
    assert m["overshoot"] == 0.0
    assert m["iae"] == pytest.approx(tau, rel=2e-3)


def test_step_metrics_second_order_overshoot_and_unsettled():
    zeta, wn = 0.3, 4.0
    t = np.arange(0, 20, 0.0005)
    wd = wn * np.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2)
                                      * np.sin(wd * t))
    m = metrics.step_metrics(t, 2.0 * y, 2.0)                        # amplitude-independent
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta ** 2))
    assert m["overshoot"] == pytest.approx(expected, rel=1e-4)
    growing = np.sin(t) * np.exp(0.1 * t)
    assert metrics.step_metrics(t, growing, 1.0)["settling_time"] == math.inf
    bad = metrics.step_metrics(t, np.where(t > 5, np.inf, t), 1.0)
    assert math.isnan(bad["rise_time"]) and bad["iae"] == math.inf
    with pytest.raises(ValueError, match="no step"):
        metrics.step_metrics(t, np.ones_like(t), 1.0)
    with pytest.raises(ValueError, match="one time per row"):
        metrics.step_metrics(t[:-1], y, 1.0)


def test_model_plant_matches_model_simulate_open_loop():
    rng = np.random.default_rng(3)
    u1, u2 = rng.normal(0, 5, 120), rng.normal(0, 5, 120)
    ref = PAPER_MODEL.simulate(u1, u2)
    plant = plants.ModelPlant(PAPER_MODEL)
    rows = [plant.reset().to_numpy()] + [plant.step(a, b).to_numpy()
                                         for a, b in zip(u1[:-1], u2[:-1], strict=True)]
    np.testing.assert_allclose(np.array(rows), ref[["x", "y", "theta"]].to_numpy(), atol=1e-9)


def test_noise_is_deterministic_and_white():
    a = signals.gaussian_noise(np.arange(20000), 5)
    assert np.array_equal(a, signals.gaussian_noise(np.arange(20000), 5))
    assert a[7] == signals.gaussian_noise(7, 5)[0]
    assert abs(a.mean()) < 0.03 and abs(a.std() - 1) < 0.02
    b = np.array([signals.gaussian_noise(3, k)[0] for k in range(20000)])
    assert abs(np.corrcoef(b[1:], b[:-1])[0, 1]) < 0.03
    with pytest.raises(ValueError, match="non-negative"):
        signals.gaussian_noise(-1, 0)


def test_quantised_plant_rounds_commands():
    plant = plants.ModelPlant(PAPER_MODEL, quantise=True)
    df = runners.closed_loop(plant, 0.02, 0.0005, duration=3.0)
    # the theta line responds to integer commands only: recompute with rounded commands
    ref = PAPER_MODEL.simulate(np.rint(df["u1"]), np.rint(df["u2"]))
    np.testing.assert_allclose(df["theta"], ref["theta"], atol=1e-9)


def test_runner_output_and_bad_input():
    df = runners.closed_loop(plants.ModelPlant(PAPER_MODEL), 0.02, 0.0005)
    assert len(df) == 556
    assert list(df.columns) == ["t", "setpoint", "theta", "theta_fed", "u", "u1", "u2",
                                "disturbance", "x", "y", "theta_true"]
    np.testing.assert_allclose(df["u1"], df["u"] * PAPER_MODEL.theta_input_weights()[0])
    with pytest.raises(ValueError, match="scheme"):
        runners.closed_loop(plants.ModelPlant(PAPER_MODEL), 0.02, 0.0, "kalman")
    with pytest.raises(ValueError, match="horizon"):
        runners.closed_loop(plants.ModelPlant(PAPER_MODEL), 0.02, 0.0, "smith", horizon=8)
    with pytest.raises(ValueError, match="horizon"):
        runners.closed_loop(plants.ModelPlant(PAPER_MODEL), 0.02, 0.0, "predictor", horizon=9)
    with pytest.raises(ValueError, match="reset"):
        runners.closed_loop(object(), 0.02, 0.0)
    with pytest.raises(ValueError, match="duration"):
        runners.closed_loop(plants.ModelPlant(PAPER_MODEL), 0.02, 0.0, duration=-1)
    with pytest.raises(ValueError, match="delay"):
        plants.ModelPlant(PAPER_MODEL, delay=0)


def test_characteristic_polynomial_matches_simulation_growth():
    from paperlib.orientation.stability import schur_stable
    a1, a2, g, d = prediction.channel_terms(PAPER_MODEL)
    for scheme, kp in (("none", 0.03), ("none", 0.06), ("predictor", 1.0), ("predictor", 2.0),
                       ("smith", 1.0), ("smith", 2.0)):
        c = controller.make_controller(PAPER_MODEL, kp, 0.001, scheme, command_limits=None)
        stable = schur_stable(stability.characteristic_polynomial(c, a1, a2, g, d))[0]
        df = runners.closed_loop(plants.ModelPlant(PAPER_MODEL), kp, 0.001, scheme,
                             command_limits=None, duration=30.0)
        tail = np.abs(df["theta"].to_numpy()[-100:] - 1.0).max()
        assert stable == (tail < 1e-3), (scheme, kp)


def test_virtual_robot_loop_runs_within_limits():
    robot_mod = pytest.importorskip("paperlib.robot")
    robot = robot_mod.VirtualRobot(seed=0)
    df = runners.closed_loop(robot, 0.011, 0.0, "none", model=PAPER_MODEL, duration=5.0)
    assert isinstance(df, pd.DataFrame) and len(df) == round(5.0 / paper.DT)
    assert df["u1"].abs().max() <= 64
    # the robot turns towards the set-point
    assert abs(df["theta_true"].to_numpy()[-20:].mean() - 1.0) < 0.2


def _series_only(robot):
    """The robot seen only through reset / step / true_pose (no Series-free fast path)."""
    return SimpleNamespace(dt=robot.dt, reset=robot.reset, step=robot.step,
                           true_pose=robot.true_pose)


def test_runner_fast_path_equals_the_series_interface():
    from paperlib.robot import VirtualRobot

    kw = dict(kp=0.02, ki=1e-4, scheme="predictor", horizon=4, duration=3.0, disturbance=2e-3,
              disturbance_time=1.0, seed=3)
    fast = runners.closed_loop(VirtualRobot(seed=3), **kw)
    slow = runners.closed_loop(_series_only(VirtualRobot(seed=3)), **kw)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)
    # a plant without true_pose records NaN for the actual heading
    bare = _series_only(VirtualRobot(seed=3))
    bare.true_pose = None
    assert runners.closed_loop(bare, **kw)["theta_true"].isna().all()


def test_disturbance_recovery_time_by_hand_interpolates_the_band_crossing():
    # a 1 rad step settled at t = 1 s, pushed at t = 3 s; the 5 % band of the step is 0.05 rad
    t = np.arange(11.0)
    y = np.array([0.0, 1.0, 1.0, 1.0, 1.5, 1.3, 1.1, 1.02, 1.0, 1.0, 1.0])
    out = metrics.disturbance_metrics(t, y, 1.0, 3.0).iloc[0]
    # last sample outside: t = 6 s (0.1 rad off), next 0.02 rad off: the error crosses
    # 0.05 at 6 + (0.1 - 0.05) / (0.1 - 0.02) = 6.625 s, 3.625 s after the push
    assert out["recovery_time"] == pytest.approx(3.625, abs=1e-12)
    assert out["peak_deviation"] == pytest.approx(0.5)
    assert out["iae"] == pytest.approx(0.92)
    # the settling time of a step follows the same convention (one band crossing)
    step = metrics.step_metrics(t, y[[0, 4, 5, 6, 7, 8, 9, 10, 10, 10, 10]], 1.0)
    assert step["settling_time"] == pytest.approx(3.625, abs=1e-12)
    # never outside after the push: 0; still outside at the end: inf
    calm, late = np.r_[0.0, np.ones(10)], np.r_[0.0, np.ones(9), 1.2]
    assert metrics.disturbance_metrics(t, calm, 1.0, 3.0)["recovery_time"][0] == 0.0
    assert metrics.disturbance_metrics(t, late, 1.0, 3.0)["recovery_time"][0] == np.inf
