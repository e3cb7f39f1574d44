"""What if...? Sweeps beyond the paper: stability maps, delay mismatch, estimator bias.

Each sweep is one batch of :func:`paperlib.orientation.runners.simulate_cases` (or a
Monte Carlo of the estimators) and returns a tidy table that the
``plot_*`` functions of :mod:`paperlib.figures` draw.
"""

import itertools

import numpy as np
import pandas as pd

from .. import paper
from ..model import PAPER_MODEL
from ..orientation.cases import make_cases
from ..orientation.runners import simulate_cases
from ..orientation.stability import critical_kp, loop_poles, spectral_radius
from ..signals import prbs

__all__ = ["bias_summary", "delay_mismatch", "estimator_bias", "loop_response_and_poles",
           "prediction_noise_gain", "simulate_coloured", "stability_map", "what_if_summary"]


def stability_map(model, kp_grid, ki_grid, schemes=("none", "predictor"), horizon=None,
                  true_delay=None, gain_error=0.0, pole_error=0.0,
                  duration=paper.STEP_DURATION_S):
    """Every (Kp, Ki) pair of a grid for each scheme: stability and step metrics.

    One batch of :func:`paperlib.orientation.simulate_cases` (noiseless, unquantised set-point
    steps); the controller's model is the plant up to ``gain_error`` and
    ``pole_error`` and keeps the plant's delay, while the plant may have
    ``true_delay``.

    Parameters
    ----------
    model : RobotModel
        Plant and (nominal) controller model.
    kp_grid : array_like
        Proportional gains [u per rad].
    ki_grid : array_like
        Integral gains [u per rad per sample].
    schemes : sequence of str
        Schemes to map.
    horizon : int, optional
        Predictor horizon (default ``Dm - 1``).
    true_delay : int, optional
        The plant's delay [samples] (default the model's).
    gain_error, pole_error : float
        Errors of the controller's model (see :mod:`paperlib.orientation.cases`).
    duration : float
        Length of each step [s].

    Returns
    -------
    pandas.DataFrame
        :func:`paperlib.orientation.simulate_cases`' metrics table plus ``spectral_radius``; one row
        per scheme, Kp and Ki.
    """
    kp_grid = np.atleast_1d(np.asarray(kp_grid, dtype=float))
    ki_grid = np.atleast_1d(np.asarray(ki_grid, dtype=float))
    if kp_grid.size == 0 or ki_grid.size == 0 or len(schemes) == 0:
        raise ValueError("kp_grid, ki_grid and schemes must not be empty.")
    combos = list(itertools.product(schemes, kp_grid, ki_grid))
    scheme, kp, ki = (np.array(v) for v in zip(*combos, strict=True))
    cases = make_cases(model, true_delay=model.delay if true_delay is None else int(true_delay),
                       gain_error=gain_error, pole_error=pole_error,
                       scheme=scheme.astype(object), kp=kp.astype(float), ki=ki.astype(float),
                       horizon=np.nan if horizon is None else int(horizon))
    result = simulate_cases(model, cases, duration=duration).metrics
    result["spectral_radius"] = spectral_radius(model, cases)
    return result


def delay_mismatch(model, controllers, mismatches, gain_errors=(0.0,), horizon=None,
                   duration=paper.STEP_DURATION_S):
    """Set-point steps when the plant's delay differs from the one the controller assumes.

    The controller's model keeps ``model.delay`` (``Dm``); the plant has
    ``D = Dm + mismatch``. Each controller runs with its own scheme and
    gains, for every mismatch and model gain error, in one
    :func:`paperlib.orientation.runners.simulate_cases` batch (noiseless, unquantised).

    Parameters
    ----------
    model : RobotModel
        Plant and controller model.
    controllers : mapping
        ``{label: (scheme, kp, ki)}``, gains in [u per rad], [u per rad per sample].
    mismatches : array_like of int
        ``D - Dm`` [samples]; ``Dm + mismatch`` must be >= 1.
    gain_errors : sequence of float
        Errors of the model's ``b1T, b2T`` (see :func:`paperlib.orientation.cases.perturbed_model`).
    horizon : int, optional
        Predictor horizon (default ``Dm - 1``).
    duration : float
        Length of each step [s].

    Returns
    -------
    pandas.DataFrame
        :func:`paperlib.orientation.simulate_cases`' metrics table plus ``controller`` (the label),
        ``mismatch`` and ``spectral_radius``.
    """
    mismatches = np.atleast_1d(np.asarray(mismatches))
    if mismatches.size == 0 or (mismatches != np.round(mismatches)).any():
        raise ValueError("mismatches must be a non-empty list of whole numbers of samples.")
    d = model.delay
    if (d + mismatches < 1).any():
        raise ValueError(f"a mismatch below {1 - d} gives the plant a delay < 1 sample; "
                         f"use mismatches >= {1 - d}.")
    if not controllers:
        raise ValueError("controllers is empty; give {label: (scheme, kp, ki)}, e.g. with "
                         "the gains of paperlib.orientation.tuning.tune_pi.")
    rows = [(label, s, float(kp), float(ki), int(m), float(g))
            for label, (s, kp, ki) in controllers.items() for m in mismatches for g in gain_errors]
    label, scheme, kp, ki, m, ge = (np.array(v) for v in zip(*rows, strict=True))
    cases = make_cases(model, scheme=scheme.astype(object), kp=kp, ki=ki, true_delay=d + m,
                       horizon=np.nan if horizon is None else int(horizon), gain_error=ge,
                       controller=label.astype(object), mismatch=m)
    result = simulate_cases(model, cases, duration=duration).metrics
    result["spectral_radius"] = spectral_radius(model, cases)
    return result



def simulate_coloured(model, u1, u2, noise_level, noise_ma=(0.8, 0.3), seed=0):
    """Data from eq. (4) with coloured (moving-average) equation noise on every line.

    Each line ``c`` gets ``v_k = s_c (e_k + c1 e_{k-1} + c2 e_{k-2})`` added to
    its right-hand side, ``e`` white unit normal (``numpy.random.default_rng(seed)``),
    ``s_c = noise_level * std(b1 u1 + b2 u2)`` of that line (so the level is
    the ratio of noise to input forcing, the same for x [px], y [px] and
    theta [rad]). This is the noise model that extended least squares
    estimates and that biases least squares.

    Parameters
    ----------
    model : RobotModel
    u1, u2 : array_like
        Commands [command units].
    noise_level : float
        Noise-to-forcing ratio (>= 0).
    noise_ma : tuple of float
        ``(c1, c2)`` of the moving-average colouring.
    seed : int

    Returns
    -------
    pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    """
    u1 = np.asarray(u1, dtype=float)
    u2 = np.asarray(u2, dtype=float)
    if not (np.isfinite(noise_level) and noise_level >= 0):
        raise ValueError(f"noise_level must be >= 0, got {noise_level!r}.")
    n, d = len(u1), model.delay
    rng = np.random.default_rng(seed)
    u1d = np.r_[np.zeros(d), u1][:n]
    u2d = np.r_[np.zeros(d), u2][:n]
    from scipy import signal  # on first use: importing scipy.signal costs seconds

    ma = np.r_[1.0, np.asarray(noise_ma, dtype=float)]
    noise = {}
    for c in ("theta", "x", "y"):            # the draw order of the shipped studies
        a1, a2, b1, b2 = model.coefficients[c]
        scale = noise_level * np.std(b1 * u1d + b2 * u2d)
        noise[c] = scale * signal.lfilter(ma, [1.0], rng.standard_normal(n))
    return model.simulate(u1, u2, equation_noise=pd.DataFrame(noise))


def estimator_bias(model=PAPER_MODEL, noise_levels=(0.0, 0.5, 1.0), seeds=range(10),
                   n_samples=1500, amplitude=10.0, hold=2, noise_ma=(0.8, 0.3),
                   iterations=10, noise_order=2):
    """Monte Carlo of least squares against extended least squares under coloured noise.

    For every noise level and seed: two independent PRBS (``paperlib.signals.prbs``,
    seeds ``2 seed`` and ``2 seed + 1``), data from :func:`simulate_coloured`,
    then :func:`paperlib.identify.fit_ls` and :func:`paperlib.identify.fit_els`
    with the model's delay. A loop over the runs: each is a separate
    estimation.

    Parameters
    ----------
    model : RobotModel
        The true model (default eq. 5).
    noise_levels : sequence of float
        Noise-to-forcing ratios (see :func:`simulate_coloured`).
    seeds : iterable of int
        Monte Carlo seeds.
    n_samples : int
        Samples per record.
    amplitude : float
        PRBS level [command units].
    hold : int
        PRBS bit length [samples].
    noise_ma : tuple of float
        Moving-average colouring of the noise.
    iterations, noise_order : int
        Passed to ``fit_els``.

    Returns
    -------
    pandas.DataFrame
        Long table: ``noise_level, seed, method`` (``"ls"``, ``"els"``),
        ``line`` (x, y, theta), ``coefficient`` (a1, a2, b1, b2), ``true``,
        ``estimate``, ``error`` (estimate - true) and ``relative_error``.
    """
    from ..identify import fit_els, fit_ls

    truth = model.coefficients
    rows = []
    for level in noise_levels:
        for seed in seeds:
            u1 = prbs(n_samples, amplitude, hold=hold, seed=2 * seed)
            u2 = prbs(n_samples, amplitude, hold=hold, seed=2 * seed + 1)
            data = simulate_coloured(model, u1, u2, level, noise_ma, seed)
            fits = {"ls": fit_ls(data, delay=model.delay),
                    "els": fit_els(data, delay=model.delay, iterations=iterations,
                                   noise_order=noise_order)}
            for method, fit in fits.items():
                est = fit.coefficients.loc[truth.index, truth.columns]
                for line in truth.columns:
                    for name in truth.index:
                        true, value = float(truth.loc[name, line]), float(est.loc[name, line])
                        rows.append((float(level), int(seed), method, line, name, true, value))
    table = pd.DataFrame(rows, columns=["noise_level", "seed", "method", "line", "coefficient",
                                        "true", "estimate"])
    table["error"] = table["estimate"] - table["true"]
    table["relative_error"] = table["error"] / table["true"].abs()
    return table


def bias_summary(table):
    """Mean and spread of the coefficient errors of :func:`estimator_bias`.

    Returns
    -------
    pandas.DataFrame
        Index ``noise_level, method, line, coefficient``; columns ``bias``
        (mean error), ``std`` and ``t`` (bias over its standard error).
    """
    g = table.groupby(["noise_level", "method", "line", "coefficient"])["error"]
    out = pd.DataFrame({"bias": g.mean(), "std": g.std(ddof=1), "runs": g.size()})
    out["t"] = out["bias"] / (out["std"] / np.sqrt(out["runs"]))
    return out



def loop_response_and_poles(model, kp, ki, *, predictor=True, horizon=None, true_delay=None,
                            assumed_delay=None, gain_error=0.0, duration=paper.STEP_DURATION_S,
                            n_gains=120):
    """One loop's set-point step and its closed-loop poles as Kp sweeps beyond the limit.

    What :func:`paperlib.figures.plot_response_and_locus` draws (and the
    interactive panel redraws).

    Parameters
    ----------
    model : RobotModel
        The plant (eq. 5 for the paper).
    kp : float
        Proportional gain [u per rad].
    ki : float
        Integral gain [u per rad per sample].
    predictor : bool
        With the predictor of section 5 (else the PI alone).
    horizon : int, optional
        Steps predicted (default ``Dm - 1``, the full horizon; clipped to ``Dm``).
    true_delay : int, optional
        The plant's delay D [samples] (default the model's).
    assumed_delay : int, optional
        The delay Dm of the predictor's model [samples] (default the model's).
    gain_error : float
        Relative error of the predictor model's input gains.
    duration : float
        Length of the simulated step [s] (the metrics use all of it).
    n_gains : int
        Gains on the traced locus.

    Returns
    -------
    dict
        ``metrics`` (the row of :func:`paperlib.orientation.runners.simulate_cases`), ``t``
        [s], ``theta_true`` and ``theta_fed`` [rad], ``critical_kp`` [u per
        rad] (:func:`paperlib.orientation.stability.critical_kp`, ``inf`` if stable up to
        10), ``gains`` [u per rad] and ``poles`` (``(n_gains, M)``, for
        ``Kp`` from 0 to 1.5 times the limit), ``poles_now`` (at ``kp``) and
        ``predictor`` (bool).
    """
    dm = model.delay if assumed_delay is None else int(assumed_delay)
    h = np.nan if horizon is None else min(int(horizon), dm)
    case = make_cases(model, true_delay=model.delay if true_delay is None else int(true_delay),
                      predictor_delay=dm, horizon=h, kp=float(kp), ki=float(ki),
                      gain_error=float(gain_error),
                      scheme="predictor" if predictor else "none")
    run = simulate_cases(model, case, duration=duration, record=True)
    k_c = float(critical_kp(model, case, kp_max=10.0)[0])
    top = 1.5 * k_c if np.isfinite(k_c) else 3.0 * max(float(kp), 1e-3)
    gains = np.linspace(0.0, top, int(n_gains))
    poles = loop_poles(model, case.loc[[0] * gains.size].reset_index(drop=True).assign(kp=gains))
    return {"metrics": run.metrics.iloc[0], "t": run.t, "theta_true": run.theta_true[:, 0],
            "theta_fed": run.theta_fed[:, 0], "critical_kp": k_c, "gains": gains,
            "poles": poles, "poles_now": loop_poles(model, case)[0],
            "predictor": bool(predictor)}


def prediction_noise_gain(model, process_stds, measurement_std, horizon=None):
    """White camera noise on the heading prediction, per unit of noise, in closed form.

    With no input the filtered state of the theta line obeys
    ``s_k = F s_{k-1} + M z_k``, ``F = (I - M C) A`` (``A`` the companion matrix
    of ``a1, a2``, ``C = [1, 0]``, ``M`` the gain of
    :func:`paperlib.prediction.observer.steady_state_gain`), and the ``h``-step
    prediction is ``C A^h s_k``. Its response to white noise of unit variance
    has the standard deviation ``sqrt(sum_k (C A^h F^k M)^2) = sqrt(C A^h X (C A^h)^T)``
    with ``X = F X F^T + M M^T`` (a discrete Lyapunov equation,
    :func:`scipy.linalg.solve_discrete_lyapunov`). The paper's
    predictor is ``M = [1, 0]`` (it takes the measurements as the state), for
    which this is ``sqrt(alpha^2 + beta^2)`` of
    :func:`paperlib.orientation.controller.predictor_coefficients`.

    Parameters
    ----------
    model : RobotModel
        The theta line (``a1, a2``) and the delay (``h = D - 1`` by default).
    process_stds : mapping
        ``{label: q}``: the observer's unknown push per sample [rad]; ``None``
        for the paper's predictor.
    measurement_std : float
        Camera noise the observer assumes [rad].
    horizon : int, optional
        Steps predicted (default ``D - 1``).

    Returns
    -------
    pandas.DataFrame
        Indexed by label: ``process_std`` [rad], ``gain_M0``, ``gain_M1`` (the
        observer's gain ``M``) and ``noise_gain`` [-].
    """
    from scipy.linalg import solve_discrete_lyapunov

    from ..orientation.controller import channel_terms
    from ..prediction.observer import steady_state_gain

    a1, a2, _, d = channel_terms(model)
    h = d - 1 if horizon is None else int(horizon)
    if h < 0:
        raise ValueError(f"horizon must be a whole number of samples >= 0, got {horizon!r}.")
    if not process_stds:
        raise ValueError("process_stds is empty; give {label: q}, None for the paper's predictor.")
    A = np.array([[a1, a2], [1.0, 0.0]])
    row = np.linalg.matrix_power(A, h)[0]
    rows = {}
    for label, q in process_stds.items():
        M = np.array([1.0, 0.0]) if q is None else steady_state_gain(a1, a2, float(q),
                                                                     float(measurement_std))
        F = (np.eye(2) - np.outer(M, [1.0, 0.0])) @ A
        total = float(row @ solve_discrete_lyapunov(F, np.outer(M, M)) @ row)
        rows[label] = {"process_std": np.nan if q is None else float(q), "gain_M0": M[0],
                       "gain_M1": M[1], "noise_gain": np.sqrt(total)}
    return pd.DataFrame(rows).T


def what_if_summary(*, limits, near, mismatch, bias_table, robot, delay, n_seeds,
                    notebook="09_what_if"):
    """The numbers of notebook 09 beside the paper's, as a :class:`paperlib.datasets.Summary`.

    Parameters
    ----------
    limits : pandas.DataFrame
        :func:`paperlib.orientation.critical_gain_table` over the delays (with ``1`` and ``delay``).
    near : pandas.DataFrame
        The same table around ``delay`` (delay - 1 .. delay + 1).
    mismatch : pandas.DataFrame
        :func:`delay_mismatch` with the controller ``"PI + predictor, tuned"``.
    bias_table : pandas.DataFrame
        :func:`bias_summary`.
    robot : pandas.DataFrame
        :func:`paperlib.studies.trial_summary` of the robot trials, indexed by
        ``model, scheme``, with the ``"eq. (5)"`` loops ``predictor`` and
        ``observer`` (and optionally those of an identified model ``"PEM"``).
    delay : int
        The model's delay [samples].
    n_seeds : int
        Records per noise level of the estimator Monte Carlo.
    notebook : str
        Name of the record.

    Returns
    -------
    paperlib.datasets.summary.Summary
        Call ``.write()`` to store it.
    """
    from ..datasets.summary import Summary

    row = limits.set_index("delay").loc[delay]
    at = mismatch.set_index(["controller", "mismatch", "gain_error"])["iae"]
    top = bias_table.index.get_level_values("noise_level").max()
    theta_a1 = bias_table.xs((top, "theta", "a1"), level=("noise_level", "line", "coefficient"))
    rec = Summary(notebook)
    rec.add("critical gain with delay (monic locus, z^-7)", paper.CRITICAL_GAIN_WITH_DELAY,
            round(row.locus_gain_paper, 4), "", f"d = {delay}; {row.locus_gain:.4f} with "
            f"z^-{delay - 2}")
    rec.add("critical gain without delay", paper.CRITICAL_GAIN_NO_DELAY,
            round(float(limits.set_index("delay").locus_gain_paper.loc[1]), 4), "",
            "eq. (6) with no delay")
    rec.add("largest Kp, PI alone", None, round(row.kp_plain, 4), "u/rad", f"D = {delay}")
    rec.add("largest Kp, PI + predictor", None, round(row.kp_predictor, 4), "u/rad",
            "full horizon")
    rec.add("largest Kp, predictor one sample off", None,
            round(float(near.kp_predictor_fixed.min()), 4), "u/rad", "model delay kept")
    label = "PI + predictor, tuned"
    rec.add("IAE tuned predictor, right / one sample off", None,
            f"{at[(label, 0, 0.0)]:.3f} / {at[(label, 1, 0.0)]:.3f}", "rad s", "1 rad step, 15 s")
    rec.add("bias of theta a1, LS / ELS", None,
            f"{theta_a1.loc['ls', 'bias']:.4f} / {theta_a1.loc['els', 'bias']:.4f}", "",
            f"noise level {top}, {n_seeds} records")
    eq5 = robot.loc["eq. (5)"]
    runs = int(eq5["runs"].min())
    rec.add("robot, median IAE observer / paper's predictor", None,
            f"{eq5.loc['observer', 'iae']:.3f} / {eq5.loc['predictor', 'iae']:.3f}", "rad s",
            f"0.02 rad camera, {runs} seeds")
    variance = eq5["command_variance"]
    rec.add("robot, median command variance observer / paper's predictor", None,
            f"{variance['observer'] / variance['predictor']:.2f}", "-",
            f"u from 5 s on, {runs} seeds")
    ratio = eq5["settling_ratio"]
    rec.add("robot, settling ratio PI alone / loop: predictor, observer", None,
            f"{ratio['predictor']:.2f}, {ratio['observer']:.2f}", "-", f"medians over {runs} seeds")
    if "PEM" in robot.index.get_level_values(0):
        pem = robot.loc["PEM"]
        shown = [s for s in ("none", "predictor", "smith") if s in pem.index and s in eq5.index]
        rec.add("robot, median IAE with the PEM model / eq. (5): " + ", ".join(shown), None,
                ", ".join(f"{pem.loc[s, 'iae']:.3f} / {eq5.loc[s, 'iae']:.3f}" for s in shown),
                "rad s", f"each tuned by notebook 08's rule on its model, {runs} seeds")
    return rec
