"""The batched robot fleet (paperlib.robot.fleet) against the single VirtualRobot."""

import numpy as np
import pytest

from paperlib.robot import DEFAULT_PARAMS, VirtualRobot
from paperlib.robot.fleet import RobotFleet, footprints_overlap
from paperlib.signals import prbs

SEEDS = [3, 4, 5]
#: one robot in the middle, two that drive into walls (collisions, sticking friction)
START = np.array([[60.0, 60.0, 0.3], [240.0, 180.0, 2.0], [420.0, 300.0, -1.0]])


def _commands(n=300):
    u1 = np.stack([prbs(n, 30, hold=5, seed=s) for s in SEEDS], 1) + 10
    u2 = np.stack([prbs(n, 30, hold=5, seed=s + 100) for s in SEEDS], 1) + 10
    return u1, u2


def _single(params, seed, start, u1, u2, torque):
    robot = VirtualRobot(params, seed=seed)
    m = [robot.reset(dict(zip(("x", "y", "theta"), start, strict=True))).to_numpy()]
    t = [robot.true_values()]
    for k in range(len(u1) - 1):
        m.append(robot.step_values(u1[k], u2[k], torque[k]))
        t.append(robot.true_values())
    return np.array(m), np.array(t), robot.collisions


def test_fleet_reproduces_every_single_robot_bit_for_bit():
    u1, u2 = _commands()
    torque = 1e-3 * (np.arange(len(u1)) % 3)
    fleet = RobotFleet(3, seeds=SEEDS)
    m = [fleet.reset(START)]
    t = [fleet.true_values()]
    for k in range(len(u1) - 1):
        m.append(fleet.step_values(u1[k], u2[k], torque=torque[k]))
        t.append(fleet.true_values())
    m, t = np.array(m), np.array(t)
    for i, seed in enumerate(SEEDS):
        m1, t1, hits = _single(DEFAULT_PARAMS, seed, START[i], u1[:, i], u2[:, i], torque)
        np.testing.assert_array_equal(m[:, i], m1)
        np.testing.assert_array_equal(t[:, i], t1)
        assert fleet.collisions[i] == hits
    assert fleet.collisions.max() > 0, "the test should drive a robot into the walls"


def test_extra_delay_is_a_longer_network_latency():
    u1, u2 = _commands(200)
    extra = [0, 4, 8]
    fleet = RobotFleet(3, seeds=SEEDS, extra_delay=extra)
    m = [fleet.reset(START)]
    for k in range(len(u1) - 1):
        m.append(fleet.step_values(u1[k], u2[k]))
    m = np.array(m)
    for i, e in enumerate(extra):
        latency = DEFAULT_PARAMS.network_latency + e * DEFAULT_PARAMS.control_period
        params = DEFAULT_PARAMS.with_changes(network_latency=round(latency, 3))
        m1, _, _ = _single(params, SEEDS[i], START[i], u1[:, i], u2[:, i], np.zeros(len(u1)))
        np.testing.assert_array_equal(m[:, i], m1)


def test_bad_fleet_inputs_are_refused():
    with pytest.raises(ValueError, match="one camera seed per robot"):
        RobotFleet(3, seeds=[1, 2])
    with pytest.raises(ValueError, match="extra_delay"):
        RobotFleet(2, extra_delay=[0, -1])
    with pytest.raises(ValueError, match="outside"):
        RobotFleet(2).reset([[5.0, 5.0, 0.0], [200.0, 200.0, 0.0]])
    with pytest.raises(ValueError, match="finite"):
        RobotFleet(1).step_values(np.nan, 0.0)


def test_footprints_overlap_matches_the_geometry():
    size_px = DEFAULT_PARAMS.size * DEFAULT_PARAMS.px_per_m_x      # 39 px along x
    a = np.array([200.0, 180.0, 0.0])
    touching = a + [0.99 * size_px, 0.0, 0.0]
    apart = a + [1.01 * size_px, 0.0, 0.0]
    assert footprints_overlap(a, touching)
    assert not footprints_overlap(a, apart)
    # rotated by 45 degrees the square reaches half a diagonal: apart at 1.01 size becomes overlap
    assert footprints_overlap(a, apart + [0.0, 0.0, np.pi / 4])
    # squares further apart than a diagonal never overlap, whatever the headings
    rng = np.random.default_rng(0)
    far = np.column_stack([np.full(200, 200.0 + 1.43 * size_px), np.full(200, 180.0),
                           rng.uniform(-np.pi, np.pi, 200)])
    near = np.column_stack([np.full(200, 200.0), np.full(200, 180.0),
                            rng.uniform(-np.pi, np.pi, 200)])
    assert not footprints_overlap(near, far).any()
    d = np.hypot((far[:, 0] - near[:, 0]) / DEFAULT_PARAMS.px_per_m_x,
                 (far[:, 1] - near[:, 1]) / DEFAULT_PARAMS.px_per_m_y)     # centres [m]
    np.testing.assert_allclose(d, 1.43 * DEFAULT_PARAMS.size)
