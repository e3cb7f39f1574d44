"""Time every notebook, alone and two at a time, beside a measure of the machine's speed.

The run-time budgets of the notebooks (all of them together, notebook 12
alone) are wall-clock seconds, and a shared machine's speed moves: on the
project's slow 2-core machine the same pure-Python robot loop has taken from
136 to 190 us per sample on two afternoons. So this script prints, before and
after the notebooks, that loop's speed (``VirtualRobot.run`` of a 60 s PRBS
record, best of 3, the first figure of ``bench_robot.py``), and each
notebook's time in seconds and in units of the reference (seconds per us per
sample), which carry from one machine to another far better than seconds.

Each notebook runs from a fresh kernel, as ``make reproduce`` runs it (the
figures folder is written, the committed notebooks are untouched): first one
after the other, each alone on the machine, then all of them two at a time.

Run: ``.venv/bin/python benchmarks/bench_notebooks.py [--only PREFIX]``
"""

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

from reproduce import NOTEBOOKS, execute  # noqa: E402  (the runner of make reproduce)

from paperlib.robot import VirtualRobot  # noqa: E402
from paperlib.signals import prbs  # noqa: E402


def reference_us_per_sample(samples=2222, repeats=3):
    """``VirtualRobot.run`` on a 60 s PRBS record: best of ``repeats``, us per sample."""
    u1, u2 = prbs(samples, 10, hold=3, seed=1), prbs(samples, 10, hold=3, seed=2)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        VirtualRobot(seed=0).run(u1, u2)
        best = min(best, time.perf_counter() - start)
    return best / samples * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="notebooks whose name starts with this")
    args = parser.parse_args(argv)
    paths = sorted(NOTEBOOKS.glob(f"{args.only}*.ipynb"))
    if not paths:
        raise SystemExit(f"no notebook in {NOTEBOOKS.name}/ starts with {args.only!r}")

    before = reference_us_per_sample()
    print(f"reference before: VirtualRobot.run {before:.0f} us per sample")
    alone = {path: execute(path, in_place=False) for path in paths}
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as pool:       # the later, longer ones first
        list(pool.map(execute, reversed(paths), [False] * len(paths)))
    two_at_once = time.perf_counter() - start
    after = reference_us_per_sample()
    print(f"reference after:  VirtualRobot.run {after:.0f} us per sample")
    ref = (before + after) / 2

    print(f"{'notebook, alone':40s} {'s':>7s} {'s per us':>9s}")
    for path, seconds in alone.items():
        print(f"{path.name:40s} {seconds:7.1f} {seconds / ref:9.3f}")
    total = sum(alone.values())
    print(f"{'all, one after the other':40s} {total:7.1f} {total / ref:9.3f}")
    print(f"{'all, two at a time (wall-clock)':40s} {two_at_once:7.1f} {two_at_once / ref:9.3f}")


if __name__ == "__main__":
    main()
