"""Batched closed loops agree with the one-case runner; tuning; estimator Monte Carlo."""

import numpy as np
import pandas as pd
import pytest
from conftest import case_closed_loop

from paperlib import prediction, studies
from paperlib.model import PAPER_MODEL
from paperlib.orientation import cases as case_tables
from paperlib.orientation import margins, metrics, runners, stability, tuning
from paperlib.studies import whatif


@pytest.fixture(scope="module")
def batch():
    cases = case_tables.random_cases(60, seed=11)
    idx = np.arange(60)
    cases["disturbance"] = np.where(idx % 3 == 0, 0.01, 0.0)
    cases["disturbance_time"] = np.where(idx % 2 == 0, 4.0, np.nan)
    cases["output_step"] = np.where(idx % 5 == 1, 0.2, 0.0)
    result, traj = runners.simulate_cases(PAPER_MODEL, cases, duration=8.0, record=True)
    return cases, result, traj


def test_batch_agrees_with_closed_loop_case_by_case(batch):
    cases, result, traj = batch
    checked = 0
    for i in range(len(cases)):
        df = case_closed_loop(PAPER_MODEL, cases.iloc[i], duration=8.0)
        ref = df[["theta", "theta_fed", "u", "theta_true"]].to_numpy()
        got = np.column_stack([traj["theta"][:, i], traj["theta_fed"][:, i], traj["u"][:, i],
                               traj["theta_true"][:, i]])
        if np.isfinite(ref).all():
            scale = max(1.0, np.abs(ref).max())
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * scale)
            checked += 1
        m = metrics.step_metrics_batch(df["t"], df["theta_true"].to_numpy()[:, None], 1.0,
                                   end=result.loc[i, "disturbance_time"]
                                   if cases.loc[i, "disturbance"] or cases.loc[i, "output_step"]
                                   else None).iloc[0]
        np.testing.assert_allclose(result.loc[i, "iae"], m["iae"], rtol=1e-9)
    assert checked >= 40


def test_batch_agrees_with_quantised_runner():
    cases = case_tables.random_cases(12, seed=5, schemes=("none", "predictor"), noise_std=0.0)
    _, traj = runners.simulate_cases(PAPER_MODEL, cases, duration=4.0, record=True,
                                quantise=True)
    for i in range(len(cases)):
        df = case_closed_loop(PAPER_MODEL, cases.iloc[i], duration=4.0, quantise=True)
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
    kc_plain = stability.loop_critical_gain(PAPER_MODEL, "none")
    kc_pred = stability.loop_critical_gain(PAPER_MODEL, "predictor")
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
    result = runners.simulate_cases(PAPER_MODEL, cases).metrics
    assert list(result["stable"]) == [True, False, True, False, True, False]
    assert not result.loc[[1, 3, 5], "settled"].any()


def test_bad_cases():
    good = case_tables.random_cases(3, seed=0)
    with pytest.raises(ValueError, match="missing the columns"):
        runners.simulate_cases(PAPER_MODEL, good.drop(columns="kp"))
    with pytest.raises(ValueError, match="true_delay"):
        runners.simulate_cases(PAPER_MODEL, good.assign(true_delay=-1))
    with pytest.raises(ValueError, match="scheme"):
        runners.simulate_cases(PAPER_MODEL, good.assign(scheme="pid"))
    with pytest.raises(ValueError, match="NaN"):
        runners.simulate_cases(PAPER_MODEL, good.assign(kp=np.nan))
    with pytest.raises(ValueError, match="DataFrame"):
        runners.simulate_cases(PAPER_MODEL, good.to_dict())
    with pytest.raises(ValueError, match="horizon"):
        runners.simulate_cases(PAPER_MODEL,
                             good.assign(scheme="smith", horizon=good.predictor_delay))


def test_perturbed_model_moves_the_pole_by_the_error():
    m = case_tables.perturbed_model(PAPER_MODEL, gain_error=0.1, pole_error=0.05, delay=9)
    a1, a2 = m.coefficients.loc[["a1", "a2"], "theta"]
    poles = np.sort(np.roots([1.0, -a1, -a2]).real)
    np.testing.assert_allclose(poles, [0.564 + 0.05, 1.0], atol=1e-9)
    assert m.theta_gain() == pytest.approx(2.0)          # with its own weights
    assert prediction.channel_terms(m, PAPER_MODEL.theta_input_weights())[2] == pytest.approx(2.2)
    assert m.delay == 9


def test_tune_pi_same_rule_and_predictor_faster():
    best_plain, grid_plain = tuning.tune_pi(PAPER_MODEL, "none")
    best_pred, grid_pred = tuning.tune_pi(PAPER_MODEL, "predictor")
    for best, grid in ((best_plain, grid_plain), (best_pred, grid_pred)):
        ok = grid[grid["admissible"]]
        assert best["iae"] == ok["iae"].min()
        assert best["overshoot"] <= 25.0
    assert best_pred["settling_time"] < 0.5 * best_plain["settling_time"]
    with pytest.raises(ValueError, match="no grid point"):
        tuning.tune_pi(PAPER_MODEL, "none", kp_grid=[0.2], ki_grid=[0.0])


def test_simc_integral_gain_is_the_simc_integral_time():
    kp = np.array([0.01, 0.1])
    ki = tuning.simc_integral_gain(kp, 2.0)
    # Ti = 4 / (k' Kp) with k' = gain / T, and Ki = Kp T / Ti
    dt = PAPER_MODEL.dt
    ti = 4.0 / ((2.0 / dt) * kp)
    np.testing.assert_allclose(ki, kp * dt / ti, rtol=1e-12)
    np.testing.assert_allclose(tuning.simc_integral_gain(kp, 2.0, factor=8.0), ki / 2, rtol=1e-12)
    with pytest.raises(ValueError, match="factor"):
        tuning.simc_integral_gain(kp, 2.0, factor=0.0)
    with pytest.raises(ValueError, match="gain"):
        tuning.simc_integral_gain(kp, -2.0)


def test_integrating_gain_is_the_low_frequency_gain_of_the_channel():
    """K / (1 - p): the steady turn rate per unit u, from a simulated ramp of eq. (5)."""
    k_int = tuning.integrating_gain(PAPER_MODEL)
    assert k_int == pytest.approx(2.0 / (1 - 0.564), rel=1e-12)
    assert round(k_int, 2) == 4.59
    w1, w2 = PAPER_MODEL.theta_input_weights()
    u = np.full(400, 0.01)
    theta = PAPER_MODEL.simulate(w1 * u, w2 * u)["theta"].to_numpy()
    assert np.diff(theta)[-1] == pytest.approx(k_int * 0.01, rel=1e-9)


def test_tune_pi_simc_rule_and_its_grid():
    best_plain, grid_plain = tuning.tune_pi_simc(PAPER_MODEL, "none")
    best_pred, grid_pred = tuning.tune_pi_simc(PAPER_MODEL, "predictor", horizon=7)
    for best, grid in ((best_plain, grid_plain), (best_pred, grid_pred)):
        np.testing.assert_allclose(grid["ki"], tuning.simc_integral_gain(
            grid["kp"], tuning.integrating_gain(PAPER_MODEL)))
        ok = grid[grid["admissible"]]
        assert best["iae"] == ok["iae"].min()
        assert best["overshoot"] <= 25.0 and best["settling_time"] <= 7.5
        assert len(grid) == 60
    assert (best_plain["scheme"], best_plain["horizon"]) == ("none", 0)
    assert (best_pred["scheme"], best_pred["horizon"]) == ("predictor", 7)
    # on the linear model the compensated loop settles much faster by the same rule
    assert best_pred["settling_time"] < 0.5 * best_plain["settling_time"]
    # a grid row is the mean over the seeds of simulate_cases at that gain
    best, grid = tuning.tune_pi_simc(PAPER_MODEL, "predictor", kp_grid=[0.02, 0.04],
                                 noise_std=0.01, seeds=(3, 4), quantise=True)
    cases = pd.DataFrame({"true_delay": 8, "predictor_delay": 8, "horizon": 7, "kp": 0.04,
                          "ki": tuning.simc_integral_gain(0.04, tuning.integrating_gain(
                              PAPER_MODEL)), "gain_error": 0.0,
                          "pole_error": 0.0, "noise_std": 0.01, "seed": [3, 4],
                          "scheme": "predictor"})
    runs = runners.simulate_cases(PAPER_MODEL, cases, quantise=True).metrics
    row = grid[grid["kp"] == 0.04].iloc[0]
    assert row["iae"] == pytest.approx(runs["iae"].mean(), rel=1e-12)
    assert row["worst_settling"] == pytest.approx(runs["settling_time"].max(), rel=1e-12)
    with pytest.raises(ValueError, match="no Kp"):
        tuning.tune_pi_simc(PAPER_MODEL, "none", kp_grid=[0.04])      # at the critical gain
    with pytest.raises(ValueError, match="seeds"):
        tuning.tune_pi_simc(PAPER_MODEL, "none", seeds=[])
    with pytest.raises(ValueError, match="kp_grid"):
        tuning.tune_pi_simc(PAPER_MODEL, "none", kp_grid=[-0.01])


def test_robot_trials_are_closed_loops_on_the_robot():
    from paperlib.robot import VirtualRobot

    gains = pd.DataFrame({"scheme": ["none", "predictor"], "kp": [0.01, 0.02],
                          "ki": [0.0, 1e-4], "horizon": [0, 7], "label": ["plain", "pred"]})
    table, runs = studies.robot_trials(gains, seeds=[2, 3], duration=2.0)
    assert list(table["label"]) == ["plain", "plain", "pred", "pred"]
    assert list(table["seed"]) == [2, 3, 2, 3]
    assert set(runs) == {("plain", 2), ("plain", 3), ("pred", 2), ("pred", 3)}
    ref = runners.closed_loop(VirtualRobot(seed=3), 0.02, 1e-4, "predictor", horizon=7,
                          duration=2.0, seed=3)
    pd.testing.assert_frame_equal(runs[("pred", 3)], ref)
    m = metrics.step_metrics(ref, "theta_true")
    row = table.iloc[3]
    for name in ("rise_time", "settling_time", "overshoot", "iae"):
        assert row[name] == pytest.approx(m[name], rel=1e-12)
    # different camera seeds give different measurements
    assert not np.allclose(runs[("pred", 2)]["theta"], runs[("pred", 3)]["theta"])
    with pytest.raises(ValueError, match="scheme, kp, ki"):
        studies.robot_trials(pd.DataFrame({"kp": [0.01]}), seeds=[0])
    with pytest.raises(ValueError, match="seeds"):
        studies.robot_trials(gains, seeds=[])


def test_estimator_bias_ls_biased_els_not():
    mc = studies.estimator_monte_carlo(
        studies.coloured_records(noise_levels=(0.0, 1.0), seeds=range(4), n_samples=800),
        methods=("ls", "els"), derived=False)
    table = mc.coefficients
    assert set(table["method"]) == {"ls", "els"}
    assert len(table) == 2 * 4 * 2 * 12
    noiseless = table[table["noise_level"] == 0.0]
    assert noiseless["error"].abs().max() < 1e-8
    assert mc.groups == ["noise_level"] and mc.derived.empty
    s = studies.bias_summary(mc).xs(("theta", "a1"), level=("line", "coefficient"))
    assert abs(s.loc[(1.0, "ls"), "bias"]) > 5 * abs(s.loc[(1.0, "els"), "bias"])
    assert abs(s.loc[(1.0, "ls"), "t"]) > 5


# ------------------------------------------------------------ linear sweeps (notebook 11)
def _nominal_cases(delays, scheme="none", kp=0.03, ki=0.0, model_delay=8, **extra):
    return pd.DataFrame({"true_delay": list(delays), "predictor_delay": model_delay,
                         "horizon": 0 if scheme == "none" else model_delay - 1, "kp": kp,
                         "ki": ki, "gain_error": 0.0, "pole_error": 0.0, "noise_std": 0.0,
                         "seed": 0, "scheme": scheme, **extra})


def test_loop_poles_are_the_root_locus_poles_for_a_proportional_loop():
    from paperlib.orientation.rootlocus import poles_at_gain

    delays = (2, 5, 8, 13)
    poles = margins.loop_poles(PAPER_MODEL, _nominal_cases(delays, kp=0.03))
    for row, d in zip(poles, delays, strict=True):
        expected = poles_at_gain(PAPER_MODEL.with_changes(delay=d).theta_tf(single_input=True),
                                 0.03)
        got = row[np.abs(row) > 1e-9]
        np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expected), atol=1e-8)
        assert np.all(row[len(expected):] == 0)          # the padding is exact zeros


def test_spectral_radius_agrees_with_the_stable_flag():
    cases = case_tables.random_cases(300, seed=3)
    result = runners.simulate_cases(PAPER_MODEL, cases, duration=1.0).metrics
    radius = margins.spectral_radius(PAPER_MODEL, cases)
    clear = np.abs(radius - 1.0) > 1e-6
    assert clear.sum() > 290
    np.testing.assert_array_equal((radius < 1.0)[clear], result["stable"].to_numpy()[clear])


def test_critical_kp_is_the_root_locus_limit_and_the_simulated_boundary():
    delays = range(2, 15, 3)
    kc = stability.critical_kp(PAPER_MODEL, _nominal_cases(delays))
    expected = [stability.loop_critical_gain(PAPER_MODEL.with_changes(delay=d)) for d in delays]
    np.testing.assert_allclose(kc, expected, rtol=1e-7)
    full = stability.critical_kp(PAPER_MODEL, _nominal_cases([8], "predictor"))
    assert full[0] == pytest.approx(stability.loop_critical_gain(PAPER_MODEL, "predictor"),
                                    rel=1e-7)
    # a predictor that assumes 8 samples on a plant with 10: no root locus of eq. (6) gives
    # this limit, so check it against the simulated loop on both sides
    mismatch = _nominal_cases([10], "predictor", ki=0.001)
    k = stability.critical_kp(PAPER_MODEL, mismatch)[0]
    assert 0.02 < k < 1.0
    around = runners.simulate_cases(PAPER_MODEL, pd.concat([mismatch.assign(kp=0.99 * k),
                                                       mismatch.assign(kp=1.01 * k)])).metrics
    assert list(around["stable"]) == [True, False]
    assert np.isinf(stability.critical_kp(PAPER_MODEL, _nominal_cases([8]), kp_max=0.01)[0])
    with pytest.raises(ValueError, match="kp_max"):
        stability.critical_kp(PAPER_MODEL, _nominal_cases([8]), kp_max=-1.0)


def test_stability_map_grid_and_boundary():
    kp = np.geomspace(0.005, 3.0, 25)
    table = whatif.stability_map(PAPER_MODEL, kp, [0.0, 0.001], duration=2.0)
    assert len(table) == 2 * 25 * 2
    assert set(table["scheme"]) == {"none", "predictor"}
    plain = table[(table["scheme"] == "none") & (table["ki"] == 0.0)]
    limit = stability.loop_critical_gain(PAPER_MODEL)
    np.testing.assert_array_equal(plain["stable"].to_numpy(), plain["kp"].to_numpy() < limit)
    pred = table[(table["scheme"] == "predictor") & (table["ki"] == 0.0)]
    assert pred.loc[pred["stable"], "kp"].max() > 10 * plain.loc[plain["stable"], "kp"].max()
    np.testing.assert_array_equal(table["stable"], table["spectral_radius"] < 1.0)
    with pytest.raises(ValueError, match="empty"):
        whatif.stability_map(PAPER_MODEL, [], [0.0])


def test_delay_mismatch_sweep():
    gains = {"PI": ("none", 0.015, 0.0), "predictor": ("predictor", 0.15, 0.0)}
    table = whatif.delay_mismatch(PAPER_MODEL, gains, range(-2, 3), gain_errors=(0.0, 0.2),
                              duration=6.0)
    assert len(table) == 2 * 5 * 2
    np.testing.assert_array_equal(table["true_delay"], PAPER_MODEL.delay + table["mismatch"])
    assert (table["predictor_delay"] == PAPER_MODEL.delay).all()
    assert set(table["controller"]) == {"PI", "predictor"}
    # with no mismatch the sweep is the same loop as one simulate_cases case
    row = table[(table["scheme"] == "predictor") & (table["mismatch"] == 0)
                & (table["gain_error"] == 0.0)].iloc[0]
    one = pd.DataFrame([row[list(case_tables.CASE_COLUMNS)]])
    single = runners.simulate_cases(PAPER_MODEL, one,
                               duration=6.0).metrics.iloc[0]
    assert row["iae"] == pytest.approx(single["iae"], rel=1e-12)
    # the predictor is best when it assumes the right delay
    pred = table[(table["scheme"] == "predictor") & (table["gain_error"] == 0.0)]
    assert pred.set_index("mismatch")["iae"].idxmin() == 0
    with pytest.raises(ValueError, match="delay < 1"):
        whatif.delay_mismatch(PAPER_MODEL, gains, [-8])
    with pytest.raises(ValueError, match="controllers is empty"):
        whatif.delay_mismatch(PAPER_MODEL, {}, [0])


def test_critical_gain_table_conventions():
    table = stability.critical_gain_table(PAPER_MODEL, [1, 8, 9]).set_index("delay")
    assert table.loc[8, "locus_gain"] == pytest.approx(0.0819, abs=1e-4)        # z^-6
    assert table.loc[8, "locus_gain_paper"] == pytest.approx(0.0728, abs=1e-4)  # z^-7, eq. (6)
    assert table.loc[9, "locus_gain"] == pytest.approx(table.loc[8, "locus_gain_paper"])
    assert table.loc[1, "locus_gain_paper"] == pytest.approx(0.436, abs=1e-9)  # no dead time
    np.testing.assert_allclose(table["kp_plain"], table["locus_gain"] / 2.0)
    assert table.loc[8, "kp_predictor_fixed"] == pytest.approx(table.loc[8, "kp_predictor"],
                                                               rel=1e-7)
    assert table.loc[9, "kp_predictor_fixed"] < 0.2 * table.loc[9, "kp_predictor"]
    with pytest.raises(ValueError, match="delays"):
        stability.critical_gain_table(PAPER_MODEL, [0])


def test_cases_for_gains_expands_loops_by_seeds_and_runs():
    gains = pd.DataFrame({"kp": [0.01, 0.05], "ki": [1e-4, 1e-3], "horizon": [0, 5]},
                         index=pd.Index(["none", "predictor"], name="scheme"))
    cases = case_tables.cases_for_gains(gains, seeds=[3, 4], noise_std=0.01, true_delay=9, push="a")
    assert list(cases.scheme) == ["none", "none", "predictor", "predictor"]
    assert list(cases.seed) == [3, 4, 3, 4]
    assert list(cases.horizon) == [0, 0, 5, 5]
    assert (cases.true_delay == 9).all() and (cases.predictor_delay == PAPER_MODEL.delay).all()
    assert (cases.push == "a").all()
    runs = runners.simulate_cases(PAPER_MODEL, cases, duration=2.0).metrics
    assert len(runs) == 4 and runs.loc[2, "kp"] == 0.05
    default = case_tables.cases_for_gains(gains.drop(columns="horizon"))
    assert list(default.horizon) == [0, PAPER_MODEL.delay - 1]
    with pytest.raises(ValueError, match="one row per loop"):
        case_tables.cases_for_gains(pd.DataFrame({"kp": [0.1]}))


def test_robot_gain_sweep_is_robot_trials_over_the_grid():
    kp = [0.01, 0.02]
    table, trials = studies.robot_gain_sweep(kp, seeds=[0, 1], horizons=(3, 7),
                                                 factors=(4.0, 64.0),
                                        duration=2.0)
    # none once (horizon 0), the predictor per horizon; each for every factor and Kp
    assert len(table) == (1 + 2) * 2 * 2 and len(trials) == 2 * len(table)
    assert set(table.loc[table.scheme == "none", "horizon"]) == {0}
    assert set(table.loc[table.scheme == "predictor", "horizon"]) == {3, 7}
    pairs = zip(table["kp"], table["factor"], strict=True)
    k_int = tuning.integrating_gain(PAPER_MODEL)
    np.testing.assert_allclose(table["ki"],
                               [tuning.simc_integral_gain(k, k_int, f) for k, f in pairs])
    # one row recomputed from robot_trials directly
    row = table[(table.scheme == "predictor") & (table.horizon == 3) & (table.factor == 64.0)
                & (table.kp == 0.02)].iloc[0]
    ref, _ = studies.robot_trials(pd.DataFrame([row[["scheme", "kp", "ki", "horizon"]]]),
                                      [0, 1], duration=2.0)
    assert row["settling_median"] == ref["settling_time"].median()
    assert row["settling_max"] == ref["settling_time"].max()
    assert row["overshoot_max"] == ref["overshoot"].max()
    assert row["settled"] == bool(np.isfinite(ref["settling_time"]).all())
    with pytest.raises(ValueError, match="kp_grid"):
        studies.robot_gain_sweep([0.01, -0.01], seeds=[0])
    with pytest.raises(ValueError, match="kp_grid"):
        studies.robot_gain_sweep([], seeds=[0])
    with pytest.raises(ValueError, match="schemes"):
        studies.robot_gain_sweep([0.01], seeds=[0], schemes=("pid",))
    with pytest.raises(ValueError, match="horizons"):
        studies.robot_gain_sweep([0.01], seeds=[0], horizons=())
    with pytest.raises(ValueError, match="horizon"):
        studies.robot_gain_sweep([0.01], seeds=[0], horizons=(9,), duration=0.5)


def test_best_settling_picks_the_fastest_loop_that_always_settles():
    table = pd.DataFrame({"scheme": ["none", "none", "predictor", "predictor", "predictor"],
                          "horizon": [0, 0, 5, 7, 7], "kp": [0.01, 0.02, 0.02, 0.03, 0.04],
                          "settling_median": [0.9, 0.6, 0.5, 0.3, 0.4],
                          "settled": [True, False, True, False, True]})
    best = studies.best_settling(table)
    assert list(best.index) == ["none", "predictor"]
    assert best.loc["none", "kp"] == 0.01              # the faster one did not always settle
    assert best.loc["predictor", "kp"] == 0.04
    with pytest.raises(ValueError, match="settles on every seed"):
        studies.best_settling(table.assign(settled=table.scheme == "none"))
    with pytest.raises(ValueError, match="robot_gain_sweep"):
        studies.best_settling(table.drop(columns="settled"))


def test_stability_map_extent_reads_the_map():
    kp = np.geomspace(0.005, 3.0, 25)
    table = whatif.stability_map(PAPER_MODEL, kp, [0.0, 0.001], duration=2.0)
    extent = studies.stability_map_extent(table)
    assert list(extent.index) == ["none", "predictor"]
    for scheme, row in extent.iterrows():
        part = table[table["scheme"] == scheme]
        ok = part[part["stable"]]
        assert row["stable_fraction"] == pytest.approx(part["stable"].mean())
        assert row["kp_edge"] == ok.loc[ok["ki"] == 0.0, "kp"].max()
        assert row["kp_max"] == ok["kp"].max() and row["ki_max"] == ok["ki"].max()
    # the edge towards Ki = 0 lies below the root-locus limit, within one grid step
    limit = stability.loop_critical_gain(PAPER_MODEL)
    assert limit / (kp[1] / kp[0]) < extent.loc["none", "kp_edge"] < limit
    with pytest.raises(ValueError, match="lacks the columns"):
        studies.stability_map_extent(table.drop(columns="stable"))
    with pytest.raises(ValueError, match="DataFrame of stability_map"):
        studies.stability_map_extent(table.to_dict())


def test_theta_sum_stderr_of_the_shipped_els_fit():
    from paperlib import datasets, identify, paper

    data = datasets.load("prbs_identification")
    els = identify.fit_els(data, delay=paper.DELAY, iterations=paper.ELS_ITERATIONS)
    leak = studies.theta_sum_stderr(els, data)
    a1, a2 = els.coefficients.loc[["a1", "a2"], "theta"]
    assert leak["leak"] == pytest.approx(1.0 - a1 - a2)
    assert leak["se_a1"] == els.stderr.loc["a1", "theta"]
    # a1 and a2 almost perfectly anti-correlated: the sum far better known than each
    assert -1.0 < leak["corr"] < -0.999
    assert leak["se_sum"] < 0.05 * min(leak["se_a1"], leak["se_a2"])
    assert leak["ratio"] == pytest.approx(0.46, abs=0.01)      # ERRATA: not resolvable
    with pytest.raises(ValueError, match="fit_els"):
        studies.theta_sum_stderr(PAPER_MODEL, data)
    with pytest.raises(ValueError, match="the record the model was fitted on"):
        studies.theta_sum_stderr(els, data.iloc[:500])
