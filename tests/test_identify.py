"""Tests of paperlib.identify: recovery, ELS against LS, dead time, sampling time, validation."""

import numpy as np
import pandas as pd
import pytest
from conftest import prbs_inputs, simulate_with_equation_noise, stable_models
from hypothesis import given, settings
from hypothesis import strategies as st

from paperlib import paper
from paperlib.identify import (
    arx_regressors,
    delay_samples,
    estimate_delay,
    fit_els,
    fit_ls,
    fit_metrics,
    line_regressors,
    residual_correlations,
    sampling_time_check,
    validate,
)
from paperlib.model import OUTPUTS, PAPER_MODEL

FAST = settings(max_examples=25, deadline=None)


def paper_data(n=1500, seed=0, noise=0.0, hold=2):
    u1, u2 = prbs_inputs(n, seed, hold=hold)
    data = PAPER_MODEL.simulate(u1, u2)
    if noise:
        rng = np.random.default_rng(seed)
        for c, scale in (("x", 1.0), ("y", 1.0), ("theta", 0.03)):
            data[c] += noise * scale * rng.standard_normal(n)
    return data


def lstsq_els(data, delay, iterations, q):
    """Reference ELS with numpy.linalg.lstsq on the full regressors every iteration."""
    result = {}
    for line in OUTPUTS:
        phi, target, _ = line_regressors(data, line, delay)
        theta = np.linalg.lstsq(phi, target, rcond=None)[0]
        full = phi
        for _ in range(iterations):
            e = target - full @ theta
            lagged = np.zeros((len(e), q))
            for j in range(1, q + 1):
                lagged[j:, j - 1] = e[:-j]
            full = np.column_stack([phi, lagged])
            theta = np.linalg.lstsq(full, target, rcond=None)[0]
        result[line] = theta
    return result


# ----------------------------------------------------------------------- recovery
@FAST
@given(model=stable_models(), seed=st.integers(0, 10_000), n=st.integers(300, 1200),
       hold=st.integers(1, 4))
def test_noiseless_recovery_and_exact_prediction(model, seed, n, hold):
    u1, u2 = prbs_inputs(n, seed, hold=hold)
    data = model.simulate(u1, u2)
    for fit in (fit_ls, fit_els):
        fitted = fit(data, delay=model.delay)
        np.testing.assert_allclose(fitted.coefficients.to_numpy(),
                                   model.coefficients.to_numpy(), rtol=0, atol=1e-8)
        assert fitted.delay == model.delay and fitted.dt == pytest.approx(model.dt)
        for horizon in range(1, 16):
            predicted = fitted.predict(data, horizon)
            ok = predicted["x"].notna().to_numpy()
            assert ok.sum() == n - horizon - max(1, model.delay - 1)
            for c in OUTPUTS:
                measured = data[c].to_numpy()[ok]
                scale = max(1.0, np.abs(measured).max())
                np.testing.assert_allclose(predicted[c].to_numpy()[ok], measured,
                                           rtol=0, atol=1e-9 * scale)


def test_els_on_noiseless_data_drops_the_noise_terms():
    model = fit_els(paper_data())
    for line in OUTPUTS:
        assert "negligible" in model.info["noise_dropped"][line]
        assert model.info["iterations"][line] == 0
    assert (model.noise.to_numpy() == 0).all()


def test_els_matches_lstsq_reference_on_noisy_data():
    data = paper_data(n=3000, seed=3, noise=0.3)
    model = fit_els(data, delay=8, iterations=10, noise_order=2)
    reference = lstsq_els(data, 8, 10, 2)
    for line in OUTPUTS:
        np.testing.assert_allclose(model.coefficients[line].to_numpy(), reference[line][:4],
                                   rtol=1e-10, atol=0)
        np.testing.assert_allclose(model.noise[line].to_numpy(), reference[line][4:],
                                   rtol=1e-9, atol=1e-12)
        assert model.info["noise_dropped"][line] is None


def test_ls_matches_lstsq_with_stderr_and_residuals():
    data = paper_data(n=2000, seed=5, noise=0.2)
    data.index = pd.RangeIndex(100, 100 + len(data))       # residuals keep the data's index
    model = fit_ls(data, delay=8)
    assert model.method == "ls"
    for line in OUTPUTS:
        phi, target, rows = line_regressors(data, line, 8)
        beta, *_ = np.linalg.lstsq(phi, target, rcond=None)
        np.testing.assert_allclose(model.coefficients[line].to_numpy(), beta, rtol=1e-10)
        e = target - phi @ beta
        sigma2 = e @ e / (len(e) - 4)
        se = np.sqrt(np.diag(sigma2 * np.linalg.inv(phi.T @ phi)))
        np.testing.assert_allclose(model.stderr[line].to_numpy(), se, rtol=1e-6)
        res = model.residuals[line]
        assert list(res.index) == list(data.index)
        assert res.iloc[:8].isna().all() and res.iloc[8:].notna().all()
        np.testing.assert_allclose(res.to_numpy()[rows], e, rtol=0, atol=1e-10)


def test_els_less_biased_than_ls_under_coloured_noise():
    ma = [0.8, 0.3]
    sigma = {"x": 0.5, "y": 0.5, "theta": 0.02}
    errors = {"ls": [], "els": []}
    for seed in range(6):
        u1, u2 = prbs_inputs(2000, seed)
        data = simulate_with_equation_noise(PAPER_MODEL, u1, u2, sigma, ma, seed)
        for name, fit in (("ls", fit_ls), ("els", fit_els)):
            errors[name].append((fit(data).coefficients - PAPER_MODEL.coefficients).to_numpy())
    bias = {k: np.abs(np.mean(v, axis=0)) for k, v in errors.items()}
    # the autoregressive coefficients carry the bias of LS under coloured noise
    for j in range(3):
        assert bias["els"][:2, j].max() < 0.2 * bias["ls"][:2, j].max()
    assert bias["els"].sum() < 0.3 * bias["ls"].sum()


def test_els_recovers_the_noise_model_and_keeps_a_history():
    ma = [0.6, -0.2]
    u1, u2 = prbs_inputs(6000, 11)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2,
                                        {"x": 0.5, "y": 0.5, "theta": 0.02}, ma, 11)
    model = fit_els(data, iterations=10, noise_order=2)
    assert model.method == "els"
    np.testing.assert_allclose(model.noise.to_numpy(), np.array([ma] * 3).T, atol=0.06)
    history = model.history
    assert list(history.columns) == ["iteration", "line", "coefficient", "value"]
    assert set(history["iteration"]) == set(range(11))
    assert history.query("iteration == 0 and coefficient == 'c1'").empty
    last = history[history["iteration"] == 10].pivot(index="coefficient", columns="line",
                                                    values="value")
    np.testing.assert_allclose(last.loc[["a1", "a2", "b1", "b2"], list(OUTPUTS)].to_numpy(),
                               model.coefficients.to_numpy(), rtol=0, atol=0)
    np.testing.assert_allclose(last.loc[["c1", "c2"], list(OUTPUTS)].to_numpy(),
                               model.noise.to_numpy(), rtol=0, atol=0)
    ls = fit_ls(data)
    first = history[history["iteration"] == 0].pivot(index="coefficient", columns="line",
                                                     values="value")
    np.testing.assert_allclose(first.loc[["a1", "a2", "b1", "b2"], list(OUTPUTS)].to_numpy(),
                               ls.coefficients.to_numpy(), rtol=1e-12)
    assert model.info["noise_stderr"].shape == (2, 3)


def test_iterations_zero_is_least_squares():
    data = paper_data(noise=0.3)
    np.testing.assert_allclose(fit_els(data, iterations=0).coefficients.to_numpy(),
                               fit_ls(data).coefficients.to_numpy(), rtol=1e-12)


def test_arx_regressors_layout():
    y = np.arange(10.0) ** 2
    u = np.column_stack([np.arange(10.0), -np.arange(10.0)])
    factor = np.linspace(1, 2, 10)
    phi, target, rows = arx_regressors(y, u, delay=3, factor=factor)
    assert list(rows) == list(range(3, 10))
    np.testing.assert_array_equal(target, y[3:])
    np.testing.assert_array_equal(phi[:, 0], y[2:9])
    np.testing.assert_array_equal(phi[:, 1], y[1:8])
    np.testing.assert_array_equal(phi[:, 2], u[:7, 0] * factor[3:])
    np.testing.assert_array_equal(phi[:, 3], u[:7, 1] * factor[3:])
    phi1, _, rows1 = arx_regressors(y, [u[:, 0], u[:, 1]], delay=1, na=3)
    assert rows1[0] == 3 and phi1.shape == (7, 5)


def test_line_regressors_use_cos_and_sin_of_previous_theta():
    data = paper_data(n=50, noise=0.1)
    theta = data["theta"].to_numpy()
    for line, f in (("x", np.cos), ("y", np.sin)):
        phi, _, rows = line_regressors(data, line, 8)
        np.testing.assert_allclose(phi[:, 2], data["u1"].to_numpy()[rows - 8] * f(theta[rows - 1]))


# ------------------------------------------------------------------------ dead time
def step_record(model, line, start, n, theta0, seed, level):
    """A step of 10 command units (opposite wheels for theta) with white measurement noise.

    The noise of each output is ``level`` times its answer at the first
    sample after the dead time (``(b1 u1 + b2 u2) f``), so the signal-to-noise
    ratio at the onset is the same for every channel and starting heading.
    """
    rng = np.random.default_rng(seed)
    u1, u2 = np.zeros(n), np.zeros(n)
    u1[start:], u2[start:] = ((-10.0, 10.0) if line == "theta" else (10.0, 10.0))
    data = model.simulate(u1, u2, initial={"theta": theta0})
    first = {}
    for c, f in (("x", np.cos(theta0)), ("y", np.sin(theta0)), ("theta", 1.0)):
        b1, b2 = model.coefficients.loc[["b1", "b2"], c]
        first[c] = abs((b1 * u1[start] + b2 * u2[start]) * f)
    sigma = level * np.array([first[c] for c in OUTPUTS])
    noisy = data[list(OUTPUTS)] + sigma * rng.standard_normal((n, 3))
    return data["t"], data[["u1", "u2"]], noisy


@FAST
@given(delay=st.integers(1, 15), start=st.integers(20, 60), seed=st.integers(0, 10_000),
       line=st.sampled_from(["x", "y", "theta"]), level=st.floats(0.0, 0.4),
       theta0=st.floats(0.3, 1.2))
def test_estimate_delay_within_one_sample(delay, start, seed, line, level, theta0):
    model = PAPER_MODEL.with_changes(delay=delay)
    t, u, y = step_record(model, line, start, start + delay + 60, theta0, seed, level)
    dead_time = estimate_delay(t, u, y[line])
    assert abs(dead_time - delay * model.dt) <= model.dt * (1 + 1e-9)
    if level == 0:
        assert delay_samples(dead_time, model.dt) == delay


@FAST
@given(delay=st.integers(1, 15), seed=st.integers(0, 10_000))
def test_estimate_delay_several_outputs(delay, seed):
    model = PAPER_MODEL.with_changes(delay=delay)
    t, u, y = step_record(model, "x", 30, 30 + delay + 60, 0.8, seed, 0.4)
    assert abs(estimate_delay(t, u["u1"], y) - delay * model.dt) <= model.dt * (1 + 1e-9)


def test_estimate_delay_with_drifting_baseline():
    # the y line of eq. (5) has a1 + a2 = 0.9998: started away from 0 it drifts
    model = PAPER_MODEL.with_changes(delay=8)
    n, start = 150, 60
    u1, u2 = np.zeros(n), np.zeros(n)
    u1[start:] = u2[start:] = 10.0
    data = model.simulate(u1, u2, initial={"y": 3000.0, "theta": 1.0})
    assert data["y"].iloc[start - 1] < 3000.0 - 1.0           # it really drifts
    dead_time = estimate_delay(data["t"], u1, data["y"], drift=True)
    assert delay_samples(dead_time, model.dt) == 8


def test_delay_samples_paper():
    assert delay_samples(paper.DEAD_TIME_S, paper.DT) == paper.DELAY


# ---------------------------------------------------------------------- sampling time
@FAST
@given(f=st.floats(0.5, 4.0), offset=st.floats(-2, 2))
def test_sampling_time_check_on_a_sine(f, offset):
    dt = 1e-3
    t = np.arange(int(20 / f / dt)) * dt
    check = sampling_time_check(np.sin(2 * np.pi * f * t) + offset, dt)
    # autocorrelation cos(2 pi f tau): first minimum at 1/(2f); of the square at 1/(4f)
    assert check.tau_linear == pytest.approx(1 / (2 * f), abs=2 * dt)
    assert check.tau_squared == pytest.approx(1 / (4 * f), abs=2 * dt)
    assert check.tau_m == check.tau_squared
    assert check.T_min == pytest.approx(check.tau_m / 20)
    assert check.T_max == pytest.approx(check.tau_m / 10)
    assert check.accepts(check.tau_m / 15) and not check.accepts(check.tau_m / 5)
    assert check.r_linear[0] == pytest.approx(1.0) and len(check.lags) == len(check.r_squared)


# ------------------------------------------------------------------------- validation
def test_fit_metrics():
    rng = np.random.default_rng(0)
    y = pd.DataFrame({"x": rng.standard_normal(200), "theta": rng.standard_normal(200)})
    perfect = fit_metrics(y, y)
    assert (perfect["rmse"] == 0).all() and np.allclose(perfect["fit_percent"], 100)
    mean = fit_metrics(y, pd.DataFrame({"x": np.full(200, y["x"].mean())}))
    assert mean.loc["x", "fit_percent"] == pytest.approx(0.0, abs=1e-9)
    shifted = fit_metrics(y, y + 0.5)
    assert np.allclose(shifted["rmse"], 0.5)
    gaps = y.copy()
    gaps.iloc[:10] = np.nan
    assert np.allclose(fit_metrics(y, gaps)["rmse"], 0)


def test_validate_on_noiseless_data():
    data = paper_data(n=800)
    table = validate(PAPER_MODEL, data)
    assert list(table.index) == list(OUTPUTS)
    assert list(table.columns) == ["one_step_rmse", "one_step_fit_percent",
                                   "free_run_rmse", "free_run_fit_percent"]
    assert (table[["one_step_rmse", "free_run_rmse"]] < 1e-8).all().all()
    worse = validate(PAPER_MODEL.with_changes(delay=9), data)
    assert (worse["free_run_fit_percent"] < table["free_run_fit_percent"]).all()


def test_residual_correlations():
    rng = np.random.default_rng(4)
    n = 4000
    u = pd.DataFrame({"u1": rng.standard_normal(n), "u2": rng.standard_normal(n)})
    white = rng.standard_normal(n)
    lagged = np.r_[np.zeros(3), u["u1"].to_numpy()[:-3]] + 0.1 * rng.standard_normal(n)
    res = pd.DataFrame({"white": white, "lagged": lagged})
    res.iloc[:5] = np.nan
    out = residual_correlations(res, u, max_lag=10)
    assert out.n == n - 5 and out.band == pytest.approx(1.96 / np.sqrt(n - 5))
    assert out.auto.loc[0].tolist() == pytest.approx([1.0, 1.0])
    assert (out.auto["white"].iloc[1:].abs() < 2 * out.band).all()
    assert out.cross.loc[3, ("lagged", "u1")] > 0.9
    assert (out.cross[("lagged", "u1")].drop(3).abs() < 3 * out.band).all()
    assert (out.cross[("white", "u2")].abs() < 2 * out.band).all()
    auto_frac, cross_frac = out.outside_band()
    assert cross_frac[("lagged", "u1")] > 0


def test_fitted_residuals_are_white_for_els_not_ls():
    u1, u2 = prbs_inputs(4000, 2)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2,
                                        {"x": 0.5, "y": 0.5, "theta": 0.02}, [0.8, 0.3], 2)
    inputs = data[["u1", "u2"]]
    ls = residual_correlations(fit_ls(data).residuals, inputs)
    els = residual_correlations(fit_els(data).residuals, inputs)
    assert (ls.auto.loc[1].abs() > ls.band).all()
    assert (els.auto.loc[1].abs() < els.band * 1.5).all()


# -------------------------------------------------------------------------- bad input
@pytest.fixture
def good():
    return paper_data(n=400, noise=0.1)


@pytest.mark.parametrize("fit", [fit_ls, fit_els])
def test_bad_data(fit, good):
    with pytest.raises(ValueError, match="wrong columns.*missing \\['theta'\\]"):
        fit(good.drop(columns="theta"))
    with pytest.raises(ValueError, match="unexpected \\['z'\\]"):
        fit(good.assign(z=1.0))
    bad = good.copy()
    bad.loc[5, "x"] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        fit(bad)
    bad.loc[5, "x"] = np.inf
    with pytest.raises(ValueError, match="NaN or infinite"):
        fit(bad)
    bad = good.copy()
    bad.loc[100:, "t"] += 0.01
    with pytest.raises(ValueError, match="non-uniform time stamps"):
        fit(bad)
    with pytest.raises(ValueError, match="fewer than the .* the model needs"):
        fit(good.iloc[:12], delay=8)
    with pytest.raises(ValueError, match="not smaller than the data"):
        fit(good.iloc[:8], delay=8)
    with pytest.raises(ValueError, match="delay must be a whole number"):
        fit(good, delay=0)


@pytest.mark.parametrize("fit", [fit_ls, fit_els])
def test_inputs_that_do_not_excite_the_model(fit, good):
    same = good.assign(u2=good["u1"])
    with pytest.raises(ValueError,
                       match="x line are rank-deficient.*u1.*u2.*linearly dependent.*prbs"):
        fit(same)
    with pytest.raises(ValueError, match="rank-deficient.*identically zero.*prbs"):
        fit(good.assign(u2=0.0))
    with pytest.raises(ValueError, match="rank-deficient.*excite both inputs"):
        fit(good.assign(u1=3.0, u2=-2.0))


def test_bad_els_settings_and_horizon(good):
    with pytest.raises(ValueError, match="iterations must be a whole number >= 0"):
        fit_els(good, iterations=-1)
    with pytest.raises(ValueError, match="noise_order must be a whole number >= 1"):
        fit_els(good, noise_order=0)
    model = fit_ls(good)
    with pytest.raises(ValueError, match="horizon must be a whole number of steps >= 1"):
        model.predict(good, 0)
    with pytest.raises(ValueError, match="line must be one of"):
        line_regressors(good, "z")
    with pytest.raises(ValueError, match="inputs must have one row per sample"):
        arx_regressors(np.zeros(10), np.zeros((9, 2)), delay=2)


def test_bad_delay_inputs():
    t = np.arange(100) * 0.027
    y = np.r_[np.zeros(50), np.arange(50.0)]
    u = np.r_[np.zeros(40), np.ones(60)]
    assert estimate_delay(t, u, y) == pytest.approx(11 * 0.027)
    with pytest.raises(ValueError, match="u never changes"):
        estimate_delay(t, np.ones(100), y)
    with pytest.raises(ValueError, match="too few pre-step samples"):
        estimate_delay(t, np.r_[0.0, np.ones(99)], y)
    with pytest.raises(ValueError, match="never leaves its pre-step band"):
        estimate_delay(t, u, np.zeros(100))
    with pytest.raises(ValueError, match="NaN or inf"):
        estimate_delay(t, u, np.r_[np.nan, y[1:]])
    with pytest.raises(ValueError, match="not uniformly spaced"):
        estimate_delay(t ** 2, u, y)
    with pytest.raises(ValueError, match="same number of samples"):
        estimate_delay(t, u[:-1], y)
    with pytest.raises(ValueError, match="dead_time must be"):
        delay_samples(-0.1, 0.027)
    with pytest.raises(ValueError, match="dt must be"):
        delay_samples(0.2, 0.0)


def test_bad_sampling_and_validation_inputs(good):
    with pytest.raises(ValueError, match="y is constant"):
        sampling_time_check(np.full(100, 3.0), 1e-3)
    with pytest.raises(ValueError, match="dt_fast must be"):
        sampling_time_check(np.arange(100.0), -1)
    with pytest.raises(ValueError, match="neither autocorrelation has a minimum within 10 lags"):
        sampling_time_check(np.sin(2 * np.pi * np.arange(4000) * 1e-3), 1e-3, max_lag=10)
    with pytest.raises(ValueError, match="share no output column"):
        fit_metrics(good[["x"]], good[["y"]])
    with pytest.raises(ValueError, match="model must be a RobotModel"):
        validate("eq5", good)
    with pytest.raises(ValueError, match="max_lag"):
        residual_correlations(np.zeros(10), np.zeros(10), max_lag=20)
