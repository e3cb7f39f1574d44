"""Shared strategies and data makers for the identification and model tests, and the
one-case reference run of the loop tests."""

import os

import numpy as np
import pandas as pd
from hypothesis import strategies as st
from scipy import signal

from paperlib import paper
from paperlib.model import RobotModel
from paperlib.signals import prbs

DT = 0.027

# no progress bars under the tests and in the kernels nbval starts from here (the Makefile
# sets the same; this covers a bare `pytest`)
os.environ["PAPERLIB_PROGRESS"] = "0"


@st.composite
def stable_models(draw, max_delay=12):
    """Random eq. (4) models: poles p1 in [0.5, 1], p2 in [0, 0.9] (a1 + a2 <= 1)."""
    columns = {}
    for line, (low, high) in (("x", (0.01, 0.06)), ("y", (0.01, 0.06)),
                              ("theta", (0.002, 0.01))):
        p1 = draw(st.floats(0.5, 1.0))
        p2 = draw(st.floats(0.0, 0.9))
        b = [draw(st.floats(low, high)) * draw(st.sampled_from([-1.0, 1.0])) for _ in range(2)]
        columns[line] = [p1 + p2, -p1 * p2, *b]
    coefficients = pd.DataFrame(columns, index=["a1", "a2", "b1", "b2"])
    delay = draw(st.integers(1, max_delay))
    return RobotModel(coefficients, delay, DT)


def prbs_inputs(n, seed, hold=2, amplitude=10.0):
    """Two independent PRBS commands [command units]."""
    return (prbs(n, amplitude, hold=hold, seed=2 * seed + 1),
            prbs(n, amplitude, hold=hold, seed=2 * seed + 2))


def simulate_with_equation_noise(model, u1, u2, sigma, ma, seed):
    """Eq. (4) driven by coloured equation noise ``e[k] + ma[0] e[k-1] + ...``.

    ``sigma`` maps each line to the standard deviation of its white ``e``.
    """
    rng = np.random.default_rng(seed)
    n, d = len(u1), model.delay
    u1d = np.r_[np.zeros(d), u1][:n]
    u2d = np.r_[np.zeros(d), u2][:n]
    out = {}
    for line in ("theta", "x", "y"):
        a1, a2, b1, b2 = model.coefficients[line]
        if line == "theta":
            factor = 1.0
        else:
            previous = np.r_[0.0, out["theta"][:-1]]
            factor = np.cos(previous) if line == "x" else np.sin(previous)
        v = signal.lfilter([1.0, *ma], [1.0], sigma[line] * rng.standard_normal(n))
        out[line] = signal.lfilter([1.0], [1.0, -a1, -a2], (b1 * u1d + b2 * u2d) * factor + v)
    return pd.DataFrame({"t": np.arange(n) * model.dt, "u1": u1, "u2": u2,
                         "x": out["x"], "y": out["y"], "theta": out["theta"]})


def case_closed_loop(model, case, *, duration=paper.STEP_DURATION_S,
                     setpoint=paper.STEP_SETPOINT_RAD, quantise=False):
    """One row of a ``cases`` table through ``closed_loop``: the reference for a batch.

    Returns the ``paperlib.orientation.runners.closed_loop`` trajectories of the case on a
    ``ModelPlant`` (duration [s], set-point [rad], quantised commands optional).
    """
    from paperlib.orientation.cases import perturbed_model, validate_cases
    from paperlib.orientation.plants import ModelPlant
    from paperlib.orientation.runners import closed_loop

    row = validate_cases(pd.DataFrame([dict(case)]), duration).iloc[0]
    plant = ModelPlant(model, delay=int(row["true_delay"]), noise_std=row["noise_std"],
                       seed=int(row["seed"]), quantise=quantise)
    controller_model = perturbed_model(model, row["gain_error"], row["pole_error"],
                                       int(row["predictor_delay"]))
    horizon = int(row["horizon"]) if row["scheme"] != "none" else None
    return closed_loop(
        plant, row["kp"], row["ki"], row["scheme"], horizon=horizon, model=controller_model,
        weights=model.theta_input_weights(), setpoint=setpoint, duration=duration,
        disturbance=row["disturbance"], disturbance_time=row["disturbance_time"],
        output_step=row["output_step"], output_step_time=row["output_step_time"])
