"""Time the VirtualRobot: an open-loop record and closed loops on it.

The robot is a physical simulation stepped at 1 ms (27 steps per control
sample), written in plain Python because its dead times, sticking friction
and wall impacts have no vectorised form. Two figures: a 60 s PRBS record
through ``VirtualRobot.run`` (2,222 samples), and the 15 s heading step of
notebook 08 through ``loops.closed_loop`` (556 samples), each the best of
3; plus the gain sweep of notebook 08 (285 closed loops). The closed loop
steps the robot through ``step_values``; the Series interface (``step``,
``true_pose``) is timed beside it, through a wrapper that hides the fast path.

Run: ``.venv/bin/python benchmarks/bench_robot.py``
"""

import time
from types import SimpleNamespace

import numpy as np

from paperlib import experiments, loops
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


def main():
    n = 2222
    u1, u2 = prbs(n, 10, hold=3, seed=1), prbs(n, 10, hold=3, seed=2)
    t_run = best_of(lambda: VirtualRobot(seed=0).run(u1, u2))
    print(f"VirtualRobot.run, {n} samples (60 s):        {t_run:.3f} s "
          f"({t_run / n * 1e6:.0f} us per sample)")

    kw = dict(kp=0.025, ki=2e-5, scheme="predictor", horizon=5, seed=0)
    t_fast = best_of(lambda: loops.closed_loop(VirtualRobot(seed=0), **kw))
    t_slow = best_of(lambda: loops.closed_loop(series_only(VirtualRobot(seed=0)), **kw))
    print(f"closed_loop on the robot, 15 s, step_values: {t_fast:.3f} s")
    print(f"closed_loop on the robot, 15 s, Series step: {t_slow:.3f} s ({t_slow / t_fast:.1f}x)")

    start = time.perf_counter()
    table, _ = experiments.robot_gain_sweep(np.geomspace(0.008, 0.064, 19), range(5),
                                            horizons=(5, 7), factors=(64.0,))
    t_sweep = time.perf_counter() - start
    print(f"robot_gain_sweep of notebook 08, {len(table) * 5} loops:   {t_sweep:.2f} s "
          f"({t_sweep / (len(table) * 5) * 1e3:.0f} ms per loop)")


if __name__ == "__main__":
    main()
