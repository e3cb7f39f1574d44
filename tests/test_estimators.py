"""IV, PEM, the Ljung-Box test, the ELS convergence margin and structure selection."""

import numpy as np
import pandas as pd
import pytest
from conftest import prbs_inputs, simulate_with_equation_noise
from scipy import signal, stats
from scipy.optimize import least_squares

from paperlib import studies
from paperlib.datasets import load
from paperlib.identify import (
    delay_scan,
    fit_arx_line,
    fit_els,
    fit_iv,
    fit_ls,
    fit_pem,
    ljung_box,
    reflect_into_unit_circle,
    spr_margin,
    structure_scan,
)
from paperlib.identify.common import prepare_fit
from paperlib.identify.pem import DECREMENT_TOL, MAX_RESTARTS, _ArmaxLine, _OutputErrorLine
from paperlib.identify.regressors import line_regressors
from paperlib.model import OUTPUTS, PAPER_MODEL
from paperlib.robot import DEFAULT_PARAMS

TRUE = PAPER_MODEL.coefficients


def output_error_data(seed, n=3600):
    """Eq. (5) seen through the camera: 0.35 px noise then whole pixels, 0.02 rad on theta."""
    u1, u2 = prbs_inputs(n, seed, hold=3)
    clean = PAPER_MODEL.simulate(u1, u2, initial={"x": 240.0, "y": 180.0, "theta": 0.0})
    rng = np.random.default_rng(100 + seed)
    data = clean.copy()
    data["x"] = np.round(clean["x"] + 0.35 * rng.standard_normal(n))
    data["y"] = np.round(clean["y"] + 0.35 * rng.standard_normal(n))
    data["theta"] = clean["theta"] + 0.02 * rng.standard_normal(n)
    return data


@pytest.fixture(scope="module")
def oe_fits():
    out = []
    for seed in range(3):
        data = output_error_data(seed)
        out.append((fit_pem(data), fit_els(data), fit_iv(data)))
    return out


def test_pem_gets_the_heading_pole_within_0002_and_beats_els_on_output_error_data(oe_fits):
    for pem, els, _ in oe_fits:
        pem_err = abs(pem.coefficients.loc["a1", "theta"] - TRUE.loc["a1", "theta"])
        els_err = abs(els.coefficients.loc["a1", "theta"] - TRUE.loc["a1", "theta"])
        assert pem_err < 0.002
        assert pem_err < els_err
        # every coefficient of the heading line, and the largest error of each position line
        assert (pem.coefficients - TRUE).abs().max()["theta"] < \
            (els.coefficients - TRUE).abs().max()["theta"]
        assert all(pem.info["converged"].values())


def test_iv_gets_the_heading_pole_within_001_on_output_error_data(oe_fits):
    for _, _, iv in oe_fits:
        assert abs(iv.coefficients.loc["a1", "theta"] - TRUE.loc["a1", "theta"]) < 0.01
        assert iv.method == "iv" and "auxiliary model" in iv.info["variant"]


def test_pem_standard_errors_cover_the_truth(oe_fits):
    z = [(pem.coefficients.loc["a1", "theta"] - TRUE.loc["a1", "theta"])
         / pem.stderr.loc["a1", "theta"] for pem, _, _ in oe_fits]
    assert np.all(np.abs(z) < 4)


def test_pem_recovers_a_known_moving_average_noise_model():
    u1, u2 = prbs_inputs(6000, 5, hold=2)
    ma = (0.6, 0.25)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2,
                                        {"x": 0.3, "y": 0.3, "theta": 0.002}, ma, seed=9)
    pem = fit_pem(data, noise_order=2)
    for line in OUTPUTS:
        np.testing.assert_allclose(pem.noise[line].to_numpy(), ma, atol=0.05)
        z = (pem.coefficients[line] - TRUE[line]) / pem.stderr[line]
        assert np.all(np.abs(z) < 4), z
    assert np.all(np.abs(pem.info["noise_roots"]["x"]) < 1)


@pytest.mark.parametrize("fit", [lambda d: fit_pem(d), lambda d: fit_pem(d, noise="oe"),
                                 lambda d: fit_iv(d)], ids=["pem-armax", "pem-oe", "iv"])
def test_exact_recovery_on_noiseless_data(fit):
    u1, u2 = prbs_inputs(1500, 2)
    data = PAPER_MODEL.simulate(u1, u2)
    np.testing.assert_allclose(fit(data).coefficients, TRUE, atol=1e-7)


def test_output_error_fit_recovers_the_model_from_output_noise():
    data = output_error_data(4)
    oe = fit_pem(data, noise="oe")
    assert abs(oe.coefficients.loc["a1", "theta"] - TRUE.loc["a1", "theta"]) < 0.003
    assert oe.noise is None and oe.method == "pem-oe"


def tight_restart_decrease(data, model, noise):
    """Per line: how much a tight restart from the fit lowers its cost, relative.

    :func:`scipy.optimize.least_squares` (``trf``, tolerances 1e-15, the module's
    Jacobian) on the prediction errors with ``C`` as it is where ``C`` is strictly
    stable and ``inf`` elsewhere (``trf`` then shortens its step).
    """
    q = len(model.noise) if noise == "armax" else 0
    clean, delay, _ = prepare_fit(data, model.delay, 4 + q)
    out = {}
    for line in OUTPUTS:
        phi, target, _ = line_regressors(clean, line, delay, validated=True)
        prob = (_ArmaxLine if q else _OutputErrorLine)(phi, target, q)
        x = prob.start(model.coefficients[line].to_numpy(),
                       model.noise[line].to_numpy() if q else [])

        def stable_only(x, prob=prob):
            if prob.q and np.any(np.abs(np.roots(np.r_[1.0, x[prob.p:]])) >= 1.0):
                return np.full(len(prob.target), np.inf)
            return prob.residual(x)

        cost = 0.5 * float(prob.residual(x) @ prob.residual(x))
        sol = least_squares(stable_only, x, jac=prob.jacobian, method="trf", x_scale="jac",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
        out[line] = (cost - sol.cost) / cost
    return out


def check_pem_info(model):
    """The optimality ``info`` of a converged fit_pem: every line at its minimum, and said so."""
    info = model.info
    for line in OUTPUTS:
        assert info["converged"][line], (line, info["message"][line], info["decrement"][line])
        assert info["decrement"][line] <= DECREMENT_TOL
        assert np.isfinite(info["grad_norm"][line]) and info["grad_norm"][line] >= 0
        eps = model.residuals[line].dropna().to_numpy()
        assert info["cost"][line] == pytest.approx(0.5 * eps @ eps, rel=1e-12)
        assert 0 <= info["restarts"][line] <= MAX_RESTARTS
        assert info["status"][line] > 0 and isinstance(info["message"][line], str)


@pytest.mark.parametrize("noise", ["armax", "oe"])
def test_pem_stops_at_the_minimum_on_the_shipped_record(noise):
    # the ARMAX theta line used to stop on xtol at cost 3.7349 (gradient 140 on a1),
    # 1.2 % above its minimum 3.6884, and say it had converged
    data = load("prbs_identification")
    model = fit_pem(data, noise=noise)
    check_pem_info(model)
    for line, decrease in tight_restart_decrease(data, model, noise).items():
        assert decrease < 1e-6, (line, decrease)
    if noise == "armax":
        roots = np.abs(model.info["noise_roots"]["theta"])
        assert 0.98 < roots.max() < 1.0           # near the circle, strictly inside


@pytest.mark.parametrize("n, seed", [(3600, 1), (1500, 0)])
def test_pem_stops_at_the_minimum_when_the_noise_model_nears_the_unit_circle(n, seed):
    # C = 1 - 0.99 q^-1: the fitted C has a root at 0.99 or so, which the solver must
    # approach without stepping over the circle
    u1, u2 = prbs_inputs(n, seed, hold=2)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2,
                                        {"x": 0.3, "y": 0.3, "theta": 0.003}, (-0.99,), seed)
    model = fit_pem(data, noise_order=2)
    check_pem_info(model)
    for line, decrease in tight_restart_decrease(data, model, "armax").items():
        assert decrease < 1e-6, (line, decrease)
    for line in OUTPUTS:
        roots = np.abs(model.info["noise_roots"][line])
        assert np.all(roots < 1.0) and roots.max() > 0.96, (line, roots)


def test_pem_says_when_its_minimum_lies_on_the_unit_circle():
    # on this record the cost of the x line falls all the way to a root of C on the
    # circle: no stable C is a minimum, so the fit must not say it converged
    u1, u2 = prbs_inputs(1500, 2, hold=2)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2,
                                        {"x": 0.3, "y": 0.3, "theta": 0.003}, (-0.99,), 2)
    model = fit_pem(data, noise_order=2)
    assert not model.info["converged"]["x"]
    assert model.info["decrement"]["x"] > DECREMENT_TOL
    assert 0 < model.info["restarts"]["x"] <= MAX_RESTARTS
    assert np.all(np.abs(model.info["noise_roots"]["x"]) < 1.0)
    assert model.info["converged"]["theta"]


@pytest.mark.parametrize("noise", ["armax", "oe"])
def test_pem_out_of_evaluations_is_not_converged(noise):
    model = fit_pem(load("prbs_identification"), noise=noise, max_nfev=2)
    for line in OUTPUTS:
        assert not model.info["converged"][line]
        assert model.info["nfev"][line] <= 2 and model.info["status"][line] == 0
        assert model.info["decrement"][line] > DECREMENT_TOL


def test_reflection_keeps_the_spectrum_and_moves_roots_inside():
    c = np.array([1.0, -2.5, 1.0])                        # roots 2 and 0.5
    r = reflect_into_unit_circle(c)
    assert np.all(np.abs(np.roots(r)) <= 1 + 1e-12)
    w = np.linspace(0, np.pi, 64)
    _, h1 = signal.freqz(c, worN=w)
    _, h2 = signal.freqz(r, worN=w)
    ratio = np.abs(h1) / np.abs(h2)                       # constant: the same shape
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-10)


def test_ljung_box_matches_the_formula_and_its_chi2_reference():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(500)
    table = ljung_box(pd.DataFrame({"e": x}), lags=10)
    xc = x - x.mean()
    r = np.array([xc[k:] @ xc[:len(xc) - k] for k in range(11)]) / (xc @ xc)
    n = len(x)
    q = n * (n + 2) * np.sum(r[1:] ** 2 / (n - np.arange(1, 11)))
    assert table.loc["e", "statistic"] == pytest.approx(q, rel=1e-10)
    assert table.loc["e", "p_value"] == pytest.approx(stats.chi2.sf(q, 10), rel=1e-10)
    # white noise: the test rejects about 5 % of the time; an AR(1) is always rejected
    white = np.array([ljung_box(rng.standard_normal(400), lags=10).iloc[0]["p_value"]
                      for _ in range(300)])
    assert 0.02 < np.mean(white < 0.05) < 0.09
    ar = signal.lfilter([1.0], [1.0, -0.5], rng.standard_normal(400))
    assert ljung_box(ar, lags=10).iloc[0]["p_value"] < 1e-6


def test_spr_margin_has_the_closed_form_of_a_first_order_noise_model():
    # Re 1/(1 + c e^-jw) has its minimum 1/(1 + |c|): at w = 0 for c > 0, at w = pi for c < 0
    noise = pd.DataFrame({"a": [0.9], "b": [-0.5]}, index=["c1"])
    margin = spr_margin(noise)
    assert margin.loc["a", "margin"] == pytest.approx(1 / 1.9 - 0.5, abs=1e-6)
    assert margin.loc["b", "margin"] == pytest.approx(1 / 1.5 - 0.5, abs=1e-6)
    assert margin.loc["a", "omega"] == 0.0 and margin.loc["b", "omega"] == pytest.approx(np.pi)


def test_delay_scan_finds_the_true_delay_of_generated_data():
    for true_delay in (5, 11):
        model = PAPER_MODEL.with_changes(delay=true_delay)
        u1, u2 = prbs_inputs(2000, true_delay, hold=2)
        data = simulate_with_equation_noise(model, u1, u2, {"x": 0.2, "y": 0.2, "theta": 0.002},
                                            (), seed=true_delay)
        table = delay_scan(data, range(3, 14))
        assert table.attrs["suggested"] == true_delay
        assert {"aic", "bic", "fpe"} <= set(table.columns)


def test_structure_scan_prefers_the_true_structure_by_bic():
    u1, u2 = prbs_inputs(3000, 7, hold=2)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2, {"x": 0.2, "y": 0.2, "theta": 0.002},
                                        (), seed=1)
    table = structure_scan(data, validation=data)
    for line in OUTPUTS:
        assert table.loc[line]["bic"].idxmin() == (2, 1)


def test_fit_arx_line_with_eq4_structure_equals_fit_ls():
    u1, u2 = prbs_inputs(800, 3)
    data = simulate_with_equation_noise(PAPER_MODEL, u1, u2, {"x": 0.3, "y": 0.3, "theta": 0.003},
                                        (0.5,), seed=2)
    ls = fit_ls(data)
    for line in OUTPUTS:
        beta, _ = fit_arx_line(data, line, na=2, nb=1)
        np.testing.assert_allclose(beta.to_numpy(), ls.coefficients[line].to_numpy(), atol=1e-9)


# --------------------------------------------------------------------------- bad inputs
def test_bad_inputs_are_refused_with_a_clear_message():
    u1, u2 = prbs_inputs(600, 1)
    data = PAPER_MODEL.simulate(u1, u2)
    with pytest.raises(ValueError, match="noise must be one of"):
        fit_pem(data, noise="bj")
    with pytest.raises(ValueError, match="noise_order"):
        fit_pem(data, noise_order=0)
    with pytest.raises(ValueError, match="passes"):
        fit_iv(data, passes=0)
    bad = data.copy()
    bad.loc[10, "x"] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_pem(bad)
    flat = data.assign(u2=0.0)
    for fit in (fit_pem, fit_iv):
        with pytest.raises(ValueError, match="excite"):
            fit(flat)
    with pytest.raises(ValueError, match="delay"):
        fit_pem(data.iloc[:6], delay=8)
    with pytest.raises(ValueError, match="empty"):
        delay_scan(data, [])
    with pytest.raises(ValueError, match="method"):
        delay_scan(data, [8], method="magic")
    with pytest.raises(ValueError, match="lags"):
        ljung_box(np.ones(10) * np.arange(10), lags=20)
    with pytest.raises(ValueError, match="DataFrame"):
        spr_margin([0.5])
    with pytest.raises(ValueError, match="na"):
        fit_arx_line(data, "x", na=0)


# ------------------------------------------------------------------ studies on the robot
def test_camera_view_is_the_robot_camera_applied_to_a_perfect_record():
    record = studies.noise_free_record(n=300)
    quiet = DEFAULT_PARAMS.with_changes(position_noise_px=0.0, heading_noise_rad=0.0)
    seen = studies.camera_view(record, seed=0, params=quiet)
    np.testing.assert_array_equal(seen["x"], np.round(record["x"]))
    np.testing.assert_array_equal(seen["theta"], record["theta"])
    noisy = studies.camera_view(record, seed=0)
    assert np.all(noisy["x"] == np.round(noisy["x"]))
    assert 0.01 < np.std(noisy["theta"] - record["theta"]) < 0.03


def test_the_perfect_camera_sees_the_shipped_motion():
    from paperlib import datasets
    shipped = datasets.load("prbs_identification")
    record = studies.noise_free_record()
    # same inputs, same physics: they differ only by the camera (0.35 px, whole px, 0.02 rad)
    np.testing.assert_array_equal(record["u1"], shipped["u1"])
    assert np.abs(record["x"] - shipped["x"]).max() < 3
    assert np.std(record["theta"] - shipped["theta"]) == pytest.approx(0.02, rel=0.1)
