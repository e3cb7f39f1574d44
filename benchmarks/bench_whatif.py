"""Time the batched closed-loop simulator against python-control in a Python loop.

10,000 random cases with the model-based predictor, 15 s each (556 samples),
through :func:`paperlib.orientation.runners.simulate_cases` (best of 3); and a subset of
plain-PI cases through python-control: the closed loop built with
``control.feedback`` of the PI and the delayed theta channel, run with
``control.forced_response``, one case at a time, scaled to 10,000.

Run: ``.venv/bin/python benchmarks/bench_whatif.py``
"""

import time

import control
import numpy as np

from paperlib import paper
from paperlib.model import PAPER_MODEL
from paperlib.orientation import cases as case_tables
from paperlib.orientation import runners

N_CASES = 10_000
N_SUBSET = 50
REPEATS = 3


def python_control_loop(cases, model, duration):
    """Plain PI loops (no saturation) with control.feedback + forced_response, one by one."""
    n = int(round(duration / model.dt))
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


def main():
    duration = paper.STEP_DURATION_S
    cases = case_tables.random_cases(N_CASES, seed=0, schemes=("predictor",))
    n_steps = int(round(duration / PAPER_MODEL.dt))
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = runners.simulate_cases(PAPER_MODEL, cases, duration=duration).metrics
        times.append(time.perf_counter() - start)
    batch = min(times)

    subset = case_tables.random_cases(N_SUBSET, seed=1, schemes=("none",), noise_std=0.0,
                                 gain_error=0.0, pole_error=0.0, kp_range=(0.005, 0.03),
                                 ki_range=(0.0, 0.0005))
    start = time.perf_counter()
    reference = python_control_loop(subset, PAPER_MODEL, duration)
    per_case_pc = (time.perf_counter() - start) / N_SUBSET

    # sanity: the same plain loops through the batch agree with python-control (unsaturated)
    _, traj = runners.simulate_cases(PAPER_MODEL, subset.assign(kp=subset.kp * 1e-3,
                                                                ki=subset.ki * 1e-3),
                                    duration=duration, record=True)
    check = python_control_loop(subset.assign(kp=subset.kp * 1e-3, ki=subset.ki * 1e-3),
                                PAPER_MODEL, duration)
    agreement = np.abs(traj["theta_true"].T - check).max()

    per_case_batch = batch / N_CASES
    print(f"cases: {N_CASES} x {duration:g} s ({n_steps} samples), scheme=predictor, "
          f"with noise and model errors; stable {result['stable'].mean():.0%}")
    print(f"paperlib.orientation.runners.simulate_cases: {batch:.3f} s total (best of {REPEATS}), "
          f"{per_case_batch * 1e6:.1f} us per case")
    print(f"python-control feedback + forced_response loop ({N_SUBSET} plain-PI cases): "
          f"{per_case_pc * 1e3:.2f} ms per case, {per_case_pc * N_CASES:.1f} s scaled to "
          f"{N_CASES}")
    print(f"ratio (python-control / batch, per case): {per_case_pc / per_case_batch:.0f}x")
    print(f"batch vs python-control on {N_SUBSET} unsaturated plain loops: max |diff| = "
          f"{agreement:.2e} rad; reference computed: {reference.shape}")
    print(f"targets: < 1 s for {N_CASES} cases: {'met' if batch < 1 else 'NOT met'}; "
          f">= 100x per case: {'met' if per_case_pc / per_case_batch >= 100 else 'NOT met'}")


if __name__ == "__main__":
    main()
