"""Time the VirtualRobot: an open-loop record and closed loops on it.

The robot is a physical simulation stepped at 1 ms (27 steps per control
sample), written in plain Python because its dead times, sticking friction
and wall impacts have no vectorised form; ``paperlib.robot.fleet.RobotFleet`` is
the same physics for many robots at once with numpy. Figures: a 60 s PRBS
record through ``VirtualRobot.run`` (2,222 samples), and the 15 s heading
step of notebook 09 through ``runners.closed_loop`` on one robot (556
samples), each the best of 3; then the gain sweep of notebook 09 (285 closed
loops), which ``studies.robot_gain_sweep`` runs as one fleet batch
(``orientation.fleet_closed_loop``), beside the same 285 loops one at a time
through ``closed_loop`` (estimated from the single-loop figure, or timed with
``--per-run``). The closed loop steps the robot through ``step_values``; the
Series interface (``step``, ``true_pose``) is timed beside it, through a
wrapper that hides the fast path.

Run: ``.venv/bin/python benchmarks/bench_robot.py [--per-run]``
"""

import argparse
import time
from types import SimpleNamespace

import numpy as np

from paperlib import studies
from paperlib.model import PAPER_MODEL
from paperlib.orientation import runners
from paperlib.orientation.tuning import integrating_gain, simc_integral_gain
from paperlib.robot import VirtualRobot
from paperlib.signals import prbs

REPEATS = 3


def series_only(robot):
    """The robot seen only through reset / step / true_pose (no tuple fast path)."""
    return SimpleNamespace(dt=robot.dt, reset=robot.reset, step=robot.step,
                           true_pose=robot.true_pose)


def best_of(fn):
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main(per_run=False):
    n = 2222
    u1, u2 = prbs(n, 10, hold=3, seed=1), prbs(n, 10, hold=3, seed=2)
    t_run = best_of(lambda: VirtualRobot(seed=0).run(u1, u2))
    print(f"VirtualRobot.run, {n} samples (60 s):        {t_run:.3f} s "
          f"({t_run / n * 1e6:.0f} us per sample)")

    kw = dict(kp=0.025, ki=2e-5, scheme="predictor", horizon=5, seed=0)
    t_fast = best_of(lambda: runners.closed_loop(VirtualRobot(seed=0), **kw))
    t_slow = best_of(lambda: runners.closed_loop(series_only(VirtualRobot(seed=0)), **kw))
    print(f"closed_loop on the robot, 15 s, step_values: {t_fast:.3f} s")
    print(f"closed_loop on the robot, 15 s, Series step: {t_slow:.3f} s ({t_slow / t_fast:.1f}x)")

    grid = dict(kp_grid=np.geomspace(0.008, 0.064, 19), seeds=range(5), horizons=(5, 7),
                factors=(64.0,))
    start = time.perf_counter()
    table, _ = studies.robot_gain_sweep(**grid)
    t_sweep = time.perf_counter() - start
    runs = len(table) * len(grid["seeds"])
    print(f"robot_gain_sweep of notebook 09, {runs} loops, one fleet batch: {t_sweep:.2f} s "
          f"({t_sweep / runs * 1e3:.1f} ms per loop)")
    if per_run:
        start = time.perf_counter()
        per_run_sweep(table, grid["seeds"])
        t_each = time.perf_counter() - start
        print(f"the same {runs} loops one at a time through closed_loop:  {t_each:.2f} s "
              f"({t_each / runs * 1e3:.0f} ms per loop): {t_each / t_sweep:.0f}x the batch")
    else:
        print(f"the same {runs} loops one at a time (estimated, {runs} x the 15 s figure): "
              f"{runs * t_fast:.1f} s: {runs * t_fast / t_sweep:.0f}x the batch "
              "(time it with --per-run)")


def per_run_sweep(table, seeds):
    """The sweep's loops one by one on fresh robots, as robot_trials ran them before the fleet."""
    gain = integrating_gain(PAPER_MODEL)
    for row in table.itertuples():
        ki = simc_integral_gain(row.kp, gain, row.factor)
        horizon = None if row.scheme == "none" else int(row.horizon)
        for seed in seeds:
            runners.closed_loop(VirtualRobot(seed=seed), row.kp, ki, row.scheme, horizon=horizon,
                              seed=seed)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-run", action="store_true",
                        help="also time the sweep's loops one at a time (about 40 s)")
    main(parser.parse_args().per_run)
