"""Scheduled changes of the robot's build during a run (VirtualRobot and RobotFleet)."""

import numpy as np
import pytest

from paperlib import datasets
from paperlib.robot import DEFAULT_PARAMS, FIXED_IN_RUN, RobotFleet, VirtualRobot
from paperlib.signals import prbs

DT = DEFAULT_PARAMS.control_period
#: the left servo's gain falling by 30 % at 2 s
WEAK_LEFT = [(2.0, {"servo_gain_left": 0.7 * DEFAULT_PARAMS.servo_gain_left})]


def _prbs(n, seed=3):
    return prbs(n, 10, hold=3, seed=seed) + 10, prbs(n, 10, hold=3, seed=seed + 100) + 10


@pytest.mark.parametrize("changes", [None, [], ()])
def test_no_schedule_is_todays_robot(changes):
    u1, u2 = _prbs(300)
    today = VirtualRobot(seed=0).run(u1, u2)
    scheduled = VirtualRobot(seed=0, changes=changes).run(u1, u2)
    np.testing.assert_array_equal(scheduled.to_numpy(), today.to_numpy())


def test_no_schedule_regenerates_the_shipped_prbs_record():
    shipped = datasets.load("prbs_identification")
    again = datasets.prbs_identification()          # VirtualRobot without a schedule
    np.testing.assert_array_equal(again[["u1", "u2", "x", "y"]].to_numpy(),
                                  shipped[["u1", "u2", "x", "y"]].to_numpy())
    np.testing.assert_allclose(again["theta"], shipped["theta"], rtol=0, atol=1e-6)


def test_change_acts_from_its_sample_on_and_not_before():
    n = 300                                         # 8.1 s of a straight drive
    u = np.full(n, 15.0)
    before = VirtualRobot(seed=0).run(u, u)
    after = VirtualRobot(seed=0, changes=WEAK_LEFT).run(u, u)
    k = int(np.ceil(2.0 / DT))                      # 75: the first sample at or after 2 s
    np.testing.assert_array_equal(after.iloc[:k + 1].to_numpy(), before.iloc[:k + 1].to_numpy())
    assert not np.array_equal(after["theta"].iloc[k + 12:], before["theta"].iloc[k + 12:])
    # heading rate: a weaker left wheel turns the robot towards negative theta (eq. (5))
    late = slice(k + 40, n)
    rate_before = np.polyfit(before["t"].iloc[late], before["theta"].iloc[late], 1)[0]
    rate_after = np.polyfit(after["t"].iloc[late], after["theta"].iloc[late], 1)[0]
    early = slice(10, k)
    rate_early = np.polyfit(after["t"].iloc[early], after["theta"].iloc[early], 1)[0]
    assert rate_after < rate_before - 0.2, (rate_before, rate_after)
    assert abs(rate_early - rate_before) < 0.05


def test_change_refreshes_cached_constants_and_reset_restores_the_build():
    mass = 2 * DEFAULT_PARAMS.mass
    robot = VirtualRobot(seed=0, changes=[(0.5, {"mass": mass, "servo_time_constant": 0.02})])
    robot.reset()
    decay = robot._lin_decay
    for _ in range(int(np.ceil(0.5 / DT)) + 1):
        robot.step_values(10, 10)
    assert robot.params.mass == mass and robot._lin_decay != decay
    fresh = VirtualRobot(DEFAULT_PARAMS.with_changes(mass=mass, servo_time_constant=0.02))
    for name in ("_lin_decay", "_ang_decay", "_servo_decay", "_lin_damping", "_rim_per_unit"):
        assert getattr(robot, name) == getattr(fresh, name), name
    robot.reset()
    assert robot.params is DEFAULT_PARAMS and robot._lin_decay == decay
    u1, u2 = _prbs(120)
    np.testing.assert_array_equal(robot.run(u1, u2).to_numpy(),
                                  VirtualRobot(seed=0, changes=robot.changes).run(u1, u2)
                                  .to_numpy())


def test_schedule_is_sorted_and_cumulative():
    gain = DEFAULT_PARAMS.servo_gain_left
    robot = VirtualRobot(changes=[(1.0, {"servo_gain_left": 0.5 * gain}),
                                  (0.5, {"mass": 0.1})])
    assert [t for t, _ in robot.changes] == [0.5, 1.0]
    final = robot._schedule[-1][3]
    assert final.mass == 0.1 and final.servo_gain_left == 0.5 * gain


@pytest.mark.parametrize(("changes", "message"), [
    ([(1.0, {"servo_gain": 0.7})], "unknown parameter 'servo_gain'; valid names"),
    ([(1.0, {"control_period": 0.03})], "cannot change during a run"),
    ([(-1.0, {"mass": 0.1})], "finite number of seconds >= 0"),
    ([(float("nan"), {"mass": 0.1})], "finite number of seconds >= 0"),
    ([(1.0, {})], "non-empty dict"),
    ([(1.0, {"mass": -0.1})], "RobotParams.mass must be a positive"),
    ([1.0], "must be a pair"),
    ({1.0: {"mass": 0.1}}, "sequence of"),
])
def test_bad_schedules_raise_a_clear_value_error(changes, message):
    with pytest.raises(ValueError, match=message):
        VirtualRobot(changes=changes)
    with pytest.raises(ValueError, match=message):
        RobotFleet(2, changes=changes)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ValueError) as error:
        VirtualRobot(changes=[(1.0, {"gain_left": 0.7})])
    assert "servo_gain_left" in str(error.value)
    assert not any(f"'{name}'" in str(error.value) for name in FIXED_IN_RUN)


def test_change_after_the_run_raises_in_run_naming_the_duration():
    robot = VirtualRobot(changes=[(5.0, {"mass": 0.1})])
    u = np.zeros(100)                               # 99 steps, 2.673 s
    with pytest.raises(ValueError, match=r"100 samples lasts 2\.673 s"):
        robot.run(u, u)
    assert len(robot.run(np.zeros(200), np.zeros(200))) == 200


def test_fleet_with_a_schedule_is_n_robots_with_it_bit_for_bit():
    n, seeds = int(round(4.0 / DT)), [3, 4, 5]     # a 4 s PRBS run, change at 2 s
    start = np.array([[120.0, 100.0, 0.3], [240.0, 180.0, 2.0], [360.0, 260.0, -1.0]])
    u1 = np.stack([_prbs(n, s)[0] for s in seeds], 1)
    u2 = np.stack([_prbs(n, s)[1] for s in seeds], 1)
    for changes in (WEAK_LEFT, [(1.0, {"mass": 0.12, "coulomb_friction": 0.01}),
                                (2.0, {"servo_gain_right": 0.8, "heading_noise_rad": 0.05})]):
        fleet = RobotFleet(3, seeds=seeds, changes=changes)
        m = [fleet.reset(start)]
        t = [fleet.true_values()]
        for k in range(n - 1):
            m.append(fleet.step_values(u1[k], u2[k]))
            t.append(fleet.true_values())
        m, t = np.array(m), np.array(t)
        plain = RobotFleet(3, seeds=seeds)
        p = [plain.reset(start)] + [plain.step_values(u1[k], u2[k]) for k in range(n - 1)]
        assert not np.array_equal(m, np.array(p)), "the change should have an effect"
        for i, seed in enumerate(seeds):
            robot = VirtualRobot(seed=seed, changes=changes)
            pose = dict(zip(("x", "y", "theta"), start[i], strict=True))
            single = [robot.reset(pose).to_numpy()]
            truth = [robot.true_values()]
            for k in range(n - 1):
                single.append(robot.step_values(u1[k, i], u2[k, i]))
                truth.append(robot.true_values())
            np.testing.assert_array_equal(m[:, i], np.array(single))
            np.testing.assert_array_equal(t[:, i], np.array(truth))
        fleet.reset(start)                          # the schedule starts again
        assert fleet.params is DEFAULT_PARAMS


def test_fleet_run_is_each_robots_run():
    """RobotFleet.run replays commands open loop: robot i is VirtualRobot(seed_i).run."""
    n = 120
    u1 = np.column_stack([prbs(n, 10, hold=3, seed=s) for s in (1, 2)])
    u2 = np.column_stack([prbs(n, 10, hold=3, seed=s + 100) for s in (1, 2)])
    poses = RobotFleet(2, seeds=[4, 5]).run(u1, u2)
    for i, seed in enumerate((4, 5)):
        alone = VirtualRobot(seed=seed).run(u1[:, i], u2[:, i])
        np.testing.assert_array_equal(poses[:, i], alone[["x", "y", "theta"]].to_numpy())
    with pytest.raises(ValueError, match="shape"):
        RobotFleet(2).run(np.zeros((5, 3)), np.zeros((5, 3)))
