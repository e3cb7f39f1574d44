"""Closed loops on a RobotFleet (paperlib.orientation.fleet_runner) against single robots.

Trial ``i`` of a batch must be ``closed_loop(VirtualRobot(params, seed), ...)``
with its own gains. What is compared exactly and what to a rounding error:

* the robot's motion and every measurement (``theta``, ``x``, ``y``,
  ``theta_true``), the torque, and so every step metric: bit for bit, for
  every scheme;
* ``theta_fed``, ``u``, ``u1``, ``u2`` of the ``"none"``, ``"smith"`` and
  ``"observer"`` trials: bit for bit (elementwise numpy on ``(N,)`` against
  ``(1,)``);
* those of the ``"predictor"`` trials: to 1e-12 only. The predictor's sum
  ``sum_i c_i u_{k-i}`` is one ``einsum`` over the input window; numpy sums a
  window of one case (contiguous) with its unrolled inner loop and a window of
  ``N`` cases row by row, so the same eight products are added in another
  order (about 1e-16 apart). The transmitter rounds ``u1``, ``u2`` to whole
  commands, so the robot receives the same integers and moves the same.
"""

import numpy as np
import pandas as pd
import pytest

from paperlib import studies
from paperlib.model import PAPER_MODEL
from paperlib.orientation import metrics, runners
from paperlib.orientation.controller import command_limits_u
from paperlib.orientation.fleet_runner import fleet_closed_loop
from paperlib.prediction import ThetaObserver
from paperlib.robot import DEFAULT_PARAMS, VirtualRobot

#: (scheme, seed, kp, ki, horizon, torque [N m], torque time [s]): distinct event times
TRIALS = [
    ("none", 0, 0.012, 1e-5, None, 0.0, 2.0),
    ("none", 3, 0.5, 1e-3, None, 0.004, 2.4),       # saturates the commands
    ("predictor", 1, 0.02, 3e-5, None, 0.0, 2.0),
    ("predictor", 2, 0.05, 1e-4, 5, -0.003, 1.9),
    ("predictor", 4, 0.03, 0.0, 8, 0.0, 2.0),        # horizon Dm: the last input held
    ("smith", 5, 0.03, 2e-5, None, 0.004, 2.6),
    ("smith", 1, 0.02, 0.0, 3, 0.0, 2.0),
    ("observer", 6, 0.02, 2e-5, None, 0.0, 2.0),
    ("observer", 0, 0.04, 5e-5, 4, 0.005, 2.2),
]
DURATION = 4.0
PROCESS_STD = 0.004
EXACT = ["t", "setpoint", "theta", "disturbance", "x", "y", "theta_true"]
CONTROL = ["theta_fed", "u", "u1", "u2"]


def _reference(scheme, seed, kp, ki, horizon, torque, when):
    robot = VirtualRobot(DEFAULT_PARAMS, seed=seed)
    observer = None
    if scheme == "observer":
        observer = ThetaObserver(PAPER_MODEL, measurement_std=DEFAULT_PARAMS.heading_noise_rad,
                                 process_std=PROCESS_STD)
    return runners.closed_loop(robot, kp, ki, "predictor" if observer else scheme,
                             horizon=horizon, duration=DURATION, disturbance=torque,
                             disturbance_time=when, seed=seed, observer=observer)


@pytest.fixture(scope="module")
def batch():
    scheme, seed, kp, ki, horizon, torque, when = zip(*TRIALS, strict=True)
    return fleet_closed_loop(kp, ki, scheme, horizon=[np.nan if h is None else h for h in horizon],
                             seeds=seed, duration=DURATION, disturbance=torque,
                             disturbance_time=when, process_std=PROCESS_STD)


@pytest.mark.parametrize("i", range(len(TRIALS)))
def test_each_trial_of_the_batch_is_closed_loop_on_its_own_robot(batch, i):
    ref = _reference(*TRIALS[i])
    got = batch.frame(i)
    assert list(got.columns) == list(ref.columns)
    assert got.attrs == ref.attrs
    for column in EXACT:
        np.testing.assert_array_equal(got[column], ref[column], err_msg=column)
    if TRIALS[i][0] == "predictor":          # the einsum's order of summation: see above
        for column in CONTROL:
            np.testing.assert_allclose(got[column], ref[column], rtol=0, atol=1e-12,
                                       err_msg=column)
    else:
        for column in CONTROL:
            np.testing.assert_array_equal(got[column], ref[column], err_msg=column)
    pd.testing.assert_series_equal(metrics.step_metrics(got, "theta_true"),
                                   metrics.step_metrics(ref, "theta_true"), check_exact=True)


def test_the_batch_exercises_what_it_claims_to(batch):
    # the saturating trial hits the limits, the torques act, the trials differ
    u_min, u_max = command_limits_u(PAPER_MODEL.theta_input_weights())
    assert batch.u[:, 1].max() == u_max and batch.u[:, 1].min() == u_min
    assert (batch.disturbance[:, 1] != 0).sum() == round((DURATION - 2.4) / DEFAULT_PARAMS.
                                                         control_period)
    assert batch.cases["horizon"].tolist() == [0, 0, 7, 5, 8, 7, 3, 7, 4]
    assert batch.cases["scheme"].tolist() == [t[0] for t in TRIALS]
    long = batch.to_pandas()
    pd.testing.assert_frame_equal(long[long.case == 3].drop(columns="case").reset_index(drop=True),
                                  batch.frame(3), check_exact=True)


@pytest.mark.parametrize("fleet_from", [1, 1000])     # one fleet batch; one robot per run
def test_robot_trials_equal_per_run_closed_loops(monkeypatch, fleet_from):
    from paperlib.studies import robot_loops as orientation

    monkeypatch.setattr(orientation, "FLEET_MIN_RUNS", fleet_from)
    gains = pd.DataFrame({"scheme": ["none", "predictor", "smith", "observer"],
                          "kp": [0.012, 0.03, 0.03, 0.03], "ki": [1e-5, 3e-5, 2e-5, 3e-5],
                          "horizon": [np.nan, 6, np.nan, 7], "label": ["a", "b", "c", "d"]})
    seeds = [2, 7]
    table, runs = studies.robot_trials(gains, seeds, duration=DURATION, disturbance=0.003,
                                           disturbance_time=2.5, process_std=PROCESS_STD)
    assert list(zip(table.label, table.seed, strict=True)) == [
        (label, s) for label in "abcd" for s in seeds]
    for row in table.itertuples():
        g = gains.set_index("label").loc[row.label]
        h = None if pd.isna(g.horizon) else int(g.horizon)
        ref = _reference(g.scheme, row.seed, g.kp, g.ki, h, 0.003, 2.5)
        got = runs[(row.label, row.seed)]
        np.testing.assert_array_equal(got["theta_true"], ref["theta_true"])
        assert list(got.columns) == list(ref.columns) and got.attrs == ref.attrs
        m = metrics.step_metrics_batch(ref["t"], ref["theta_true"].to_numpy()[:, None],
                                       ref["setpoint"].iloc[0], end=2.5).iloc[0]
        # the table measures every run in one batch: its sums over time run along the
        # columns of one array, equal to the single run's to rounding
        for name in ("rise_time", "settling_time", "overshoot", "iae", "final_error"):
            assert getattr(row, name) == pytest.approx(m[name], rel=1e-12, nan_ok=True)
        variance = metrics.command_variance(ref["t"], ref["u"], start=DURATION / 3)[0]
        # u of a predictor trial is equal to 1e-12 only (module docstring)
        assert row.command_variance == pytest.approx(variance, rel=1e-12)
        assert row.horizon == h or (h is None and pd.isna(row.horizon))


def test_fleet_closed_loop_refuses_bad_input():
    with pytest.raises(ValueError, match="unknown scheme"):
        fleet_closed_loop(0.01, 0.0, "kalman", duration=1.0)
    with pytest.raises(ValueError, match="observer horizon"):
        fleet_closed_loop(0.01, 0.0, "observer", horizon=9, duration=1.0)
    with pytest.raises(ValueError, match="predictor horizon"):
        fleet_closed_loop(0.01, 0.0, "predictor", horizon=9, duration=1.0)
    with pytest.raises(ValueError, match="Smith predictor horizon"):
        fleet_closed_loop(0.01, 0.0, "smith", horizon=8, duration=1.0)
    with pytest.raises(ValueError, match="one length"):
        fleet_closed_loop([0.01, 0.02], 0.0, seeds=[0, 1, 2], duration=1.0)
    with pytest.raises(ValueError, match="finite"):
        fleet_closed_loop(np.nan, 0.0, duration=1.0)
    with pytest.raises(ValueError, match="duration"):
        fleet_closed_loop(0.01, 0.0, duration=-1.0)
    with pytest.raises(ValueError, match="disturbance and output-step times"):
        fleet_closed_loop(0.01, 0.0, disturbance=0.01, disturbance_time=-1.0, duration=1.0)
    with pytest.raises(ValueError, match="RobotModel"):
        fleet_closed_loop(0.01, 0.0, model="eq5", duration=1.0)
    with pytest.raises(ValueError, match="measurement_std"):
        fleet_closed_loop(0.01, 0.0, "observer", duration=1.0,
                          params=DEFAULT_PARAMS.with_changes(heading_noise_rad=0.0))
    with pytest.raises(ValueError, match="trial 3 does not exist"):
        fleet_closed_loop(0.01, 0.0, seeds=[0, 1], duration=1.0).frame(3)
