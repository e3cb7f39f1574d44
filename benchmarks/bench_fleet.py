"""Time the robot fleet, the path-following sweep of notebook 12 and the two animations.

Three figures: one control sample of ``n`` robots stepped one by one
(``VirtualRobot.step_values``) against one sample of a ``RobotFleet`` of
``n`` (the same physics, batched with numpy), for n = 1, 10, 30, 90; the
delay sweep of notebook 12 (3 feeds x 3 dead times x 10 seeds, 8 s); and the
two GIF animations (time and size): the heading step of notebook 10 and the path
following of notebook 12. Wall-clock and CPU time
are printed side by side: on a shared machine they differ.

Run: ``.venv/bin/python benchmarks/bench_fleet.py``
"""

import tempfile
import time
from pathlib import Path

import matplotlib
import numpy as np

from paperlib.figures import animate_heading_step, animate_path
from paperlib.position import motion
from paperlib.position import runs as pf
from paperlib.robot import DEFAULT_PARAMS, VirtualRobot
from paperlib.robot.fleet import RobotFleet

matplotlib.use("Agg")
SAMPLES = 60
WAYPOINTS = np.array([[300, 80], [300, 165], [80, 165], [190, 120]], dtype=float)
START = (70.0, 80.0, 0.0)
ROBOT_PX = (DEFAULT_PARAMS.size * DEFAULT_PARAMS.px_per_m_x,
            DEFAULT_PARAMS.size * DEFAULT_PARAMS.px_per_m_y)


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def one_by_one(n):
    robots = [VirtualRobot(seed=i) for i in range(n)]
    for r in robots:
        r.reset({"x": 200, "y": 180, "theta": 0.0})
    for _ in range(SAMPLES):
        for r in robots:
            r.step_values(10, 12)


def batched(n):
    fleet = RobotFleet(n, seeds=range(n))
    fleet.reset([200, 180, 0.0])
    for _ in range(SAMPLES):
        fleet.step_values(10, 12)


def main():
    print(f"{'robots':>6} {'one by one [ms/sample]':>24} {'fleet [ms/sample]':>18}")
    for n in (1, 10, 30, 90):
        _, _, single = timed(lambda n=n: one_by_one(n))
        _, _, fleet = timed(lambda n=n: batched(n))
        print(f"{n:6d} {1000 * single / SAMPLES:24.2f} {1000 * fleet / SAMPLES:18.2f}   (CPU)")
    (metrics, runs), wall, cpu = timed(lambda: pf.delay_sweep(WAYPOINTS, START, duration=8.0))
    print(f"delay sweep of notebook 12, {len(metrics)} closed loops of 8 s: "
          f"{wall:.2f} s wall, {cpu:.2f} s CPU")
    heading = motion.heading_step_motion(motion.heading_step_gains(), duration=4.0)
    movie = {s: runs.poses(int(np.flatnonzero((runs.cases.scheme == s)
                                              & (runs.cases.delay == 16))[0]))
             for s in ("none", "predictor")}
    with tempfile.TemporaryDirectory() as folder:
        for name, make in (
                ("heading step", lambda p: animate_heading_step(heading, p, ROBOT_PX, every=4)),
                ("path following", lambda p: animate_path(movie, WAYPOINTS, START, p,
                                                          DEFAULT_PARAMS.field_px, ROBOT_PX,
                                                          every=8))):
            path = Path(folder) / "a.gif"
            frames, wall, cpu = timed(lambda make=make, path=path: make(path))
            print(f"GIF {name}: {frames} frames, {path.stat().st_size / 1e3:.0f} kB, "
                  f"{wall:.2f} s wall, {cpu:.2f} s CPU")


if __name__ == "__main__":
    main()
