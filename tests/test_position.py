"""The position law (paperlib.position) and the path-following runs (paperlib.position.runs)."""

import numpy as np
import pytest

from paperlib import PAPER_MODEL
from paperlib.position import WaypointFollower, WheelMap, check_waypoints, polar_law, unicycle_go_to
from paperlib.position import runs as pf

GAINS = dict(k_rho=2.0, k_alpha=4.0, v_max=100.0)


@pytest.mark.parametrize("theta0", [0.0, 1.2, -2.5, 3.0])
def test_law_on_the_ideal_unicycle_follows_its_closed_form(theta0):
    run = unicycle_go_to((100.0, 100.0, theta0), (300.0, 180.0), duration=7.0, dt=5e-3, **GAINS)
    alpha0 = run["alpha"][0]
    # the heading error decays exactly as designed: alpha(t) = alpha(0) exp(-k_alpha t)
    expected = alpha0 * np.exp(-GAINS["k_alpha"] * run["t"])
    assert np.abs(run["alpha"] - expected).max() < 1e-6 * max(1.0, abs(alpha0))
    # the distance obeys d rho/dt = -min(v_max, k_rho rho) cos^2(alpha(t)), never grows,
    # and the goal is reached
    from scipy.integrate import solve_ivp

    def rate(t, rho):
        a = alpha0 * np.exp(-GAINS["k_alpha"] * t)
        return -np.minimum(GAINS["v_max"], GAINS["k_rho"] * rho) * np.cos(a) ** 2

    ref = solve_ivp(rate, (0, 7.0), [run["rho"][0]], t_eval=run["t"], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(run["rho"], ref.y[0], atol=1e-4)
    assert (np.diff(run["rho"]) <= 1e-9).all()
    assert run["rho"][-1] < 0.5


def test_law_at_the_goal_is_finite_and_stops():
    v, omega, rho, _ = polar_law([[50.0, 50.0]], [0.3], [50.0, 50.0], **GAINS)
    assert rho[0] == 0 and v[0] == 0 and np.isfinite(omega).all()


def test_wheel_map_inverts_the_steady_gains_of_eq5():
    wheels = WheelMap(PAPER_MODEL, command_limit=63)
    u = np.linalg.solve(wheels.matrix, [100.0, 0.5])
    u1, u2 = wheels.commands(100.0, 0.5)
    np.testing.assert_array_equal(np.r_[u1, u2], np.rint(u))
    # turning right (u1 > u2) turns the heading negative in image coordinates, as b1T < 0
    u1, u2 = wheels.commands(0.0, -2.0)
    assert u1[0] > 0 > u2[0]


def test_wheel_map_saturates_turning_first():
    wheels = WheelMap(PAPER_MODEL, command_limit=15)
    u1, u2 = wheels.commands([500.0, 500.0], [0.0, 3.0])
    assert np.abs(np.r_[u1, u2]).max() <= 15
    # the commanded turn survives the saturation: the wheels differ by the turn's share
    turn = np.linalg.solve(wheels.matrix, [0.0, 3.0])
    assert (u2[1] - u1[1]) == pytest.approx(turn[1] - turn[0], abs=1.0)
    assert u1[0] == u2[0] == 15


def test_bad_inputs_are_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="no waypoints"):
        check_waypoints(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="outside the field"):
        check_waypoints([[100.0, 100.0], [500.0, 100.0]])
    with pytest.raises(ValueError, match="outside the field"):
        check_waypoints([[10.0, 100.0]])
    with pytest.raises(ValueError, match="NaN"):
        check_waypoints([[np.nan, 100.0]])
    with pytest.raises(ValueError, match="horizon"):
        from paperlib.prediction import RecursivePredictor
        RecursivePredictor(horizon=0)
    with pytest.raises(ValueError, match="k_alpha"):
        WaypointFollower([[100.0, 100.0]], k_alpha=-1.0)
    with pytest.raises(ValueError, match="delay"):
        pf.follow_paths([[200.0, 150.0]], pf.path_cases(delays=(6,), seeds=[0]), [100, 100, 0])
    with pytest.raises(ValueError, match="unknown scheme"):
        pf.follow_paths([[200.0, 150.0]], pf.path_cases(schemes=("smith",), seeds=[0]),
                        [100, 100, 0])


def test_cross_track_distance_to_a_polyline():
    vertices = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    points = np.array([[5.0, 3.0], [12.0, 5.0], [-4.0, 3.0], [10.0, 0.0]])
    np.testing.assert_allclose(pf.cross_track(points, vertices), [3.0, 2.0, 5.0, 0.0])


WAYPOINTS = np.array([[300.0, 80.0], [300.0, 165.0], [80.0, 165.0]])


def test_compensated_robot_drives_the_path_and_metrics_are_consistent():
    metrics, runs = pf.delay_sweep(WAYPOINTS, [70.0, 80.0, 0.0], schemes=("predictor",),
                                   delays=(8,), seeds=[0], duration=6.0)
    row = metrics.iloc[0]
    assert row["reached_all"]
    assert row["t_wp1"] < row["t_wp2"] < row["t_wp3"] == row["t_end"]
    assert 0 < row["cross_track_rms"] <= row["cross_track_max"] < 40
    assert 1 <= row["effort_rms"] <= 15
    assert np.abs(runs.commands).max() <= 15
    assert (runs.commands == np.rint(runs.commands)).all()
    # the fed pose of the predictor runs ahead of the late camera measurement
    lead = np.hypot(*(runs.fed[:, 0, :2] - runs.measured[:, 0, :2]).T)
    assert lead[40:120].mean() > 10


def test_three_compensated_robots_swap_places_without_touching():
    start, goals = pf.swap_waypoints((240.0, 180.0), 110.0)
    cases = pf.swap_cases(schemes=("predictor",), delays=(8,), seeds=(0, 1))
    fields = len(cases) // 3
    runs = pf.follow_paths(np.tile(goals, (fields, 1, 1)), cases, np.tile(start, (fields, 1)),
                           duration=5.0, avoid=130.0, v_max=80.0)
    report = pf.overlap_report(runs)
    assert (report["overlap_samples"] == 0).all()
    assert report["all_arrived"].all()
    assert (report["min_distance_cm"] > 7.5).all()


def test_avoidance_sees_only_the_robots_of_the_same_field():
    goals = [[[300.0, 150.0]], [[300.0, 150.0]], [[300.0, 150.0]]]
    pose = np.array([[200.0, 150.0, 0.0], [240.0, 150.0, 0.0], [240.0, 150.0, 0.0]])
    # robot 0 shares its field with robot 1 (ahead of it) and not with robot 2 (same spot)
    shared = WaypointFollower(goals, 3, fields=[0, 0, 1], avoid=130.0).command(pose)
    alone = WaypointFollower(goals[:1], 1, avoid=130.0).command(pose[:1])
    apart = WaypointFollower(goals, 3, fields=[0, 1, 2], avoid=130.0).command(pose)
    assert (shared[0][0], shared[1][0]) != (alone[0][0], alone[1][0])   # robot 1 is avoided
    assert (apart[0][0], apart[1][0]) == (alone[0][0], alone[1][0])     # robot 2 never is
    single = WaypointFollower(goals[:1], 1, avoid=130.0).command(pose[2:])
    assert (shared[0][2], shared[1][2]) == (single[0][0], single[1][0])  # alone in its field
