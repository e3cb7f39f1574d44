"""Tests of paperlib.studies: the scripted studies of section 3 on the simulated robot."""

import numpy as np
import pandas as pd
import pytest

from paperlib import datasets, identify, paper, studies
from paperlib.identify import fit_els, fit_ls, residual_correlations
from paperlib.model import PAPER_MODEL
from paperlib.robot import DEFAULT_PARAMS, VirtualRobot
from paperlib.signals import prbs


# ------------------------------------------------------------------------- noise helper
def test_add_position_noise_adds_the_requested_noise_to_positions_only():
    data = datasets.load("prbs_identification")
    same = studies.add_position_noise(data, 0.0)
    pd.testing.assert_frame_equal(same, data)
    noisy = studies.add_position_noise(data, 2.0, seed=3)
    extra = noisy[["x", "y"]] - data[["x", "y"]]
    assert extra.std().between(1.9, 2.1).all()
    pd.testing.assert_series_equal(noisy["theta"], data["theta"])
    again = studies.add_position_noise(data, 2.0, seed=3)
    pd.testing.assert_frame_equal(noisy, again)
    with pytest.raises(ValueError, match="noise_std"):
        studies.add_position_noise(data, -1.0)


# ---------------------------------------------------------------------------- dead time
def test_delay_within_one_sample_at_low_noise_and_scatters_at_high_noise():
    table = studies.delay_vs_noise((0.35, 8.0), seeds=range(6))
    summary = studies.delay_noise_summary(table)
    assert summary.loc[0.35, "share_within_1"] == 1.0
    assert summary.loc[0.35, "min_d"] >= paper.DELAY - 1
    assert summary.loc[8.0, "std_ms"] > summary.loc[0.35, "std_ms"]
    assert len(table) == 12 and set(table["seed"]) == set(range(6))
    assert (table["delay"] == np.round(table["dead_time_s"] / paper.DT)).all()


def test_delay_vs_noise_rejects_bad_input():
    with pytest.raises(ValueError, match="noise levels"):
        studies.delay_vs_noise((-1.0,), seeds=[0])
    with pytest.raises(ValueError, match="seeds is empty"):
        studies.delay_vs_noise((1.0,), seeds=[])


# ------------------------------------------------------------------------ sampling time
def test_fast_record_and_sampling_time_band():
    record = studies.fast_sampled_record(dt_fast=0.003, duration=10.0, seed=2)
    assert len(record) == round(10.0 / 0.003)
    dt = record.attrs["dt_fast"]
    np.testing.assert_allclose(record["yaw_rate"].to_numpy()[1:],
                               np.diff(record["theta"].to_numpy()) / dt)
    checks, table = studies.sampling_time_study(record, T=paper.DT)
    for name, c in checks.items():
        assert table.loc[name, "tau_m_ms"] == pytest.approx(1000 * c.tau_m)
        assert table.loc[name, "T_min_ms"] == pytest.approx(table.loc[name, "tau_m_ms"] / 20)
        assert table.loc[name, "accepts_T"] == c.accepts(paper.DT)
    assert table.loc["all", "tau_m_ms"] == pytest.approx(table["tau_m_ms"].iloc[:-1].min())
    # the yaw rate answers faster than the forward speed (shorter lag)
    assert checks["yaw_rate"].tau_m < checks["speed"].tau_m
    bare = record.copy()
    bare.attrs = {}
    with pytest.raises(ValueError, match="fast_sampled_record"):
        studies.sampling_time_study(bare)


# --------------------------------------------------------------------------- validation
def test_validation_residuals_vanish_on_noiseless_model_data():
    u1, u2 = prbs(800, 10, hold=2, seed=1), prbs(800, 10, hold=2, seed=2)
    data = PAPER_MODEL.simulate(u1, u2, initial={"x": 200, "y": 100, "theta": 0.3})
    errors = identify.validation_residuals(PAPER_MODEL, data)
    valid = errors.dropna()
    assert len(valid) == 800 - paper.DELAY
    np.testing.assert_allclose(valid.to_numpy(), 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="noise model"):
        identify.validation_residuals(PAPER_MODEL, data, whiten=True)


def test_whitening_inverts_the_fitted_noise_model():
    data = datasets.load("prbs_identification")
    els = fit_els(data)
    raw = identify.validation_residuals(els, data)
    white = identify.validation_residuals(els, data, whiten=True)
    ok = white.notna().all(axis=1).to_numpy()
    for line in ("x", "theta"):
        c1, c2 = els.noise[line]
        e, w = raw[line].to_numpy()[ok], white[line].to_numpy()[ok]
        # w_k + c1 w_{k-1} + c2 w_{k-2} = e_k
        np.testing.assert_allclose(w[2:] + c1 * w[1:-1] + c2 * w[:-2], e[2:], atol=1e-9)
    # the whitened errors are much less correlated at lag 1 than the raw ones
    corr_raw = residual_correlations(raw, data[["u1", "u2"]])
    corr_white = residual_correlations(white, data[["u1", "u2"]])
    assert (corr_white.auto.loc[1].abs() < corr_raw.auto.loc[1].abs()).all()


def test_whiteness_summary_separates_white_from_input_driven_residuals():
    rng = np.random.default_rng(0)
    n = 4000
    u = pd.DataFrame({"u1": rng.standard_normal(n), "u2": rng.standard_normal(n)})
    white = pd.DataFrame({"e": rng.standard_normal(n)})
    driven = pd.DataFrame({"e": np.r_[np.zeros(3), u["u1"].to_numpy()[:-3]]
                           + 0.5 * rng.standard_normal(n)})
    s_white = identify.whiteness_summary(residual_correlations(white, u, max_lag=20))
    s_driven = identify.whiteness_summary(residual_correlations(driven, u, max_lag=20))
    assert s_white.loc["e", "auto_outside"] <= 0.2
    assert s_white.loc["e", "cross_outside"] <= 0.2
    # u1 at lag 3 is outside: 1 of 20 lags of u1, none of u2
    assert s_driven.loc["e", "cross_outside"] >= 0.025
    assert abs(s_white.loc["e", "auto_lag1"]) < 0.05


# ------------------------------------------------------------------- closed and open loop
def test_heading_loop_without_feedback_is_the_open_loop_run():
    d1, d2 = prbs(300, 10, hold=3, seed=4), prbs(300, 10, hold=3, seed=5)
    looped = studies.heading_loop(DEFAULT_PARAMS, 9, d1, d2, gain=0.0)
    plain = VirtualRobot(DEFAULT_PARAMS, seed=9).run(d1, d2)
    np.testing.assert_array_equal(looped.to_numpy(), plain.to_numpy())


def test_replaying_closed_loop_inputs_with_the_same_seed_reproduces_the_record():
    d1, d2 = prbs(300, 5, hold=3, seed=4), prbs(300, 5, hold=3, seed=5)
    torque = studies.disturbance_torque(300, 0.002, 0.95, seed=1)
    closed = studies.heading_loop(DEFAULT_PARAMS, 2, d1, d2, 4.0, 0.3, torque)
    assert not np.array_equal(closed["u1"], d1)            # the feedback acted
    replay = studies.heading_loop(DEFAULT_PARAMS, 2, closed["u1"], closed["u2"], 0.0, 0.0,
                                      torque)
    np.testing.assert_array_equal(replay.to_numpy(), closed.to_numpy())


def test_disturbance_torque_statistics_and_errors():
    tau = studies.disturbance_torque(200_000, 0.002, 0.9, seed=0)
    assert tau.std() == pytest.approx(0.002, rel=0.03)
    r1 = np.corrcoef(tau[1:], tau[:-1])[0, 1]
    assert r1 == pytest.approx(0.9, abs=0.01)
    with pytest.raises(ValueError, match="pole"):
        studies.disturbance_torque(10, 0.002, 1.0, seed=0)
    with pytest.raises(ValueError, match="std"):
        studies.disturbance_torque(10, -1.0, 0.5, seed=0)


def test_closed_loop_data_bias_the_turn_gain_more_than_open_loop_data():
    table = studies.open_closed_loop_study(seeds=range(3), n=1000)
    assert set(table["record"]) == {"closed", "open"} and len(table) == 12
    els = table[table["method"] == "els"].pivot_table(index="seed", columns="record",
                                                       values="gain_error")
    assert els["closed"].abs().mean() > els["open"].abs().mean()
    # the loop answers the disturbance: the gain comes out lower in closed loop
    assert (els["closed"] < els["open"]).all()


def test_turn_and_speed_gains_of_eq5():
    c = paper.COEFFICIENTS
    assert studies.turn_gain(c) == pytest.approx((0.0065 + 0.0063) / (1 - 0.5640), rel=1e-9)
    assert studies.speed_gain(c) == pytest.approx((0.0441 + 0.0403) / (1 - 0.6824), rel=1e-9)


# --------------------------------------------------------------------- walls and amplitude
def test_wall_free_record_never_collides_and_matches_without_collisions():
    free = studies.noise_free_record(amplitude=10.0, n=3600, walls=False)
    assert free.attrs["collisions"] == 0
    walled = studies.noise_free_record(amplitude=3.0, n=800, walls=True)
    unwalled = studies.noise_free_record(amplitude=3.0, n=800, walls=False)
    assert walled.attrs["collisions"] == 0
    np.testing.assert_allclose(walled[["x", "y"]], unwalled[["x", "y"]], rtol=0, atol=1e-6)
    np.testing.assert_allclose(walled["theta"], unwalled["theta"], atol=1e-9)


def test_wall_free_field_is_the_usual_one_shifted_back():
    p = DEFAULT_PARAMS
    big = studies.wall_free(p)
    dx, dy = studies.field_offset(p)
    assert big.field_width_px == p.field_width_px * studies.WALL_FREE_SCALE
    x, y, theta = studies.start_pose(big)
    assert (x - dx, y - dy, theta) == pytest.approx(studies.start_pose(p))
    assert studies.wall_free(p, walls=True) is p and studies.field_offset(p, walls=True) == (0, 0)


def test_amplitude_study_keeps_the_physical_speed_gain_beside_the_estimates():
    table = studies.amplitude_study(amplitudes=(3.0, 10.0), seeds=[0], methods=("els",), n=1200)
    p = DEFAULT_PARAMS
    for amplitude, part in table.groupby("amplitude"):
        physical = p.steady_speed_px(amplitude) * p.control_period / amplitude
        np.testing.assert_allclose(part["physical_speed_gain"], physical)
    # dry friction: the robot's own gain is lower at the small amplitude, and so is the fit's
    gains = table.query("method == 'noise-free'").set_index("amplitude")
    assert gains.loc[3.0, "physical_speed_gain"] < gains.loc[10.0, "physical_speed_gain"]
    assert gains.loc[3.0, "speed_gain"] < gains.loc[10.0, "speed_gain"]
    with pytest.raises(ValueError, match="amplitude"):
        studies.amplitude_study(amplitudes=(0.0,), seeds=[0], n=200)


# ------------------------------------------------------------------------------ reporting
def test_compare_and_calibration_check_against_eq5():
    table = studies.compare_coefficients({"paper_model": PAPER_MODEL})
    np.testing.assert_allclose(table["paper_model"], table["paper"])
    assert table["paper_model_se"].isna().all()
    check = studies.calibration_check(PAPER_MODEL)
    assert check["ok"].all() and (check["difference"] == 0).all()
    shifted = PAPER_MODEL.coefficients.copy()
    shifted.loc["a1", "x"] += 0.06
    shifted.loc["b2", "theta"] *= 1.3
    check = studies.calibration_check(PAPER_MODEL.with_changes(coefficients=shifted))
    failed = set(check.index[~check["ok"]])
    assert failed == {("x", "a1"), ("theta", "b2")}
    with pytest.raises(ValueError, match="models is empty"):
        studies.compare_coefficients({})
    with pytest.raises(ValueError, match="RobotModel"):
        studies.compare_coefficients({"bad": 1.0})


def test_els_meets_the_calibration_target_on_shipped_data_and_ls_does_not():
    data = datasets.load("prbs_identification")
    assert studies.calibration_check(fit_els(data))["ok"].all()
    ls = studies.calibration_check(fit_ls(data))
    assert not ls.loc[("x", "a1"), "ok"]
