"""What if...? Sweeps beyond the paper: stability maps, delay mismatch, prediction noise.

Each sweep is one batch of :func:`paperlib.orientation.runners.simulate_cases` and returns
a tidy table that the ``plot_*`` functions of :mod:`paperlib.figures` draw. The estimator
bias under coloured noise is the Monte Carlo of :mod:`paperlib.studies.monte_carlo`
(:func:`~paperlib.studies.monte_carlo.coloured_records`).
"""

import itertools
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import lazy, paper
from ..model import RobotModel
from ..orientation.cases import make_cases
from ..orientation.margins import loop_poles, spectral_radius
from ..orientation.runners import simulate_cases
from ..orientation.stability import critical_kp
from ..robot import DEFAULT_PARAMS

if TYPE_CHECKING:
    from ..datasets.summary import Summary

__all__ = ["delay_mismatch", "loop_response_and_poles", "prediction_noise_gain", "stability_map",
           "stability_map_extent", "what_if_summary"]


def stability_map(model: RobotModel, kp_grid: ArrayLike, ki_grid: ArrayLike,
                  schemes: Sequence[str] = ("none", "predictor"), horizon: int | None = None,
                  true_delay: int | None = None, gain_error: float = 0.0,
                  pole_error: float = 0.0, duration: float = paper.STEP_DURATION_S
                  ) -> pd.DataFrame:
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


def stability_map_extent(table: pd.DataFrame) -> pd.DataFrame:
    """How far each scheme's stable region reaches on the grid of :func:`stability_map`.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`stability_map` (the columns ``scheme``, ``kp``, ``ki`` and ``stable``).

    Returns
    -------
    pandas.DataFrame
        Indexed by scheme, in the order of ``table``: ``stable_fraction`` (of
        the grid's points) [-], ``kp_edge`` (the largest stable Kp on the
        grid's lowest Ki, the edge towards ``Ki = 0`` that the root-locus
        limit bounds) [u per rad], ``kp_max`` and ``ki_max`` (the largest
        stable Kp and Ki anywhere on the map) [u per rad], [u per rad per
        sample]; NaN where no point of a scheme is stable.
    """
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"table must be the DataFrame of stability_map, got "
                         f"{type(table).__name__}.")
    missing = sorted({"scheme", "kp", "ki", "stable"} - set(table.columns))
    if missing or table.empty:
        raise ValueError(f"table lacks the columns {missing} or has no rows; give the result "
                         "of paperlib.studies.stability_map(model, kp_grid, ki_grid).")
    rows = {}
    for scheme, part in table.groupby("scheme", sort=False):
        stable = part["stable"].astype(bool)
        ok = part[stable]
        edge = ok.loc[ok["ki"] == part["ki"].min(), "kp"]
        rows[scheme] = {"stable_fraction": float(stable.mean()),
                        "kp_edge": float(edge.max()) if len(edge) else np.nan,
                        "kp_max": float(ok["kp"].max()) if len(ok) else np.nan,
                        "ki_max": float(ok["ki"].max()) if len(ok) else np.nan}
    return pd.DataFrame(rows).T


def delay_mismatch(model: RobotModel, controllers: Mapping[str, tuple[str, float, float]],
                   mismatches: ArrayLike, gain_errors: Sequence[float] = (0.0,),
                   horizon: int | None = None,
                   duration: float = paper.STEP_DURATION_S) -> pd.DataFrame:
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


def loop_response_and_poles(model: RobotModel, kp: float, ki: float, *, predictor: bool = True,
                            horizon: int | None = None, true_delay: int | None = None,
                            assumed_delay: int | None = None, gain_error: float = 0.0,
                            duration: float = paper.STEP_DURATION_S,
                            n_gains: int = 120) -> dict:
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


def prediction_noise_gain(model: RobotModel, process_stds: Mapping[str, float | None],
                          measurement_std: float, horizon: int | None = None) -> pd.DataFrame:
    """White camera noise on the heading prediction, per unit of noise, in closed form.

    With no input the filtered state of the theta line obeys
    ``s_k = F s_{k-1} + M z_k``, ``F = (I - M C) A`` (``A`` the companion matrix
    of ``a1, a2``, ``C = [1, 0]``, ``M`` the gain of
    :func:`paperlib.prediction.steady_state_gain`), and the ``h``-step
    prediction is ``C A^h s_k``. Its response to white noise of unit variance
    has the standard deviation ``sqrt(sum_k (C A^h F^k M)^2) = sqrt(C A^h X (C A^h)^T)``
    with ``X = F X F^T + M M^T`` (a discrete Lyapunov equation,
    :func:`scipy.linalg.solve_discrete_lyapunov`). The paper's
    predictor is ``M = [1, 0]`` (it takes the measurements as the state), for
    which this is ``sqrt(alpha^2 + beta^2)`` of
    :func:`paperlib.prediction.predictor_coefficients`.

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
    solve_discrete_lyapunov = lazy.scipy_linalg().solve_discrete_lyapunov

    from ..prediction import channel_terms, default_horizon, steady_state_gain

    a1, a2, _, d = channel_terms(model)
    h = default_horizon(d) if horizon is None else int(horizon)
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


def what_if_summary(*, limits: pd.DataFrame, near: pd.DataFrame, mismatch: pd.DataFrame,
                    bias_table: pd.DataFrame, robot: pd.DataFrame, delay: int, n_seeds: int,
                    notebook: str = "11_what_if") -> "Summary":
    """The numbers of notebook 11 beside the paper's, as a :class:`paperlib.datasets.Summary`.

    Parameters
    ----------
    limits : pandas.DataFrame
        :func:`paperlib.orientation.critical_gain_table` over the delays (with ``1`` and ``delay``).
    near : pandas.DataFrame
        The same table around ``delay`` (delay - 1 .. delay + 1).
    mismatch : pandas.DataFrame
        :func:`delay_mismatch` with the controller ``"PI + predictor, tuned"``.
    bias_table : pandas.DataFrame
        :func:`paperlib.studies.monte_carlo.bias_summary` of the Monte Carlo of
        :func:`~paperlib.studies.monte_carlo.coloured_records`.
    robot : pandas.DataFrame
        :func:`paperlib.studies.trial_summary` of the robot trials, indexed by
        ``model, scheme``, with the ``"eq. (5)"`` loops ``predictor`` and
        ``observer`` (and optionally those of an identified model ``"PEM"``).
    delay : int
        The model's delay [samples]; the paper's 0.07 is quoted beside ours only
        when it is the paper's (``paper.DELAY``), and the robot rows, which run
        eq. (5) as printed, say so when it is not.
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
    papers = delay == paper.DELAY        # the paper's 0.07 is for its own delay only
    rec.add(f"critical gain with delay (monic locus, z^-{delay - 1})",
            paper.CRITICAL_GAIN_WITH_DELAY if papers else None,
            round(row.locus_gain_paper, 4), "", f"d = {delay}; {row.locus_gain:.4f} with "
            f"z^-{delay - 2}" + ("" if papers else
                                 f"; a what-if value (the paper's d = {paper.DELAY})"))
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
    fixed = "" if papers else f", eq. (5) with the paper's d = {paper.DELAY}"
    rec.add("robot, median IAE observer / paper's predictor", None,
            f"{eq5.loc['observer', 'iae']:.3f} / {eq5.loc['predictor', 'iae']:.3f}", "rad s",
            f"{DEFAULT_PARAMS.heading_noise_rad:g} rad camera, {runs} seeds" + fixed)
    variance = eq5["command_variance"]
    rec.add("robot, median command variance observer / paper's predictor", None,
            f"{variance['observer'] / variance['predictor']:.2f}", "-",
            f"u from 5 s on, {runs} seeds" + fixed)
    ratio = eq5["settling_ratio"]
    rec.add("robot, settling ratio PI alone / loop: predictor, observer", None,
            f"{ratio['predictor']:.2f}, {ratio['observer']:.2f}", "-",
            f"medians over {runs} seeds" + fixed)
    if "PEM" in robot.index.get_level_values(0):
        pem = robot.loc["PEM"]
        shown = [s for s in ("none", "predictor", "smith") if s in pem.index and s in eq5.index]
        rec.add("robot, median IAE with the PEM model / eq. (5): " + ", ".join(shown), None,
                ", ".join(f"{pem.loc[s, 'iae']:.3f} / {eq5.loc[s, 'iae']:.3f}" for s in shown),
                "rad s", f"each tuned by notebook 09's rule on its model, {runs} seeds" + fixed)
    return rec
