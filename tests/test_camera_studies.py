"""The estimator studies of paperlib.studies (records, monte_carlo, robot_effects,
sampling_time, stored) and the model-comparison tables of paperlib.identify: validation scores,
whiteness tables, the Monte Carlo summaries, the input-lag study and the stored tables."""

import shutil

import numpy as np
import pandas as pd
import pytest
from conftest import prbs_inputs

from paperlib import identify, studies
from paperlib.datasets import paths
from paperlib.identify import fit_ls, fit_pem, ljung_box
from paperlib.model import OUTPUTS, PAPER_MODEL
from paperlib.robot import DEFAULT_PARAMS


def _arx_data(n=1500, seed=0, sigma=0.0):
    """Eq. (5) as an ARX model: white equation noise of ``sigma`` on every line."""
    u1, u2 = prbs_inputs(n, seed, hold=3)
    data = PAPER_MODEL.simulate(u1, u2, initial={"x": 240.0, "y": 0.0, "theta": 0.0})
    if sigma == 0:
        return data
    rng = np.random.default_rng(seed)
    noise = {c: sigma * (0.05 if c == "theta" else 1.0) * rng.standard_normal(n) for c in OUTPUTS}
    # re-run the recursion with the noise entering every step (ARX), theta first
    for c in ("theta", "x", "y"):
        a1, a2, b1, b2 = PAPER_MODEL.coefficients[c]
        y = data[c].to_numpy().copy()
        theta = data["theta"].to_numpy()
        factor = {"x": np.cos, "y": np.sin}.get(c, lambda t: np.ones_like(t))
        for k in range(9, n):
            y[k] = (a1 * y[k - 1] + a2 * y[k - 2] + (b1 * u1[k - 8] + b2 * u2[k - 8])
                    * factor(theta[k - 1]) + noise[c][k])
        data[c] = y
    return data


def test_a_model_scores_100_percent_on_its_own_noiseless_output():
    data = _arx_data()
    scores = identify.validation_scores({"paper": PAPER_MODEL}, data, horizon=10)
    assert list(scores.columns.get_level_values("score").unique()) == ["one_step", "10_step",
                                                                      "free_run"]
    np.testing.assert_allclose(scores.to_numpy(), 100.0, atol=1e-6)


def test_a_wrong_model_scores_worse_in_free_run_than_one_step():
    data = _arx_data()
    wrong = PAPER_MODEL.with_changes(
        coefficients=PAPER_MODEL.coefficients.mul([1.0, 1.0, 0.8, 0.8], axis=0))
    scores = identify.validation_scores({"wrong": wrong}, data).loc["wrong"]
    assert (scores["free_run"] < scores["one_step"]).all()


def test_whiteness_table_accepts_white_residuals_and_counts_the_noise_parameters():
    data = _arx_data(sigma=0.5, seed=1)
    val = _arx_data(sigma=0.5, seed=2)
    models = {"LS": fit_ls(data), "PEM": fit_pem(data)}
    table = identify.whiteness_table(models, val, lags=20)
    assert set(table.index) == {("estimation", "LS"), ("estimation", "PEM"),
                                ("validation raw", "LS"), ("validation raw", "PEM"),
                                ("validation 1/C", "PEM")}
    # LS is the right estimator for ARX data: its residuals are white on both records
    assert (table.loc[("estimation", "LS"), "p"] > 0.01).all()
    assert (table.loc[("validation raw", "LS"), "p"] > 0.01).all()
    # the noise parameters of PEM are subtracted from the degrees of freedom
    assert (table.loc[("estimation", "PEM"), "dof"] == 18).all()
    expected = ljung_box(models["PEM"].residuals, lags=20, fitted=2)
    np.testing.assert_allclose(table.loc[("estimation", "PEM"), "Q"].to_numpy(),
                               expected["statistic"].to_numpy())


def test_whiteness_table_tests_els_on_its_own_prediction_errors_given_the_estimation_record():
    data = _arx_data(sigma=0.5, seed=1)
    val = _arx_data(sigma=0.5, seed=2)
    models = {"LS": fit_ls(data), "ELS": identify.fit_els(data, iterations=3),
              "PEM": fit_pem(data)}
    plain = identify.whiteness_table(models, val, lags=20)
    table = identify.whiteness_table(models, val, lags=20, estimation=data)
    own = identify.validation_residuals(models["ELS"], data, whiten=True)
    np.testing.assert_allclose(table.loc[("estimation", "ELS"), "Q"].to_numpy(),
                               ljung_box(own, lags=20, fitted=2)["statistic"].to_numpy())
    # LS and PEM residuals already are their own one-step errors; the other rows are unchanged
    rest = [key for key in table.index if key != ("estimation", "ELS")]
    np.testing.assert_allclose(table.loc[rest].to_numpy(dtype=float),
                               plain.loc[rest].to_numpy(dtype=float), rtol=1e-9)


def test_monte_carlo_summaries_are_the_mean_and_spread_over_seeds():
    rows = [(seed, "ls", "x", "a1", 1.0 + e, 0.1, 1.0) for seed, e in enumerate([0.1, 0.3])]
    table = pd.DataFrame(rows, columns=["seed", "method", "line", "coefficient", "value",
                                        "stderr", "reference"])
    table["error"] = table["value"] - table["reference"]
    derived = pd.DataFrame({"seed": [0, 1], "method": ["ls", "ls"], "critical_gain": [0.1, 0.2]})
    mc = studies.MonteCarlo(table, derived, None, {"critical_gain": 0.15})
    summary = mc.summary().iloc[0]
    assert summary["bias"] == pytest.approx(0.2)
    assert summary["spread"] == pytest.approx(np.std([0.1, 0.3], ddof=1))
    assert summary["quoted_stderr"] == pytest.approx(0.1)
    assert summary["seeds"] == 2
    out = mc.derived_summary()
    assert out.loc["ls", ("critical_gain", "mean")] == pytest.approx(0.15)
    assert out.loc["reference", ("critical_gain", "mean")] == pytest.approx(0.15)


def test_monte_carlo_records_the_standard_error_each_fit_quotes():
    mc = studies.estimator_monte_carlo(studies.camera_records([3], n=400), methods=("ls",))
    record = studies.noise_free_record(n=400)
    fit = fit_ls(studies.camera_view(record, 3))
    got = mc.coefficients.set_index(["line", "coefficient"])["stderr"]
    np.testing.assert_allclose(got.to_numpy(), fit.stderr.unstack().loc[got.index].to_numpy())


def test_derived_numbers_of_eq5_give_the_papers_stability_limit():
    critical = studies.derived_numbers(PAPER_MODEL)["critical_gain"]
    assert critical == pytest.approx(0.0728, abs=1e-4)


def test_amplitude_study_names_the_noise_free_fits_by_criterion():
    table = studies.amplitude_study(amplitudes=(10.0,), seeds=[0], methods=("ls",), n=400,
                                    noise_free_methods=("ls", "pem"))
    assert set(table["method"]) == {"noise-free", "noise-free-pem", "ls"}
    record = studies.noise_free_record(n=400, walls=False)
    row = table.query("method == 'noise-free'").iloc[0]
    assert row["speed_gain"] == pytest.approx(studies.speed_gain(fit_ls(record).coefficients))


def test_the_camera_clock_smears_the_heading_delay():
    variants = {"robot": {}, "synced, no servo lag": studies.LAG_VARIANTS["both"]}
    table = studies.input_lag_study(variants, n=400)
    assert ((table["late_share"] >= 0) & (table["late_share"] <= 1)).all()
    assert table.loc["robot", "late_share"] > 0.2
    assert table.loc["synced, no servo lag", "late_share"] < 0.1
    assert table.loc["robot", "delta_bic"] < 0


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="variants is empty"):
        studies.input_lag_study({})
    with pytest.raises(ValueError, match="unknown study"):
        studies.run_study("nope")
    with pytest.raises(ValueError, match="models is empty"):
        identify.validation_scores({}, _arx_data(n=200))
    with pytest.raises(ValueError, match="models is empty"):
        identify.whiteness_table({}, _arx_data(n=200))
    with pytest.raises(ValueError, match="methods must be names"):
        studies.amplitude_study(noise_free_methods=("bogus",))
    with pytest.raises(ValueError, match="no_such_parameter"):
        studies.input_lag_study({"x": {"no_such_parameter": 1.0}}, n=100, params=DEFAULT_PARAMS)


def test_stored_tables_are_checked_against_their_checksums(tmp_path):
    folder = tmp_path / "studies"
    shutil.copytree(paths.DATA / "studies", folder)
    tables = studies.load_studies(folder)
    assert set(tables) == {"monte_carlo_coefficients", "monte_carlo_derived", "amplitude",
                           "walls", "open_closed_loop", "input_lag", "sampling_time"}
    path = folder / "amplitude.csv"
    path.write_bytes(path.read_bytes().replace(b"0.", b"1.", 1))
    with pytest.raises(ValueError, match="sha256"):
        studies.load_studies(folder)
    (folder / "studies.json").unlink()
    with pytest.raises(FileNotFoundError, match="python -m paperlib.studies"):
        studies.load_studies(folder)


def test_stored_tables_are_what_the_code_gives():
    assert studies.check_studies() == []


def test_stored_studies_hold_enough_seeds():
    tables = studies.load_studies()
    assert tables["monte_carlo_coefficients"]["seed"].nunique() >= 30
    for name in ("amplitude", "walls", "open_closed_loop"):
        assert tables[name].query("seed >= 0")["seed"].nunique() >= 10


def test_the_amplitude_study_can_fit_the_noise_free_record_by_els():
    table = studies.amplitude_study(amplitudes=(10.0,), seeds=[0], methods=("els",), n=400,
                                        noise_free_methods=("ls", "els"))
    record = studies.noise_free_record(n=400, walls=False)
    row = table.query("method == 'noise-free-els'").iloc[0]
    assert row["seed"] == -1
    assert row["speed_gain"] == pytest.approx(studies.speed_gain(
        identify.ESTIMATORS["els"](record).coefficients))


def test_stored_or_run_reads_the_stored_table_only_for_its_stored_arguments():
    stored = studies.stored_or_run("sampling_time")
    assert stored.attrs["stored"] and set(stored["seed"]) == set(range(1, 12))
    fresh = studies.stored_or_run("sampling_time", seeds=[1])
    assert not fresh.attrs["stored"]
    np.testing.assert_allclose(fresh["tau_m_ms"], stored.query("seed == 1")["tau_m_ms"])
    with pytest.raises(ValueError, match="one-table study"):
        studies.stored_or_run("monte_carlo")


def test_sampling_time_records_repeat_the_study_per_seed():
    table = studies.sampling_time_records(seeds=[2], duration=6.0)
    record = studies.fast_sampled_record(seed=2, duration=6.0)
    _, one = studies.sampling_time_study(record)
    assert list(table["signal"]) == ["speed", "yaw_rate"]
    np.testing.assert_allclose(table["tau_m_ms"], one.loc[["speed", "yaw_rate"], "tau_m_ms"])


def test_considerations_summary_reduces_the_stored_tables():
    stored = studies.load_studies()
    loop, amp, walls = stored["open_closed_loop"], stored["amplitude"], stored["walls"]
    summary = studies.considerations_summary(loop, amp, walls)
    closed = loop.query("method == 'ls' and record == 'closed' and seed == 0")["gain_error"]
    assert summary["loop"].loc[("ls", 0), "closed"] == pytest.approx(float(closed.iloc[0]))
    els3 = amp.query("method == 'els' and amplitude == 3.0")["speed_gain"]
    assert summary["amplitude"].loc[("els", 3.0), "mean"] == pytest.approx(els3.mean())
    assert np.isnan(summary["amplitude"].loc[("noise-free-els", 3.0), "std"])
    worst = summary["walls"]
    assert (worst["collisions"] > 0).all()
    one = walls.query("method == 'pem' and seed == 0")
    assert worst.query("method == 'pem' and seed == 0")["shift"].iloc[0] == one["shift"].abs().max()


def test_stored_sampling_time_table_holds_the_record_notebook_03_draws():
    # notebook 03 plots the rule on seed 1 and tabulates seeds 1-11 from the same functions
    _, band = studies.sampling_time_study(studies.fast_sampled_record(dt_fast=0.003, seed=1))
    stored = studies.load_studies()["sampling_time"].query("seed == 1").set_index("signal")
    np.testing.assert_allclose(stored["tau_m_ms"], band.loc[stored.index, "tau_m_ms"])


def test_stored_monte_carlo_reference_is_least_squares_on_the_perfect_camera_record():
    # notebook 06 recomputes this reference and sets it beside the stored camera-record fits
    reference = fit_ls(studies.noise_free_record(), delay=8)
    stored = studies.load_studies()["monte_carlo_coefficients"]
    first = stored.query("seed == 0 and method == 'ls'").set_index(["line", "coefficient"])
    np.testing.assert_allclose(first["reference"],
                               reference.coefficients.unstack().loc[first.index])
