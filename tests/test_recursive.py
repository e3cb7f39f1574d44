"""Tests of paperlib.identify.recursive: RLS against LS, a textbook recursion, wind-up, RELS."""

import numpy as np
import pandas as pd
import pytest
from conftest import prbs_inputs, simulate_with_equation_noise

from paperlib.datasets import load
from paperlib.identify import (
    RecursiveFit,
    fit_els,
    fit_ls,
    fit_rels,
    fit_rls,
    line_regressors,
)
from paperlib.model import COEFFICIENT_NAMES, OUTPUTS, PAPER_MODEL


@pytest.fixture(scope="module")
def record():
    return load("prbs_identification")


@pytest.fixture(scope="module")
def rls(record):
    return fit_rls(record)


def textbook_rls(phi, y, lam, p0, theta0):
    """Ljung and Söderström (1983), eq. (2.19), one line, original regressors, no tricks."""
    theta, cov = np.array(theta0, dtype=float), np.array(p0, dtype=float)
    history, errors = [], []
    for x, target in zip(phi, y, strict=True):
        e = target - x @ theta
        k = cov @ x / (lam + x @ cov @ x)
        theta = theta + k * e
        cov = (cov - np.outer(k, x @ cov)) / lam
        history.append(theta)
        errors.append(e)
    return np.array(history), np.array(errors), cov


def test_rls_at_forgetting_one_equals_least_squares(record, rls):
    ls = fit_ls(record)
    diff = (rls.coefficients - ls.coefficients).abs().to_numpy().max()
    assert diff < 1e-6, diff                       # measured about 1.5e-10 (prior weight 1e-8)
    # stderr: final P scaled by the variance of the a-posteriori residuals
    np.testing.assert_allclose(rls.stderr.to_numpy(), ls.stderr.to_numpy(), rtol=0.02)


def test_a_weaker_prior_moves_rls_towards_least_squares(record):
    """The gap to least squares is the prior's weight 1/c: 100x weaker, 10x+ smaller gap."""
    ls = fit_ls(record).coefficients
    scale = 1.0 / np.mean(line_regressors(record, "theta")[0] ** 2)
    gaps = [(fit_rls(record, initial_covariance=c * scale).coefficients - ls)["theta"].abs().max()
            for c in (1e2, 1e4)]
    assert gaps[1] < gaps[0] / 10


def test_result_layout(record, rls):
    assert isinstance(rls, RecursiveFit)
    assert list(rls.coefficients.index) == list(COEFFICIENT_NAMES)
    assert list(rls.coefficients.columns) == list(OUTPUTS)
    n = len(record) - max(2, rls.delay)
    assert rls.trajectory.shape == (n, 12) and rls.errors.shape == (n, 3)
    assert rls.trajectory.index.name == "t"
    np.testing.assert_array_equal(rls.trajectory.index, record["t"].to_numpy()[-n:])
    assert rls.trajectory.columns.names == ["line", "coefficient"]
    last = rls.trajectory.iloc[-1].unstack("line")
    np.testing.assert_allclose(last.loc[list(COEFFICIENT_NAMES), list(OUTPUTS)],
                               rls.coefficients, rtol=0, atol=0)
    assert rls.covariance.shape == (3, 4, 4)
    assert rls.trace is None                       # no wind-up possible at lambda = 1
    model = rls.to_model()
    assert model.method == "rls"
    np.testing.assert_array_equal(model.coefficients, rls.coefficients)


@pytest.mark.parametrize("forgetting", [1.0, 0.99])
def test_against_an_independent_textbook_recursion(record, forgetting):
    """Same prior in the original basis; the package recursion runs in the velocity basis."""
    p0 = 10.0
    fit = fit_rls(record, forgetting=forgetting, initial_covariance=p0)
    for line in OUTPUTS:
        phi, y, _ = line_regressors(record, line)
        history, errors, cov = textbook_rls(phi, y, forgetting, p0 * np.eye(4), np.zeros(4))
        traj = fit.trajectory[line].to_numpy()
        np.testing.assert_allclose(traj, history, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(fit.errors[line], errors, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(fit.covariance[OUTPUTS.index(line)], cov, rtol=1e-6,
                                   atol=1e-12)


def _stops_exciting(record):
    data = record.copy()
    data.loc[len(data) // 2:, ["u1", "u2"]] = 0.0
    return data


def test_constant_trace_prevents_covariance_windup(record):
    data = _stops_exciting(record)
    free = fit_rls(data, forgetting=0.98)
    fixed = fit_rls(data, forgetting=0.98, windup="constant_trace")
    mid = free.trace.index[free.trace.index < data["t"].iloc[len(data) // 2]][-1]
    excited = free.trace.loc[mid]
    np.testing.assert_allclose(fixed.trace.loc[mid], excited)    # identical while excited
    growth_free = free.trace.iloc[-1] / excited
    growth_fixed = fixed.trace.max() / excited
    assert (growth_free > 1e10).all(), growth_free              # measured ~1e12-1e14
    assert (growth_fixed < 100).all(), growth_fixed            # measured 5-12: bounded
    assert (fixed.trace.to_numpy() <= np.asarray(fixed.info["trace_limit"]) * (1 + 1e-12)).all()
    assert np.isfinite(fixed.coefficients.to_numpy()).all()
    eig = np.linalg.eigvalsh(fixed.covariance)
    assert (eig > 0).all()


def test_batched_records_equal_one_at_a_time(record):
    other = record.copy()
    other["theta"] = other["theta"] + 0.01 * np.random.default_rng(1).standard_normal(len(other))
    both = fit_rls([record, other], forgetting=0.995, windup="constant_trace")
    for data, fit in zip([record, other], both, strict=True):
        alone = fit_rls(data, forgetting=0.995, windup="constant_trace")
        pd.testing.assert_frame_equal(fit.trajectory, alone.trajectory)
        pd.testing.assert_frame_equal(fit.errors, alone.errors)


def test_rels_recovers_a_moving_average_noise_model():
    u1, u2 = prbs_inputs(20_000, 3)
    ma = [-0.5, 0.2]
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2, {"x": 0.3, "y": 0.3, "theta": 0.003},
                                        ma, seed=4)
    fit = fit_rels(data)
    assert fit.method == "rels" and list(fit.noise.index) == ["c1", "c2"]
    assert fit.trajectory.shape[1] == 18 and fit.covariance.shape == (3, 6, 6)
    np.testing.assert_allclose(fit.noise.to_numpy(), np.array([ma] * 3).T, atol=0.05)
    np.testing.assert_allclose(fit.coefficients, PAPER_MODEL.coefficients, atol=0.02, rtol=0.05)
    batch = fit_els(data)
    np.testing.assert_allclose(fit.coefficients, batch.coefficients, atol=0.02, rtol=0.05)


@pytest.mark.parametrize("kwargs, match", [
    (dict(forgetting=0.0), "forgetting"),
    (dict(forgetting=1.5), "forgetting"),
    (dict(forgetting=True), "forgetting"),
    (dict(initial_covariance=-1.0), "initial_covariance"),
    (dict(initial_covariance=np.eye(3)), "shape"),
    (dict(initial_covariance=-np.eye(4)), "positive definite"),
    (dict(initial_estimate=np.zeros(5)), "initial_estimate"),
    (dict(windup="dead_zone"), "windup"),
    (dict(trace_limit=1.0), "trace_limit"),
    (dict(windup="constant_trace", trace_limit=-1.0), "trace_limit"),
    (dict(delay=0), "delay"),
])
def test_clear_errors(record, kwargs, match):
    with pytest.raises(ValueError, match=match):
        fit_rls(record, **kwargs)


def test_clear_errors_on_data(record):
    with pytest.raises(ValueError, match="samples"):
        fit_rls(record.iloc[:12])
    with pytest.raises(ValueError):
        fit_rls(record.drop(columns="u1"))
    with pytest.raises(ValueError, match="same length"):
        fit_rls([record, record.iloc[:1000]])
    with pytest.raises(ValueError, match="DataFrame"):
        fit_rls([record, "not a record"])
    with pytest.raises(ValueError, match="noise_order"):
        fit_rels(record, noise_order=0)
