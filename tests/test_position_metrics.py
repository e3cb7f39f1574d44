"""The metrics of the path runs (paperlib.position.metrics) and the linearised heading loop of
the law (paperlib.position.heading.heading_loop_root, unstable_radius), on runs built by hand."""

import numpy as np
import pandas as pd
import pytest

from paperlib import PAPER_MODEL
from paperlib.position import (
    PathRuns,
    cross_track_until,
    heading_cycle,
    heading_loop_root,
    path_metrics,
    path_progress,
    sweep_summary,
    unstable_radius,
)

DT = 0.027


def _runs(xy, theta, paths, start, target, radius=15.0, cases=None):
    """A PathRuns of given actual poses (isotropic axes: aspect 1), one column per case."""
    xy = np.asarray(xy, dtype=float)
    if xy.ndim == 2:
        xy, theta, target = xy[:, None], np.asarray(theta)[:, None], np.asarray(target)[:, None]
        paths, start = np.asarray(paths, dtype=float)[None], np.asarray(start, dtype=float)[None]
    k, n = xy.shape[:2]
    true = np.concatenate([xy, np.asarray(theta, dtype=float)[..., None]], axis=-1)
    cases = cases if cases is not None else pd.DataFrame(
        {"scheme": ["none"] * n, "delay": [8] * n, "seed": range(n), "field": range(n)})
    return PathRuns(t=np.arange(k) * DT, measured=true.copy(), fed=true.copy(), true=true,
                    commands=np.zeros((k, n, 2)), target=np.asarray(target, dtype=int),
                    paths=np.asarray(paths, dtype=float), start=np.asarray(start, dtype=float),
                    cases=cases, radius=radius, aspect=1.0)


def _polyline_samples(points, per_segment=20):
    """Positions along straight lines between ``points``, ``per_segment`` samples each."""
    points = np.asarray(points, dtype=float)
    out = [points[i] + (points[i + 1] - points[i]) * s
           for i in range(len(points) - 1) for s in np.linspace(0, 1, per_segment,
                                                                 endpoint=False)]
    return np.vstack([out, points[-1:]])


def test_progress_follows_the_path_and_never_goes_back():
    # a straight path of 200 px: forward to 120 px, back to 60 px, forward to 100 px
    x = np.r_[np.linspace(0, 120, 13), np.linspace(110, 60, 6), np.linspace(70, 100, 4)]
    xy = np.column_stack([x, np.zeros_like(x)])
    runs = _runs(xy, np.zeros(len(x)), [[100.0, 0.0], [200.0, 0.0]], [0.0, 0.0, 0.0],
                 np.where(x >= 90, 1, 0) | (np.arange(len(x)) >= 10))
    progress = path_progress(runs)[:, 0]
    assert (np.diff(progress) >= 0).all()
    assert progress.max() == pytest.approx(120 / 200)
    row = path_metrics(runs).iloc[0]
    assert not row.reached_end and row.progress == pytest.approx(0.6)


def test_cross_track_until_measures_the_stretch_every_run_covered():
    x = np.linspace(0, 200, 41)
    xy = np.stack([np.column_stack([x, np.full_like(x, 3.0)]),           # 3 px off, all the way
                   np.column_stack([x / 4, np.full_like(x, 1.0)])], 1)    # 1 px off, stops at 50
    runs = _runs(xy, np.zeros((41, 2)), np.tile([[[200.0, 0.0]]], (2, 1, 1)), np.zeros((2, 3)),
                 np.zeros((41, 2)))
    common = path_metrics(runs).progress.min()
    assert common == pytest.approx(0.25)
    np.testing.assert_allclose(cross_track_until(runs, common), [3.0, 1.0])
    assert np.isnan(cross_track_until(runs, 0.5).iloc[1])        # never covered half the path
    for bad in (0.0, 1.5, np.nan):
        with pytest.raises(ValueError, match="progress must be a fraction"):
            cross_track_until(runs, bad)


def test_overshoot_of_the_last_waypoint_starts_at_the_pass_of_a_missed_one():
    # W2 lies 27 px beyond W4 along the last segment; W3 is missed by 27 px, so the window
    # of W4 must start at the closest approach to W3, not at the arrival at W2
    waypoints = [[100.0, 0.0], [100.0, 100.0], [0.0, 100.0], [50.0, 70.0]]
    xy = _polyline_samples([[0, 0], [100, 0], [100, 100], [10, 125], [50, 70]])
    target = np.minimum(np.arange(len(xy)) // 20, 3)
    row = path_metrics(_runs(xy, np.zeros(len(xy)), waypoints, [0, 0, 0], target)).iloc[0]
    assert row.missed == 1 and row.reached_end
    assert row.overshoot_last < 1.0                                  # was 35 px before the fix
    assert row.overshoot_max < 1.0


def test_reach_radius_is_checked():
    runs = _runs(np.zeros((5, 2)), np.zeros(5), [[100.0, 0.0]], [0, 0, 0], np.zeros(5))
    with pytest.raises(ValueError, match="reach_radius"):
        path_metrics(runs, reach_radius=-1.0)


def _motion_runs():
    """Three robots over 6 s: one circling a point, one swinging its heading in place, one
    parked at its goal."""
    t = np.arange(223) * DT
    lap = 2 * np.pi * t / 2.0                                           # a lap every 2 s
    orbit = np.column_stack([200 + 40 * np.cos(lap), 150 + 40 * np.sin(lap)])
    swing = 1.7 * np.sin(2 * np.pi * t / 1.5)
    dither = np.column_stack([100 + 5 * np.cos(swing), 100 + 5 * np.sin(swing)])
    parked = np.tile([300.0, 100.0], (len(t), 1))
    xy = np.stack([orbit, dither, parked], axis=1)
    theta = np.column_stack([lap + np.pi / 2, np.pi / 2 + swing, np.zeros_like(t)])
    paths = np.array([[[200.0, 150.0]], [[100.0, 170.0]], [[300.0, 100.0]]])
    return _runs(xy, theta, paths, np.zeros((3, 3)), np.zeros((len(t), 3)))


def test_heading_cycle_tells_orbit_from_limit_cycle_from_arrival():
    cycle = heading_cycle(_motion_runs())
    orbit, dither, parked = (cycle.iloc[i] for i in range(3))
    assert orbit.motion == "orbit" and orbit.net_turns == pytest.approx(1.5, abs=0.05)
    assert orbit.turns == pytest.approx(orbit.net_turns, abs=1e-9)
    assert dither.motion == "limit cycle"
    assert dither.turns > 1 and abs(dither.net_turns) < 0.25
    assert dither.period == pytest.approx(1.5, abs=0.05)
    assert dither.swing == pytest.approx(1.7, abs=0.01)
    assert dither.gap_min == pytest.approx(70 - 5, abs=0.5) and abs(dither.approach) < 5
    assert parked.motion == "arrived" and parked.turns == 0


def test_heading_cycle_refuses_a_window_the_run_cannot_hold():
    with pytest.raises(ValueError, match="since"):
        heading_cycle(_motion_runs(), since=60.0)


def test_sweep_summary_counts_completion_beside_the_medians():
    metrics = pd.DataFrame({"delay": [8, 8, 8, 12], "scheme": ["none"] * 4,
                            "reached_end": [True, False, True, False],
                            "t_end": [5.0, np.nan, 7.0, np.nan], "progress": [1, 0.4, 1, 0.3],
                            "cross_track_rms": [1.0, 2.0, 3.0, 4.0],
                            "overshoot_max": [0.0, 0.0, 1.0, 2.0]})
    table = sweep_summary(metrics)
    assert table.loc[(8, "none"), "completed"] == 2 and table.loc[(8, "none"), "runs"] == 3
    assert table.loc[(8, "none"), "t_end"] == 6.0 and np.isnan(table.loc[(12, "none"), "t_end"])
    with pytest.raises(ValueError, match="cross_track_common"):
        sweep_summary(metrics, ["cross_track_common"])


def _simulated_growth(k_alpha, delay, c, p, dt=DT, steps=800):
    """Growth per sample of the linearised heading loop, simulated sample by sample."""
    theta, beta, alpha = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    omega = np.zeros(steps)
    alpha[0] = beta[0] = 1e-3
    for k in range(1, steps):
        drive = omega[k - delay] if k >= delay else 0.0
        theta[k] = (1 + p) * theta[k - 1] - p * (theta[k - 2] if k >= 2 else 0.0) \
            + (1 - p) * dt * drive
        beta[k] = beta[k - 1] + c * dt * alpha[k - 1]
        alpha[k] = beta[k] - theta[k]
        omega[k] = (k_alpha + c) * alpha[k]
    # the envelope over two windows 400 samples apart (each longer than a swing)
    late, early = np.abs(alpha[700:800]).max(), np.abs(alpha[300:400]).max()
    return (late / early) ** (1 / 400)


@pytest.mark.parametrize(("delay", "c"), [(8, 0.0), (12, 0.0), (16, 0.0), (8, 1.9), (12, 0.6)])
def test_heading_loop_root_is_the_growth_of_the_loop_simulated(delay, c):
    p = 0.564                                             # eq. (5)'s theta velocity pole
    modulus, _ = heading_loop_root(4.0, delay, c)
    # a delay off by one sample moves |z| by about 0.01 (the table of notebook 12)
    assert _simulated_growth(4.0, delay, c, p) == pytest.approx(modulus, abs=2e-3)


def test_heading_loop_root_tends_to_the_continuous_pure_delay_limit():
    # a fine sample time and no velocity pole: d alpha / dt = -k alpha(t - tau) oscillates at
    # tau = pi / (2 k) with period 2 pi / k
    fine = PAPER_MODEL.with_changes(dt=0.002, coefficients=PAPER_MODEL.coefficients.assign(
        theta=[1.0, 0.0, -0.0063, 0.0065]))
    k = 4.0
    critical = np.pi / (2 * k) / fine.dt                  # 196.3 samples
    below = heading_loop_root(k, int(critical) - 2, model=fine)[0]
    above = heading_loop_root(k, int(critical) + 3, model=fine)[0]
    assert below < 1 < above
    period = heading_loop_root(k, round(critical), model=fine)[1]
    assert period == pytest.approx(2 * np.pi / k, rel=0.005)


def test_unstable_radius_is_where_the_root_crosses_the_unit_circle():
    rho = unstable_radius(2.0, 4.0, 100.0, 12)
    assert 50 < rho < 1000
    assert heading_loop_root(4.0, 12, 100.0 / rho)[0] == pytest.approx(1.0, abs=1e-9)
    assert heading_loop_root(4.0, 12, 100.0 / (1.1 * rho))[0] < 1
    assert unstable_radius(2.0, 4.0, 100.0, 4) == 0.0          # stable at every distance
    assert unstable_radius(2.0, 4.0, 100.0, 16) == np.inf      # unstable far from waypoints


def test_heading_loop_refuses_bad_input():
    with pytest.raises(ValueError, match="delay"):
        heading_loop_root(4.0, 1)
    with pytest.raises(ValueError, match="k_alpha"):
        heading_loop_root(0.0, 8)
    with pytest.raises(ValueError, match="bearing_rate"):
        heading_loop_root(4.0, 8, -1.0)
    with pytest.raises(ValueError, match="v_max"):
        unstable_radius(2.0, 4.0, 0.0, 8)
