"""The swap on many geometries (paperlib.position.swap), the field report it rests on, the
feeds' comparison table and the time stamps of the swap figure."""

import itertools

import matplotlib
import numpy as np
import pandas as pd
import pytest

from paperlib import datasets
from paperlib.figures import plot_swap
from paperlib.position import (
    compare_feeds,
    follow_paths,
    goal_patterns,
    overlap_report,
    swap_cases,
    swap_failures,
    swap_geometries,
    swap_study,
    swap_waypoints,
)
from paperlib.robot import DEFAULT_PARAMS, footprints_overlap

matplotlib.use("Agg")
LAW = dict(k_rho=2.0, k_alpha=4.0, v_max=80.0, radius=15.0, command_limit=15)


def test_goal_patterns_are_the_opposite_points_rotations_and_pairwise_swaps():
    names = [name for name, _ in goal_patterns(3)]
    assert names == ["opposite", "rotate 1", "rotate 2", "swap 1-2", "swap 1-3", "swap 2-3"]
    for _, perm in goal_patterns(4)[1:]:
        assert sorted(perm) == list(range(4)) and perm != tuple(range(4))
    with pytest.raises(ValueError, match="robots"):
        goal_patterns(1)


def test_geometries_are_drawn_from_the_seed_and_hold_every_pattern():
    geo = swap_geometries(12, seed=3)
    again = swap_geometries(12, seed=3)
    np.testing.assert_array_equal(geo.starts, again.starts)
    assert not np.array_equal(geo.starts, swap_geometries(12, seed=4).starts)
    assert geo.starts.shape == (12, 3, 3) and geo.goals.shape == (12, 3, 1, 2)
    assert geo.table.pattern.value_counts().eq(2).all() and len(set(geo.table.pattern)) == 6
    assert len({tuple(np.round(s[:, :2].ravel(), 6)) for s in geo.starts}) == 12   # distinct
    aspect = DEFAULT_PARAMS.px_per_m_x / DEFAULT_PARAMS.px_per_m_y
    for g, row in geo.table.iterrows():
        start, goal = geo.starts[g, :, :2], geo.goals[g, :, 0]
        if row.pattern == "opposite":
            np.testing.assert_allclose(goal, 2 * row[["centre_x", "centre_y"]].to_numpy(float)
                                       - start)
        else:                                           # the starts, permuted
            assert sorted(map(tuple, np.round(goal, 9))) == sorted(map(tuple, np.round(start, 9)))
        moving = np.hypot(*(goal - start).T) > 1e-9
        heading = np.arctan2((goal - start)[:, 1] * aspect, (goal - start)[:, 0])
        np.testing.assert_allclose(geo.starts[g, moving, 2], heading[moving])
        iso = start * [1.0, aspect]
        closest = min(np.hypot(*(iso[a] - iso[b])) for a, b in itertools.combinations(range(3), 2))
        assert closest == pytest.approx(row.closest_start) and closest > 100


def test_geometries_refuse_what_cannot_be_drawn():
    with pytest.raises(ValueError, match="count"):
        swap_geometries(0, seed=0)
    with pytest.raises(ValueError, match="min_gap"):
        swap_geometries(3, seed=0, min_gap=2.5)
    with pytest.raises(ValueError, match="radius"):
        swap_geometries(3, seed=0, radius=(120.0, 90.0))


def test_swap_study_runs_every_geometry_with_and_without_the_rule():
    geo = swap_geometries(2, seed=0)
    report, runs = swap_study(geo, avoid=130.0, schemes=("predictor",), delays=(8,), seed=5,
                              duration=5.0, **LAW)
    assert len(report) == 4 and len(runs.cases) == 12
    assert report.rule.tolist() == [True, False, True, False]
    assert report.pattern.tolist() == ["opposite", "opposite", "rotate 1", "rotate 1"]
    assert set(report.seed) == {500, 600}                       # seed + geometry, robot 0
    with_rule = report[report.rule]
    assert (with_rule.overlap_samples == 0).all() and with_rule.all_arrived.all()
    # each robot starts at its own start and drives to its own goal
    for _, g in runs.cases.groupby("field"):
        geometry = int(g.geometry.iloc[0])
        np.testing.assert_allclose(runs.start[g.index], geo.starts[geometry])
        np.testing.assert_allclose(runs.paths[g.index], geo.goals[geometry])
    fails = swap_failures(report)
    assert fails.loc[(True, 8, "predictor"), "fields"] == 2
    assert fails.loc[(True, 8, "predictor"), "failed"] == 0


def test_swap_study_and_failures_refuse_bad_input():
    geo = swap_geometries(1, seed=0)
    with pytest.raises(ValueError, match="SwapGeometries"):
        swap_study((geo.starts, geo.goals), avoid=130.0)
    with pytest.raises(ValueError, match="avoid"):
        swap_study(geo, avoid=0.0)
    with pytest.raises(ValueError, match="swap_study"):
        swap_failures(pd.DataFrame({"field": [0]}))


def test_overlap_report_matches_the_pair_by_pair_count_and_carries_extra_columns():
    start, goals = swap_waypoints((240.0, 180.0), 110.0)
    cases = swap_cases(schemes=("none",), delays=(16,), seeds=(0, 1)).assign(avoid=130.0,
                                                                          tag="x")
    runs = follow_paths(np.tile(goals, (2, 1, 1)), cases, np.tile(start, (2, 1)), duration=3.0,
                        **LAW)
    report = overlap_report(runs)
    assert report.tag.tolist() == ["x", "x"]
    for row in report.itertuples():
        idx = runs.cases.index[runs.cases.field == row.field]
        touching = np.zeros(len(runs.t), dtype=bool)
        closest = np.inf
        for a, b in itertools.combinations(idx, 2):
            touching |= footprints_overlap(runs.true[:, a], runs.true[:, b])
            gap = np.hypot((runs.true[:, a, 0] - runs.true[:, b, 0]) / DEFAULT_PARAMS.px_per_m_x,
                           (runs.true[:, a, 1] - runs.true[:, b, 1]) / DEFAULT_PARAMS.px_per_m_y)
            closest = min(closest, gap.min())
        assert row.overlap_samples == touching.sum() > 0
        assert row.min_distance_cm == pytest.approx(100 * closest)


def test_compare_feeds_gives_the_noise_gain_and_error_of_each_predictor():
    record = datasets.load("validation_trajectory")
    table, feeds = compare_feeds(record, {"q small": {"x": 0.01, "y": 0.01, "theta": 0.001}},
                                 samples=400)
    assert list(table.index) == ["eq. (5) predictor", "observer predictor", "observer, q small"]
    assert set(table.columns.get_level_values(0)) == {"noise gain", "RMSE 7 ahead"}
    # the paper's predictor passes more noise than the observer on every output
    assert (table["noise gain"].iloc[0] > table["noise gain"].iloc[1]).all()
    assert set(feeds) == set(table.index)
    with pytest.raises(ValueError, match="validation_trajectory"):
        compare_feeds(record.drop(columns="u1"))


def test_swap_figure_stamps_each_footprint_with_its_time():
    t = np.arange(113) * 0.027                                 # 3.02 s
    poses = np.zeros((113, 2, 3))
    poses[:, 0, 0] = np.linspace(150, 300, 113)
    poses[:, 1, 0] = np.linspace(300, 150, 113)
    poses[..., 1] = 180.0
    goals = [[300.0, 180.0], [150.0, 180.0]]
    fig = plot_swap({"a": poses, "b": poses}, goals, (480, 360), (39.0, 32.0), t=t)
    labels = [a.get_text() for ax in fig.axes for a in ax.texts]
    assert sorted(labels) == sorted(["0", "1", "2", "3"] * 4)      # 2 panels x 2 robots
    fig = plot_swap({"a": poses}, {"a": goals}, (480, 360), (39.0, 32.0), t=t,
                    stamps=(0.5, 1.5))
    assert sorted(a.get_text() for a in fig.axes[0].texts) == ["0.5", "0.5", "1.5", "1.5"]
    with pytest.raises(ValueError, match="stamps"):
        plot_swap({"a": poses}, goals, (480, 360), (39.0, 32.0), t=t, stamps=(5.0,))
