"""Time a what-if sweep at scale: 10^4, 10^5 and 10^6 closed loops, one worker and all.

``orientation.simulate_cases`` on ``orientation.random_cases(n)`` (15 s each, metrics
only, the default memory budget), once in this process alone (``workers=1``) and
once on every core (``workers=None`` picks them for a sweep this long; here they
are asked for). For each run: the wall-clock time, the time per case, and the
peak memory summed over this process and its workers (their resident sets,
sampled every 20 ms with psutil). Beside them, python-control's time for one
closed loop of the same length (``control.feedback`` and ``control.forced_response``
of a plain PI on eq. (5)'s heading channel, one case at a time, the textbook way to
simulate one loop; the batch is checked against it on 50 such loops), and the
machine's speed
(``VirtualRobot.run``, as in ``bench_notebooks.py``).

The acceptance figures of the sweep: at 10^6 cases, peak memory under 1 GB with
the default arguments, the time per case within 1.3x of the 10^4 batch on one
worker, and two workers at least 1.6x faster than one on a 2-core machine.

Run: ``.venv/bin/python benchmarks/bench_whatif.py [--sizes 10000 100000 1000000]``
"""

import argparse
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_notebooks import reference_us_per_sample  # noqa: E402

import paperlib as pl  # noqa: E402
from paperlib import batches, orientation, paper  # noqa: E402


class PeakMemory:
    """Largest resident memory of this process plus its children, sampled in a thread."""

    def __init__(self, every=0.02):
        self.every, self.peak, self._stop = every, 0, threading.Event()
        self._me = psutil.Process()

    def _total(self):
        total = self._me.memory_info().rss
        for child in self._me.children(recursive=True):
            try:
                total += child.memory_info().rss
            except psutil.Error:
                pass
        return total

    def __enter__(self):
        self.peak = self._total()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def _run(self):
        while not self._stop.wait(self.every):
            self.peak = max(self.peak, self._total())

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self._total())
        return False


def python_control_loop(cases, model, duration):
    """Plain PI loops (no saturation) with control.feedback + forced_response, one by one."""
    import control

    n = orientation.sample_count(duration, model.dt)
    t = np.arange(n) * model.dt
    r = np.full(n, paper.STEP_SETPOINT_RAD)
    outputs = []
    for row in cases.itertuples():
        plant = model.with_changes(delay=int(row.true_delay)).theta_tf(single_input=True)
        # velocity-form PI without saturation = positional PI: (Kp + Ki) - Kp z^-1 over 1 - z^-1
        pi = control.tf([row.kp + row.ki, -row.kp], [1.0, -1.0], model.dt)
        loop = control.feedback(pi * plant, 1)
        outputs.append(control.forced_response(loop, T=t, U=r).outputs)
    return np.array(outputs)


def python_control_check(n_loops=50, duration=paper.STEP_DURATION_S):
    """python-control's seconds per loop, and its largest difference from the batch [rad]."""
    subset = orientation.random_cases(n_loops, seed=1, schemes=("none",), noise_std=0.0,
                                      gain_error=0.0, pole_error=0.0, kp_range=(5e-6, 3e-5),
                                      ki_range=(0.0, 5e-7))
    start = time.perf_counter()
    reference = python_control_loop(subset, pl.PAPER_MODEL, duration)
    per_loop = (time.perf_counter() - start) / n_loops
    _, traj = orientation.simulate_cases(pl.PAPER_MODEL, subset, duration=duration, record=True)
    return per_loop, float(np.abs(traj["theta_true"].T - reference).max())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    args = parser.parse_args(argv)
    cores = batches.available_cores()
    print(f"machine: VirtualRobot.run {reference_us_per_sample():.0f} us per sample; "
          f"{cores} cores; default memory budget {batches.MEMORY_BUDGET / 2**20:.0f} MiB")
    per_loop, agreement = python_control_check()
    print(f"python-control, one PI loop of 15 s (feedback + forced_response): "
          f"{per_loop * 1e3:.2f} ms; the batch agrees with it to {agreement:.1e} rad "
          "(50 unsaturated loops)")
    print(f"{'cases':>9} {'workers':>7} {'time [s]':>9} {'per case [us]':>13} "
          f"{'peak memory [MB]':>16} {'vs python-control':>17}")
    first = {}
    for n in args.sizes:
        cases = orientation.random_cases(n)
        for workers in dict.fromkeys((1, cores)):
            with PeakMemory() as memory:
                start = time.perf_counter()
                orientation.simulate_cases(pl.PAPER_MODEL, cases, workers=workers,
                                           progress=False)
                seconds = time.perf_counter() - start
            per_case = seconds / n
            first.setdefault(workers, per_case)
            print(f"{n:>9} {workers:>7} {seconds:>9.2f} {per_case * 1e6:>13.1f} "
                  f"{memory.peak / 1e6:>16.0f} {per_loop / per_case:>16.0f}x")
            if workers == 1:
                one = seconds
            else:
                print(f"{'':>9} {'':>7} {cores} workers are {one / seconds:.2f}x faster than one")
        del cases
    for workers, per_case in first.items():
        print(f"first size, {workers} worker(s): {per_case * 1e6:.1f} us per case (the "
              "reference of the per-case ratio)")
    print("done")


if __name__ == "__main__":
    main()
