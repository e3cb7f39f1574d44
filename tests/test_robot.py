"""Properties of the simulated robot (paperlib.robot)."""

import math

import numpy as np
import pandas as pd
import pytest

from paperlib import paper
from paperlib.robot import DEFAULT_PARAMS, POSE, RobotParams, VirtualRobot, quantise_command
from paperlib.signals import prbs

QUIET = DEFAULT_PARAMS.with_changes(position_noise_px=0.0, heading_noise_rad=0.0)
#: Identical servos, so that equal commands drive straight.
STRAIGHT = QUIET.with_changes(servo_gain_right=1.0, servo_gain_left=1.0)
CENTRE = {"x": 240.0, "y": 180.0, "theta": 0.0}


def _prbs_pair(n=300, seed=4):
    return prbs(n, 10, hold=3, seed=seed), prbs(n, 10, hold=3, seed=seed + 100)


def test_same_seed_same_bits_other_seed_differs():
    u1, u2 = _prbs_pair()
    a = VirtualRobot(seed=5).run(u1, u2)
    b = VirtualRobot(seed=5).run(u1, u2)
    c = VirtualRobot(seed=6).run(u1, u2)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert not a[["x", "y", "theta"]].equals(c[["x", "y", "theta"]])
    # a second run on the same robot restarts the noise from its seed
    robot = VirtualRobot(seed=5)
    robot.run(u1[:50], u2[:50])
    pd.testing.assert_frame_equal(robot.run(u1, u2), a, check_exact=True)


def test_run_is_reset_plus_step_loop():
    u1, u2 = _prbs_pair(200)
    data = VirtualRobot(seed=2).run(u1, u2, initial={"x": 200, "y": 150, "theta": 1.0})
    robot = VirtualRobot(seed=2)
    rows = [robot.reset({"x": 200, "y": 150, "theta": 1.0}).to_numpy()]
    for k in range(len(u1) - 1):
        rows.append(robot.step(u1[k], u2[k]).to_numpy())
    np.testing.assert_array_equal(np.array(rows), data[list(POSE)].to_numpy())
    np.testing.assert_allclose(data["t"].to_numpy(), np.arange(len(u1)) * paper.DT)
    assert list(data.columns) == ["t", "u1", "u2", "x", "y", "theta"]


def test_step_values_and_true_values_are_step_and_true_pose_without_the_series():
    u1, u2 = _prbs_pair(120)
    a, b = VirtualRobot(seed=7), VirtualRobot(seed=7)
    a.reset(CENTRE)
    b.reset(CENTRE)
    for k in range(len(u1)):
        series = a.step(u1[k], u2[k], torque=1e-3 * (k % 3))
        values = b.step_values(u1[k], u2[k], torque=1e-3 * (k % 3))
        assert isinstance(values, tuple)
        assert tuple(series[list(POSE)]) == values
        assert tuple(a.true_pose()[list(POSE)]) == b.true_values()


def test_commands_saturate_and_quantise():
    n = 60
    big = VirtualRobot(seed=1).run(np.full(n, 100.0), np.full(n, -100.0), initial=CENTRE)
    top = VirtualRobot(seed=1).run(np.full(n, 63.0), np.full(n, -64.0), initial=CENTRE)
    pd.testing.assert_frame_equal(big, top, check_exact=True)
    frac = VirtualRobot(seed=1).run(np.full(n, 3.4), np.full(n, -2.6), initial=CENTRE)
    whole = VirtualRobot(seed=1).run(np.full(n, 3.0), np.full(n, -3.0), initial=CENTRE)
    pd.testing.assert_frame_equal(frac, whole, check_exact=True)
    assert set(big["u1"]) == {63.0} and set(big["u2"]) == {-64.0}
    np.testing.assert_array_equal(quantise_command([3.4, -2.6, 100, -100]), [3, -3, 63, -64])


def test_step_shows_the_dead_time():
    k0 = 10
    u = np.zeros(k0 + 20)
    u[k0:] = 15
    for phase in (0.0, 0.012, 0.024):
        robot = VirtualRobot(QUIET.with_changes(frame_phase=phase))
        x = robot.run(u, u, initial={"x": 100, "y": 180, "theta": 0.0})["x"].to_numpy()
        assert np.all(x[:k0 + 8] == x[0]), "moved within 7 samples (189 ms) of the step"
        assert x[k0 + 9] - x[0] >= 2, "no visible response 9 samples (243 ms) after the step"


def test_turn_direction_matches_eq5_signs():
    n = 80
    right = VirtualRobot(QUIET).run(np.full(n, 10.0), np.full(n, -10.0), initial=CENTRE)
    left = VirtualRobot(QUIET).run(np.full(n, -10.0), np.full(n, 10.0), initial=CENTRE)
    # u1 > 0 (right motor) turns theta negative: b1T < 0, b2T > 0
    assert np.all(np.diff(right["theta"].to_numpy()[20:]) < 0)
    assert np.all(np.diff(left["theta"].to_numpy()[20:]) > 0)
    assert paper.COEFFICIENTS.loc["b1", "theta"] < 0 < paper.COEFFICIENTS.loc["b2", "theta"]
    # spinning on the spot barely moves the centre
    assert np.ptp(right["x"]) <= 3 and np.ptp(right["y"]) <= 3


def test_forward_motion_in_image_axes():
    n = 40
    east = VirtualRobot(STRAIGHT).run(np.full(n, 8.0), np.full(n, 8.0),
                                      initial={"x": 100, "y": 180, "theta": 0.0})
    south = VirtualRobot(STRAIGHT).run(np.full(n, 8.0), np.full(n, 8.0),
                                       initial={"x": 240, "y": 60, "theta": math.pi / 2})
    assert east["x"].iloc[-1] - east["x"].iloc[0] > 50
    assert abs(east["y"].iloc[-1] - east["y"].iloc[0]) < 5
    assert south["y"].iloc[-1] - south["y"].iloc[0] > 40       # y points down
    assert abs(south["x"].iloc[-1] - south["x"].iloc[0]) < 5
    # the y scale is smaller than the x scale
    ratio = ((south["y"].iloc[-1] - south["y"].iloc[0])
             / (east["x"].iloc[-1] - east["x"].iloc[0]))
    assert ratio == pytest.approx(QUIET.px_per_m_y / QUIET.px_per_m_x, rel=0.1)


def test_steady_speed_matches_the_parameters():
    n = 120
    data = VirtualRobot(STRAIGHT).run(np.full(n, 10.0), np.full(n, 10.0),
                                      initial={"x": 40, "y": 180, "theta": 0.0})
    x = data["x"].to_numpy()
    speed = (x[100] - x[60]) / (40 * paper.DT)
    assert speed == pytest.approx(STRAIGHT.steady_speed_px(10), rel=0.01)


def test_robot_stays_inside_the_walls_and_counts_collisions():
    p = DEFAULT_PARAMS
    n = 400
    robot = VirtualRobot(seed=3)
    data = robot.run(np.full(n, 20.0), np.full(n, 18.0), initial=CENTRE)
    assert robot.collisions >= 1
    assert data["x"].between(0, p.field_width_px).all()
    assert data["y"].between(0, p.field_height_px).all()
    half_x = p.size / 2 * p.px_per_m_x
    pose = robot.true_pose()
    assert half_x - 1e-9 <= pose["x"] <= p.field_width_px - half_x + 1e-9
    # a robot in the middle that stays put collides with nothing
    still = VirtualRobot(seed=3)
    still.run(np.zeros(50), np.zeros(50))
    assert still.collisions == 0


def test_disturbance_torque_pushes_the_heading():
    robot = VirtualRobot(QUIET)
    start = robot.reset(CENTRE)["theta"]
    for _ in range(20):
        pushed = robot.step(0, 0, torque=0.005)["theta"]
    assert pushed > start + 0.1
    robot.reset(CENTRE)
    for _ in range(20):
        back = robot.step(0, 0, torque=-0.005)["theta"]
    assert back < start - 0.1


def test_heading_is_unwrapped():
    n = 400
    data = VirtualRobot(seed=1).run(np.full(n, -10.0), np.full(n, 10.0), initial=CENTRE)
    theta = data["theta"].to_numpy()
    assert theta[-1] > 4 * math.pi
    assert np.max(np.abs(np.diff(theta))) < 1.0


def test_reset_returns_the_resting_pose():
    robot = VirtualRobot(QUIET)
    first = robot.reset({"x": 123.4, "y": 77.0, "theta": 0.5})
    assert list(first.index) == list(POSE)
    assert first["x"] == 123 and first["y"] == 77 and first["theta"] == pytest.approx(0.5)
    # before the first frame of the moving robot arrives, the measurement is the resting pose
    for _ in range(5):
        m = robot.step(30, 30)
    assert (m["x"], m["y"]) == (123, 77)


def test_bad_inputs_raise_value_errors():
    robot = VirtualRobot()
    with pytest.raises(ValueError, match="outside"):
        robot.reset({"x": 1.0, "y": 180.0, "theta": 0.0})
    with pytest.raises(ValueError, match="unknown keys"):
        robot.reset({"x": 100.0, "phi": 0.0})
    with pytest.raises(ValueError, match="same non-zero length"):
        robot.run([1, 2, 3], [1, 2])
    with pytest.raises(ValueError, match="finite"):
        robot.step(float("nan"), 0)
    with pytest.raises(ValueError, match="mass"):
        RobotParams(mass=-1.0)
    with pytest.raises(ValueError, match="multiple of the integration step"):
        RobotParams(camera_latency=0.0805)
    with pytest.raises(ValueError, match="RobotParams"):
        VirtualRobot(params={"mass": 1.0})


def test_params_round_trip_through_a_dict():
    p = DEFAULT_PARAMS.with_changes(camera_latency=0.1)
    assert RobotParams.from_dict(p.to_dict()) == p
    with pytest.raises(ValueError, match="unknown RobotParams fields"):
        RobotParams.from_dict({**p.to_dict(), "colour": "red"})
    assert DEFAULT_PARAMS.control_period == paper.DT
    assert (DEFAULT_PARAMS.command_min, DEFAULT_PARAMS.command_max) == (
        paper.COMMAND_MIN, paper.COMMAND_MAX)
