"""The heading step in motion (paperlib.position.motion): the gaps an animation shows."""

import numpy as np
import pytest

from paperlib.position import motion


def _shifted_runs(lag=3, lead=4, noise=0.0, fed_offset=0.01, n=200, dt=0.027):
    """A smooth heading step, its camera view ``lag`` samples late, a ghost ``lead`` ahead."""
    k = np.arange(n + 20)
    heading = 1.0 - np.exp(-np.maximum(k - 10, 0) / 15.0)
    true = heading[10:10 + n]
    poses = lambda h: np.column_stack([np.zeros(n), np.zeros(n), h])   # noqa: E731
    rng = np.random.default_rng(0)
    measured = heading[10 - lag:10 - lag + n] + noise * rng.standard_normal(n)
    ghost = heading[10 + lead:10 + lead + n].copy()
    run = dict(t=np.arange(n) * dt, true=poses(true), measured=poses(measured),
               ghost=poses(ghost), fed=ghost + fed_offset)
    return {"none": run, "predictor": run}


def test_gaps_recover_a_known_lag_lead_and_fed_offset():
    gaps = motion.heading_gaps(_shifted_runs(lag=3, lead=4, fed_offset=0.01))
    assert (gaps["camera_lag"] == 3).all() and (gaps["ghost_lead"] == -4).all()
    assert np.isnan(gaps.loc["none", "ghost_vs_fed_max"])
    np.testing.assert_allclose(gaps.loc["predictor", "ghost_vs_fed_max"], np.degrees(0.01))


def test_rest_spread_is_the_noise_at_rest():
    gaps = motion.heading_gaps(_shifted_runs(noise=0.02), rest_from=4.0)
    # at rest the true heading is flat, so the camera's spread is its noise (0.02 rad)
    assert abs(gaps.loc["none", "camera_rest_std"] - np.degrees(0.02)) < 0.2
    assert gaps.loc["none", "ghost_rest_std"] < 0.05


def test_gaps_refuse_a_shift_or_rest_time_the_run_cannot_hold():
    runs = _shifted_runs(n=40)
    with pytest.raises(ValueError, match="too few to search"):
        motion.heading_gaps(runs, max_shift=20)
    with pytest.raises(ValueError, match="max_shift must be"):
        motion.heading_gaps(runs, max_shift=0)
    with pytest.raises(ValueError, match="after the end"):
        motion.heading_gaps(runs, rest_from=5.0)
