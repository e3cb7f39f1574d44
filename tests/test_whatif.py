"""Batched closed loops agree with the one-case runner; tuning; estimator Monte Carlo."""

import numpy as np
import pandas as pd
import pytest

from paperlib import control as ctl
from paperlib import whatif as wi
from paperlib.model import PAPER_MODEL


@pytest.fixture(scope="module")
def batch():
    cases = wi.random_cases(60, seed=11)
    idx = np.arange(60)
    cases["disturbance"] = np.where(idx % 3 == 0, 0.01, 0.0)
    cases["disturbance_time"] = np.where(idx % 2 == 0, 4.0, np.nan)
    cases["output_step"] = np.where(idx % 5 == 1, 0.2, 0.0)
    result, traj = wi.simulate_cases(PAPER_MODEL, cases, duration=8.0, trajectories=True)
    return cases, result, traj


def test_batch_agrees_with_closed_loop_case_by_case(batch):
    cases, result, traj = batch
    checked = 0
    for i in range(len(cases)):
        df = wi.case_closed_loop(PAPER_MODEL, cases.iloc[i], duration=8.0)
        ref = df[["theta", "theta_fed", "u", "theta_true"]].to_numpy()
        got = np.column_stack([traj["theta"][:, i], traj["theta_fed"][:, i], traj["u"][:, i],
                               traj["theta_true"][:, i]])
        if np.isfinite(ref).all():
            scale = max(1.0, np.abs(ref).max())
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * scale)
            checked += 1
        m = ctl.step_metrics_batch(df["t"], df["theta_true"].to_numpy()[:, None], 1.0,
                                   end=result.loc[i, "disturbance_time"]
                                   if cases.loc[i, "disturbance"] or cases.loc[i, "output_step"]
                                   else None).iloc[0]
        np.testing.assert_allclose(result.loc[i, "iae"], m["iae"], rtol=1e-9)
    assert checked >= 40


def test_batch_agrees_with_quantised_runner():
    cases = wi.random_cases(12, seed=5, schemes=("none", "predictor"), noise_std=0.0)
    _, traj = wi.simulate_cases(PAPER_MODEL, cases, duration=4.0, trajectories=True,
                                quantise=True)
    for i in range(len(cases)):
        df = wi.case_closed_loop(PAPER_MODEL, cases.iloc[i], duration=4.0, quantise=True)
        if np.isfinite(df["theta"]).all():
            np.testing.assert_allclose(traj["theta"][:, i], df["theta"], atol=1e-9)


def test_shapes_and_columns(batch):
    cases, result, traj = batch
    assert len(result) == len(cases)
    for column in ("stable", "settled", "rise_time", "settling_time", "overshoot", "iae",
                   "iae_total", "peak_deviation", "recovery_time"):
        assert column in result.columns
    n = round(8.0 / PAPER_MODEL.dt)
    assert traj["theta"].shape == (n, len(cases)) and traj["t"].shape == (n,)


def test_unstable_cases_flagged():
    kc_plain = wi.loop_critical_gain(PAPER_MODEL, "none")
    kc_pred = wi.loop_critical_gain(PAPER_MODEL, "predictor")
    base = dict(true_delay=8, predictor_delay=8, horizon=7, ki=0.0005, gain_error=0.0,
                pole_error=0.0, noise_std=0.0, seed=0)
    cases = pd.DataFrame([
        {**base, "kp": 0.5 * kc_plain, "scheme": "none"},
        {**base, "kp": 1.3 * kc_plain, "scheme": "none"},
        {**base, "kp": 0.3 * kc_pred, "scheme": "predictor"},
        {**base, "kp": 1.3 * kc_pred, "scheme": "predictor"},
        {**base, "kp": 0.3 * kc_pred, "scheme": "smith"},
        {**base, "kp": 0.3 * kc_pred, "true_delay": 12, "scheme": "predictor"},   # mismatch
    ])
    result = wi.simulate_cases(PAPER_MODEL, cases)
    assert list(result["stable"]) == [True, False, True, False, True, False]
    assert not result.loc[[1, 3, 5], "settled"].any()


def test_bad_cases():
    good = wi.random_cases(3, seed=0)
    with pytest.raises(ValueError, match="missing the columns"):
        wi.simulate_cases(PAPER_MODEL, good.drop(columns="kp"))
    with pytest.raises(ValueError, match="true_delay"):
        wi.simulate_cases(PAPER_MODEL, good.assign(true_delay=-1))
    with pytest.raises(ValueError, match="scheme"):
        wi.simulate_cases(PAPER_MODEL, good.assign(scheme="pid"))
    with pytest.raises(ValueError, match="NaN"):
        wi.simulate_cases(PAPER_MODEL, good.assign(kp=np.nan))
    with pytest.raises(ValueError, match="DataFrame"):
        wi.simulate_cases(PAPER_MODEL, good.to_dict())
    with pytest.raises(ValueError, match="horizon"):
        wi.simulate_cases(PAPER_MODEL, good.assign(scheme="smith", horizon=good.predictor_delay))


def test_perturbed_model_moves_the_pole_by_the_error():
    m = wi.perturbed_model(PAPER_MODEL, gain_error=0.1, pole_error=0.05, delay=9)
    a1, a2 = m.coefficients.loc[["a1", "a2"], "theta"]
    poles = np.sort(np.roots([1.0, -a1, -a2]).real)
    np.testing.assert_allclose(poles, [0.564 + 0.05, 1.0], atol=1e-9)
    assert m.theta_gain() == pytest.approx(2.0)          # with its own weights
    assert ctl.channel_terms(m, PAPER_MODEL.theta_input_weights())[2] == pytest.approx(2.2)
    assert m.delay == 9


def test_tune_pi_same_rule_and_predictor_faster():
    best_plain, grid_plain = wi.tune_pi(PAPER_MODEL, "none")
    best_pred, grid_pred = wi.tune_pi(PAPER_MODEL, "predictor")
    for best, grid in ((best_plain, grid_plain), (best_pred, grid_pred)):
        ok = grid[grid["admissible"]]
        assert best["iae"] == ok["iae"].min()
        assert best["overshoot"] <= 25.0
    assert best_pred["settling_time"] < 0.5 * best_plain["settling_time"]
    with pytest.raises(ValueError, match="no grid point"):
        wi.tune_pi(PAPER_MODEL, "none", kp_grid=[0.2], ki_grid=[0.0])


def test_estimator_bias_ls_biased_els_not():
    table = wi.estimator_bias(noise_levels=(0.0, 1.0), seeds=range(4), n_samples=800)
    assert set(table["method"]) == {"ls", "els"}
    assert len(table) == 2 * 4 * 2 * 12
    noiseless = table[table["noise_level"] == 0.0]
    assert noiseless["error"].abs().max() < 1e-8
    s = wi.bias_summary(table).xs(("theta", "a1"), level=("line", "coefficient"))
    assert abs(s.loc[(1.0, "ls"), "bias"]) > 5 * abs(s.loc[(1.0, "els"), "bias"])
    assert abs(s.loc[(1.0, "ls"), "t"]) > 5
