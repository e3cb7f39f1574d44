"""The tools of the two Fig. 10 comparisons: gains from the root loci, the oscillation
count, medians with spread, the metrics of robot trials, the predictor-Smith parting."""

import numpy as np
import pandas as pd
import pytest

from paperlib import studies
from paperlib.model import PAPER_MODEL
from paperlib.orientation import metrics, plants, runners, tuning
from paperlib.orientation.rootlocus import monic_theta_tf, poles_at_gain


@pytest.mark.parametrize("margin", [2.0, 3.0, 4.5])
def test_gain_margin_gains_sit_one_margin_below_each_locus_limit(margin):
    g = tuning.gain_margin_gains(PAPER_MODEL, margin).set_index("scheme")
    k = PAPER_MODEL.theta_gain()
    # the paper's limits: 0.07 with the dead time (z^-7), 0.44 without
    assert g.loc["none", "critical_locus_gain"] == pytest.approx(0.0728, abs=5e-5)
    assert g.loc["predictor", "critical_locus_gain"] == pytest.approx(0.436, abs=1e-9)
    for scheme, tf in (("none", monic_theta_tf(PAPER_MODEL, extra_delay=1)),
                       ("predictor", monic_theta_tf(PAPER_MODEL.with_changes(delay=2)))):
        edge = g.loc[scheme, "kp"] * k * margin               # the locus gain at the limit
        assert np.abs(poles_at_gain(tf, 0.999 * edge)).max() < 1.0
        assert np.abs(poles_at_gain(tf, 1.001 * edge)).max() > 1.0
        assert g.loc[scheme, "ki"] == pytest.approx(
            tuning.integrating_gain(PAPER_MODEL) * g.loc[scheme, "kp"] ** 2 / 4, rel=1e-12)
    assert g.loc["predictor", "kp"] / g.loc["none", "kp"] == pytest.approx(0.436 / 0.0728, rel=1e-3)
    assert list(g["horizon"]) == [0, PAPER_MODEL.delay - 1]


@pytest.mark.parametrize("margin", [1.0, 0.5, np.nan])
def test_gain_margin_gains_reject_a_margin_of_one_or_less(margin):
    with pytest.raises(ValueError, match="gain_margin"):
        tuning.gain_margin_gains(PAPER_MODEL, margin)


def _crossings_by_hand(y, r, width):
    """Reference: walk the samples, remember the last side outside the band, count flips."""
    side, count = 0, 0
    for value in y:
        now = 1 if value - r > width else -1 if value - r < -width else 0
        if now and side and now != side:
            count += 1
        side = now or side
    return count


def test_setpoint_crossings_counts_swings_beyond_the_band_only():
    t = np.arange(0, 20, 0.01)
    decaying = 1 - np.exp(-0.2 * t) * np.cos(np.pi * t)        # crosses 1 every second
    wiggle = 1 - np.exp(-5 * t) + 0.03 * np.sin(40 * t)         # noise inside the band only
    got = metrics.setpoint_crossings(t, np.column_stack([decaying, wiggle]), 1.0, band=0.05)
    # the extremes at t = 1, 2, ... leave the band while exp(-0.2 t) > 0.05, i.e. up to t = 14
    assert got[0] == _crossings_by_hand(decaying, 1.0, 0.05) == 14
    assert got[1] == 0
    assert metrics.setpoint_crossings(t, decaying, 1.0, band=0.05, start=10.0)[0] == 4  # 11..14 s
    assert metrics.setpoint_crossings(t, decaying, 1.0, band=0.2)[0] == _crossings_by_hand(
        decaying, 1.0, 0.2) == 8
    with pytest.raises(ValueError, match="band"):
        metrics.setpoint_crossings(t, decaying, 1.0, band=0.0)


def test_median_spread_gives_quantiles_or_range_per_group():
    table = pd.DataFrame({"label": ["b"] * 5 + ["a"] * 4,
                          "x": [5.0, 1.0, 3.0, 2.0, 4.0, 10.0, 30.0, 20.0, np.inf]})
    iqr = metrics.median_spread(table, ["x"], "label")
    assert list(iqr.index) == ["b", "a"]                       # the table's order
    assert iqr.loc["b", ("x", "median")] == 3.0
    assert iqr.loc["b", ("x", "q25")] == np.quantile([1, 2, 3, 4, 5], 0.25)
    assert iqr.loc["b", ("x", "q75")] == np.quantile([1, 2, 3, 4, 5], 0.75)
    assert iqr.loc["a", ("x", "median")] == 25.0 and iqr.loc["a", ("runs", "")] == 4
    rng = metrics.median_spread(table, ["x"], "label", spread="range")
    assert rng.loc["a", ("x", "max")] == np.inf and rng.loc["b", ("x", "min")] == 1.0
    with pytest.raises(ValueError, match="no columns"):
        metrics.median_spread(table, ["y"], "label")
    with pytest.raises(ValueError, match="spread"):
        metrics.median_spread(table, ["x"], "label", spread="std")


def test_median_spread_keeps_inf_in_its_quantiles_and_names_the_worst_run():
    table = pd.DataFrame({"label": ["a"] * 4 + ["b"] * 3,
                          "x": [1.0, 2.0, np.inf, np.inf, 3.0, -5.0, 4.0]})
    out = metrics.median_spread(table, ["x"], "label", worst=True)
    # pandas alone interpolates inf - inf to NaN; a quantile among the unsettled runs is inf
    assert out.loc["a", ("x", "q75")] == np.inf
    assert out.loc["a", ("x", "q25")] == pytest.approx(1.75)
    assert out.loc["a", ("x", "worst")] == np.inf
    assert out.loc["b", ("x", "worst")] == -5.0            # farthest from zero, sign kept
    assert "worst" not in metrics.median_spread(table, ["x"], "label").columns.get_level_values(1)


def test_settling_profile_and_band_free_metrics_of_a_first_order_step():
    tau, dt = 0.5, 0.001
    t = np.arange(0.0, 10.0, dt)
    y = 1.0 - np.exp(-t / tau)
    prof = metrics.settling_profile(t, y, 1.0, bands=(0.02, 0.05, 0.1))
    assert list(prof.columns) == ["settling_2%", "settling_5%", "settling_10%"]
    for band in (0.02, 0.05, 0.1):                    # e^(-t / tau) = band
        assert prof.loc[0, f"settling_{band:.0%}"] == pytest.approx(-tau * np.log(band),
                                                                     abs=dt)
    assert prof.loc[0, "settling_5%"] == pytest.approx(
        metrics.step_metrics(t, y, 1.0, band=0.05)["settling_time"], rel=1e-12)
    free = metrics.band_free_metrics(t, y, 1.0)
    assert free.loc[0, "itae"] == pytest.approx(tau ** 2, rel=1e-3)   # integral of t e^(-t/tau)
    assert free.loc[0, "time_to_90"] == pytest.approx(tau * np.log(10), abs=1e-6)
    stuck = np.where(t < 1.0, t, 0.95)                        # stops 5 % short
    assert metrics.settling_profile(t, stuck, 1.0, bands=(0.02, 0.1)).iloc[0].tolist() == [
        np.inf, pytest.approx(0.9, abs=dt)]
    with pytest.raises(ValueError, match="no step"):
        metrics.band_free_metrics(t, np.zeros_like(t), 0.0)
    with pytest.raises(ValueError, match="bands is empty"):
        metrics.settling_profile(t, y, 1.0, bands=())
    with pytest.raises(ValueError, match="band"):
        metrics.settling_profile(t, y, 1.0, bands=(0.0,))


def test_loop_margins_python_control_column_is_the_crossing_at_z_minus_1():
    # two integrators hold the phase at -180 deg as w -> 0: python-control alone finds a
    # crossing there or not (0 or inf); the compensated loops cross at z = -1
    gains = pd.DataFrame({"scheme": ["predictor", "smith"], "kp": [0.011, 0.0435],
                          "ki": [1e-4, 2.2e-3], "horizon": [7, 7]}, index=["p", "s"])
    from paperlib.orientation import margins
    from paperlib.orientation.margins import loop_polynomials
    m = margins.loop_margins(PAPER_MODEL, gains)
    for label, row in gains.iterrows():
        p = loop_polynomials(PAPER_MODEL, row["kp"], row["ki"], row["scheme"], horizon=7)
        at_minus_1 = np.polyval(p["loop_num"][::-1], -1.0) / np.polyval(p["loop_den"][::-1], -1.0)
        assert at_minus_1 < 0
        assert m.loc[label, "gain_margin"] == pytest.approx(1 / abs(at_minus_1), rel=1e-9)
        assert m.loc[label, "gain_margin"] == pytest.approx(m.loc[label, "gain_margin_exact"],
                                                            rel=1e-6)


def test_trial_metrics_add_band_free_metrics_and_the_settling_profile(model_runs):
    m = studies.trial_metrics(model_runs, bands=(0.05, 0.1))
    assert (m["settling_5%"] == m["settling_time"]).all()
    for i, df in enumerate(model_runs.values()):
        t, y = df["t"].to_numpy(), df["theta_true"].to_numpy()
        free = metrics.band_free_metrics(t, y, 1.0).iloc[0]
        assert m.loc[i, "itae"] == pytest.approx(free["itae"], rel=1e-12)
        assert m.loc[i, "time_to_90"] == pytest.approx(free["time_to_90"], rel=1e-12)
    assert "settling_5%" not in studies.trial_metrics(model_runs).columns


@pytest.fixture(scope="module")
def model_runs():
    runs = {}
    for label, (kp, ki, scheme) in {"slow": (0.006, 1e-4, "none"),
                                    "fast": (0.05, 0.003, "predictor")}.items():
        for seed in (0, 1):
            plant = plants.ModelPlant(PAPER_MODEL, noise_std=0.02, seed=seed, quantise=True)
            df = runners.closed_loop(plant, kp, ki, scheme, duration=6.0, seed=seed)
            runs[(label, seed)] = df
    return runs


def test_trial_metrics_agree_with_the_one_run_metrics_and_take_the_band(model_runs):
    m5 = studies.trial_metrics(model_runs, band=0.05)
    m20 = studies.trial_metrics(model_runs, band=0.20)
    assert list(zip(m5["label"], m5["seed"], strict=True)) == list(model_runs)
    for i, df in enumerate(model_runs.values()):
        ref = metrics.step_metrics(df, "theta_true", band=0.05)
        for name in ("rise_time", "settling_time", "overshoot", "iae"):
            assert m5.loc[i, name] == pytest.approx(ref[name], rel=1e-12)
        t, y, u = (df[c].to_numpy() for c in ("t", "theta_true", "u"))
        length = t[-1] + (t[1] - t[0])                 # 222 samples of 27 ms
        late = t >= 2 * length / 3 - 1e-12
        assert m5.loc[i, "steady_offset"] == pytest.approx(np.mean(1.0 - y[late]), rel=1e-12)
        assert m5.loc[i, "command_variance"] == pytest.approx(
            np.var(u[t >= length / 3 - 1e-12]), rel=1e-12)
        assert m5.loc[i, "kp"] == df.attrs["kp"] and m5.loc[i, "scheme"] == df.attrs["scheme"]
    assert (m20["settling_time"] <= m5["settling_time"]).all()
    assert (m20["crossings"] <= m5["crossings"]).all()
    assert set(m5["band"]) == {0.05}
    with pytest.raises(ValueError, match="empty"):
        studies.trial_metrics({})
    with pytest.raises(ValueError, match="columns"):
        studies.trial_metrics({("x", 0): model_runs[("slow", 0)].drop(columns="u")})


def test_compensator_parting_is_nominally_nil_and_not_otherwise():
    gains = pd.DataFrame({"scheme": ["predictor", "smith"], "kp": [0.02, 0.02],
                          "ki": [2e-4, 2e-4]})
    table = studies.compensator_parting(
        PAPER_MODEL, gains, {"nominal": {}, "plant delay 9": {"true_delay": 9},
                             "input step": {"disturbance": 0.003, "disturbance_time": 3.0}},
        duration=8.0)
    assert table.loc["nominal", "identical"]
    assert table.loc["nominal", "max |d theta| [rad]"] < 1e-12
    assert not table.loc["plant delay 9", "identical"]
    assert table.loc["input step", "max |d theta| [rad]"] > 1e-3
    alone = studies.compensator_parting(PAPER_MODEL, gains, {"d9": {"true_delay": 9}},
                                            duration=8.0)
    assert alone.loc["d9", "max |d theta| [rad]"] == table.loc["plant delay 9",
                                                               "max |d theta| [rad]"]
    with pytest.raises(ValueError, match="predictor"):
        studies.compensator_parting(PAPER_MODEL, gains.assign(scheme=["none", "smith"]),
                                        {"nominal": {}})

