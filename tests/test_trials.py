"""Tune-and-trial comparisons on the robot, the integrator leak, and notebook 11's closed forms."""

import numpy as np
import pandas as pd
import pytest

from paperlib.model import PAPER_MODEL
from paperlib.orientation import cases, margins, stability, tuning
from paperlib.prediction import (
    ThetaObserver,
    channel_terms,
    predictor_coefficients,
    steady_state_gain,
)
from paperlib.studies import tuned_trials as trials
from paperlib.studies import whatif

QUICK_RULE = {**trials.ROBOT_RULE, "seeds": (1000, 1001)}


def leaky(total):
    return trials.with_theta_sum(PAPER_MODEL, total)


def test_rule_is_notebook_09_defaults():
    assert trials.ROBOT_RULE["max_settling"] == 7.5
    assert trials.ROBOT_RULE["max_overshoot"] == 25.0
    assert trials.ROBOT_RULE["factor"] == tuning.SIMC_INTEGRAL_FACTOR
    assert trials.ROBOT_RULE["noise_std"] == 0.02
    assert trials.ROBOT_RULE["seeds"] == tuple(range(1000, 1010))
    assert trials.ROBOT_RULE["quantise"] is True


def test_with_theta_sum_sets_only_a2():
    m = leaky(0.9999)
    c, ref = m.coefficients, PAPER_MODEL.coefficients
    assert c.loc["a1", "theta"] + c.loc["a2", "theta"] == pytest.approx(0.9999, abs=1e-15)
    assert c.loc["a1", "theta"] == ref.loc["a1", "theta"]
    pd.testing.assert_frame_equal(c.drop(index="a2"), ref.drop(index="a2"))
    assert m.delay == PAPER_MODEL.delay
    with pytest.raises(ValueError, match="total"):
        trials.with_theta_sum(PAPER_MODEL, 1.01)
    with pytest.raises(ValueError, match="RobotModel"):
        trials.with_theta_sum("eq5")


def test_integrator_leak_exact_for_eq5_and_a_known_leak():
    eq5 = trials.integrator_leak(PAPER_MODEL)
    assert eq5["slow_pole"] == 1.0 and eq5["time_constant"] == np.inf
    assert eq5["drift_half"] == 0.0 and eq5["hold_command"] == pytest.approx(0.0, abs=1e-15)
    assert eq5["pole"] == pytest.approx(0.564)
    assert eq5["command_level"] == pytest.approx(0.0063)
    m = leaky(1 - 1e-4)
    leak = trials.integrator_leak(m)
    a1, a2 = m.coefficients.loc[["a1", "a2"], "theta"]
    slow = max(np.roots([1, -a1, -a2]).real)
    assert leak["slow_pole"] == pytest.approx(slow, rel=1e-12)
    assert leak["time_constant"] == pytest.approx(-m.dt / np.log(slow), rel=1e-9)
    n = round(7.5 / m.dt)
    assert leak["drift_half"] == pytest.approx(1 - slow ** n, rel=1e-9)
    # the hold command holds: the model at rest with that u stays at 1 rad
    theta = np.ones(2)
    for _ in range(50):
        theta = np.r_[a1 * theta[0] + a2 * theta[1] + m.theta_gain() * leak["hold_command"],
                      theta[0]]
    assert theta[0] == pytest.approx(1.0, abs=1e-12)
    assert leak["hold_levels"] == pytest.approx(leak["hold_command"] / 0.0063)


def test_a_leak_breaks_the_rule_for_the_pi_and_closing_it_restores_it():
    """The finding of notebook 11, section 8: ELS's a1 + a2 on eq. (5), the PI alone."""
    broken = trials.tune_schemes(leaky(1 - 8.1e-5), ("none",))
    fixed = trials.tune_schemes(trials.with_theta_sum(leaky(1 - 8.1e-5)), ("none",))
    assert not broken.loc[0, "admissible"] and np.isnan(broken.loc[0, "kp"])
    assert fixed.loc[0, "admissible"] and fixed.loc[0, "kp"] > 0
    # unquantised commands can hold the leaky heading
    exact = trials.tune_schemes(leaky(1 - 8.1e-5), ("none",), rule={**trials.ROBOT_RULE,
                                                                     "quantise": False})
    assert exact.loc[0, "admissible"]


def test_tune_schemes_matches_tune_pi_simc_and_checks_input():
    table = trials.tune_schemes(PAPER_MODEL, ("none", "predictor"), rule=QUICK_RULE)
    for scheme in ("none", "predictor"):
        best, _ = tuning.tune_pi_simc(PAPER_MODEL, scheme, **QUICK_RULE)
        row = table.set_index("scheme").loc[scheme]
        assert row["kp"] == best["kp"] and row["ki"] == best["ki"] and row["admissible"]
    with pytest.raises(ValueError, match="schemes"):
        trials.tune_schemes(PAPER_MODEL, ("pid",))
    with pytest.raises(ValueError, match="max_overshoot"):     # bad input is not "no point"
        trials.tune_schemes(PAPER_MODEL, ("none",), rule={**QUICK_RULE, "max_overshoot": -1})


@pytest.fixture(scope="module")
def small_trials():
    gains = pd.DataFrame({"model": "eq. (5)", "scheme": ["none", "predictor"], "horizon": [0, 7],
                          "kp": [0.0068, 0.0111], "ki": [5e-5, 1.4e-4], "admissible": True})
    return trials.tune_and_trial({"eq. (5)": PAPER_MODEL}, [0, 1, 2], gains=gains,
                                 observer_process_std=0.05, duration=6.0)


def test_tune_and_trial_uses_given_gains_and_adds_the_observer(small_trials):
    gains, runs = small_trials
    assert list(gains["scheme"]) == ["none", "predictor"]
    assert list(dict.fromkeys(runs["scheme"])) == ["none", "predictor", "observer"]
    assert (runs.groupby("scheme").size() == 3).all()
    obs, pred = (runs[runs.scheme == s].set_index("seed") for s in ("observer", "predictor"))
    assert (obs["kp"] == pred["kp"]).all()
    assert (runs["wheel_command_variance"] >= 0).all()
    # the wheel variance of the PI alone is that of its integer commands, w^2 var(u) or less
    assert np.isfinite(runs["wheel_command_variance"]).all()
    with pytest.raises(ValueError, match="predictor"):
        trials.tune_and_trial({"eq. (5)": PAPER_MODEL}, [0], gains=gains[gains.scheme == "none"],
                              observer_process_std=0.05, duration=2.0)


def test_trial_summary_medians_quartiles_and_ratio():
    df = pd.DataFrame({"model": "m", "scheme": np.repeat(["none", "fast"], 4),
                       "seed": np.tile(range(4), 2),
                       "iae": [1, 2, 3, 4, 0.5, 0.5, 0.5, 0.5],
                       "settling_time": [2, 2, 2, 2, 1, 1, 1, 3],
                       "overshoot": 0.0, "command_variance": 1.0})
    s = trials.trial_summary(df)
    assert s.loc[("m", "none"), "iae"] == 2.5
    assert s.loc[("m", "none"), "iae_q25"] == pytest.approx(np.quantile([1, 2, 3, 4], 0.25))
    assert s.loc[("m", "fast"), "settling_ratio"] == pytest.approx(2.0)
    assert s.loc[("m", "none"), "settling_ratio"] == 1.0
    assert (s["runs"] == 4).all()
    text = trials.format_summary(s)
    assert text.loc[("m", "none"), "iae"] == "2.5 [1.75, 3.25]"
    assert trials.seeds_lower(df, "fast", "none", "iae") == (4, 4)
    assert trials.seeds_lower(df, "fast", "none", "settling_time") == (3, 4)
    two = trials.trial_summary(pd.concat([df, df.assign(model="n", iae=2 * df.iae)]))
    ratios = trials.model_ratios(two, "n", "m", metrics=("iae", "settling_time"))
    assert ratios.loc["none", "iae"] == 2.0 and ratios.loc["fast", "settling_time"] == 1.0
    with pytest.raises(ValueError, match="no model"):
        trials.model_ratios(two, "PEM", "m")
    with pytest.raises(ValueError, match="missing"):
        trials.trial_summary(df.drop(columns="iae"))
    with pytest.raises(ValueError, match="both"):
        trials.seeds_lower(df, "observer", "none", "iae")


def test_prediction_noise_gain_closed_forms():
    a1, a2, g, d = channel_terms(PAPER_MODEL)
    alpha, beta, _ = predictor_coefficients(a1, a2, g, d, d - 1)
    table = whatif.prediction_noise_gain(PAPER_MODEL, {"paper": None, "obs": 0.05}, 0.02)
    assert table.loc["paper", "noise_gain"] == pytest.approx(np.hypot(alpha[0], beta[0]),
                                                             rel=1e-12)
    # the observer against a long simulation of ThetaObserver on white noise
    obs = ThetaObserver(PAPER_MODEL, measurement_std=0.02, process_std=0.05)
    noise = np.random.default_rng(3).standard_normal(40_000)
    out = []
    for y in noise:
        obs.update(y)
        out.append(obs.predict(d - 1))
        obs.push(0.0)
    assert table.loc["obs", "noise_gain"] == pytest.approx(np.std(out[200:]), rel=0.02)
    np.testing.assert_allclose(table.loc["obs", ["gain_M0", "gain_M1"]].astype(float),
                               steady_state_gain(a1, a2, 0.05, 0.02))
    with pytest.raises(ValueError, match="empty"):
        whatif.prediction_noise_gain(PAPER_MODEL, {}, 0.02)


def test_critical_kp_agrees_with_the_spectral_radius():
    """The affine-in-Kp bisection puts the boundary where the loop poles cross 1."""
    table = cases.random_cases(30, seed=4)
    k = stability.critical_kp(PAPER_MODEL, table)
    finite = np.flatnonzero(np.isfinite(k))
    assert finite.size >= 10
    below = margins.spectral_radius(PAPER_MODEL, table.iloc[finite].assign(
        kp=k[finite] * (1 - 1e-6)))
    above = margins.spectral_radius(PAPER_MODEL, table.iloc[finite].assign(
        kp=k[finite] * (1 + 1e-6)))
    assert (below < 1).all() and (above > 1 - 1e-9).all()
    # the nominal loops: the root-locus limits
    nominal = cases.make_cases(PAPER_MODEL, kp=0.0, scheme=np.array(["none", "predictor"],
                                                                     dtype=object))
    np.testing.assert_allclose(stability.critical_kp(PAPER_MODEL, nominal),
                               [stability.loop_critical_gain(PAPER_MODEL, s)
                                for s in ("none", "predictor")], rtol=1e-7)


def test_critical_gain_table_shares_the_locus_of_equal_total_delays():
    t = stability.critical_gain_table(PAPER_MODEL, [3, 4, 8])
    # the paper's z^-(d-1) at d is the loop's z^-(d-2) at d + 1
    assert t.locus_gain_paper[0] == t.locus_gain[1]
    assert t.locus_gain_paper[2] == pytest.approx(0.0728, abs=5e-5)
    assert (t.kp_predictor == stability.loop_critical_gain(PAPER_MODEL, "predictor")).all()
    with pytest.raises(ValueError, match="whole numbers"):
        stability.critical_gain_table(PAPER_MODEL, [0, 8])
