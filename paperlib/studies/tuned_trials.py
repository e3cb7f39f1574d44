"""Tune by one rule on a model, then run on the VirtualRobot: loops compared by their medians.

The comparisons of notebook 11 beyond the paper: the loops of one or several
controller models (eq. 5, or a model identified from the data), each PI tuned
by the rule of notebook 09 on its own model (:data:`ROBOT_RULE`,
:func:`tune_schemes`), then run on the robot over many camera seeds with that
model in the predictor (:func:`tune_and_trial`) and summarised as medians with
their interquartile range (:func:`trial_summary`). :func:`integrator_leak` and
:func:`with_theta_sum` take apart why a model's loops cannot be tuned by the rule, and
:func:`theta_sum_stderr` whether the estimate resolves the leak at all.
"""

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from .. import paper
from ..model import RobotModel
from ..orientation.schemes import SCHEMES
from ..orientation.tuning import MAX_OVERSHOOT, SIMC_INTEGRAL_FACTOR, tune_pi_simc
from ..prediction import channel_terms
from ..robot import DEFAULT_PARAMS, RobotParams
from .robot_loops import robot_trials

__all__ = ["ROBOT_RULE", "SUMMARY_METRICS", "format_summary", "integrator_leak", "model_ratios",
           "seeds_lower", "theta_sum_stderr", "trial_summary", "tune_and_trial", "tune_schemes",
           "with_theta_sum"]

#: The tuning rule of notebook 09 (its default parameters), as keywords of
#: :func:`paperlib.orientation.tune_pi_simc`: eq. (5) or another model with integer commands and
#: the camera's 0.02 rad of heading noise over the seeds 1000..1009, SIMC integral time,
#: least mean IAE with overshoot <= 25 % and 5 % settling within half the 15 s step.
ROBOT_RULE = {"max_overshoot": MAX_OVERSHOOT, "max_settling": paper.STEP_DURATION_S / 2,
              "factor": SIMC_INTEGRAL_FACTOR, "noise_std": DEFAULT_PARAMS.heading_noise_rad,
              "seeds": tuple(range(1000, 1010)), "quantise": True}

#: Metrics of :func:`trial_summary`, per loop and seed.
SUMMARY_METRICS = ("iae", "settling_time", "overshoot", "command_variance")

_NO_POINT = "no Kp of the grid"       # how tune_pi_simc says that no grid point is admissible


def tune_schemes(model: RobotModel, schemes: Sequence[str] = SCHEMES, *,
                 rule: Mapping[str, object] | None = None,
                 horizon: int | None = None) -> pd.DataFrame:
    """The PI of each scheme tuned on ``model`` by one rule, or why none is admissible.

    :func:`paperlib.orientation.tuning.tune_pi_simc` for each scheme; a scheme whose grid
    has no admissible ``Kp`` gets a row with ``admissible = False`` and NaN
    gains instead of an error, so a table shows which loops a model allows.

    Parameters
    ----------
    model : RobotModel
        Plant and controller model of the tuning.
    schemes : sequence of str
        Some of ``"none"``, ``"predictor"``, ``"smith"``.
    rule : mapping, optional
        Keywords of :func:`~paperlib.orientation.tuning.tune_pi_simc`; default :data:`ROBOT_RULE`.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).

    Returns
    -------
    pandas.DataFrame
        One row per scheme: ``scheme, horizon, kp`` [u per rad], ``ki`` [u per
        rad per sample], the model's mean ``iae`` [rad s], ``rise_time``,
        ``settling_time`` [s], worst ``overshoot`` [%], ``critical_gain``
        [u per rad] and ``admissible``.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    bad = [s for s in schemes if s not in SCHEMES]
    if bad or not len(schemes):
        raise ValueError(f"schemes must be some of {list(SCHEMES)}, got {list(schemes)}.")
    rule = dict(ROBOT_RULE if rule is None else rule)
    rows = []
    for scheme in schemes:
        try:
            best, _ = tune_pi_simc(model, scheme, horizon=horizon, **rule)
        except ValueError as err:
            if not str(err).startswith(_NO_POINT):
                raise
            rows.append({"scheme": scheme, "kp": np.nan, "ki": np.nan, "admissible": False})
            continue
        rows.append({**best.to_dict(), "admissible": True})
    table = pd.DataFrame(rows)
    columns = ["scheme", "horizon", "kp", "ki", "iae", "rise_time", "settling_time", "overshoot",
               "critical_gain", "admissible"]
    return table.reindex(columns=columns)


def tune_and_trial(models: Mapping[str, RobotModel], seeds: Sequence[int], *,
                   schemes: Sequence[str] = SCHEMES, rule: Mapping[str, object] | None = None,
                   gains: pd.DataFrame | None = None, observer_process_std: float | None = None,
                   params: RobotParams | None = None, setpoint: float = paper.STEP_SETPOINT_RAD,
                   duration: float = paper.STEP_DURATION_S) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Tune each model's loops by one rule, then run them on the VirtualRobot with that model.

    For every model, :func:`tune_schemes` on the model itself; the admissible
    loops then run on the robot over ``seeds``
    (:func:`paperlib.studies.robot_loops` with ``model=`` that model, so
    the predictor, the Smith predictor and the wheel weights are the model's).
    Optionally an ``"observer"`` loop joins each model: the predictor's gains
    with the prediction started from a :class:`paperlib.prediction.ThetaObserver`.

    Parameters
    ----------
    models : mapping
        ``{name: RobotModel}``, e.g. ``{"eq. (5)": PAPER_MODEL, "PEM": fit_pem(data)}``.
    seeds : sequence of int
        Camera-noise seeds of the robot (keep them apart from the rule's seeds).
    schemes : sequence of str
        Loops tuned for each model.
    rule : mapping, optional
        Keywords of :func:`~paperlib.orientation.tuning.tune_pi_simc`; default :data:`ROBOT_RULE`.
    gains : pandas.DataFrame, optional
        Loops already tuned, as :func:`tune_schemes` rows with a ``model``
        column: a model found there is not tuned again (its rows are used).
    observer_process_std : float or mapping, optional
        With a value, each model also runs the observer loop with this unknown
        push per sample [rad] (a mapping gives one per model name); needs an
        admissible ``"predictor"``.
    params : paperlib.robot.RobotParams, optional
        The robot (default ``DEFAULT_PARAMS``: camera noise 0.02 rad).
    setpoint, duration : float
        Heading step [rad] and run length [s].

    Returns
    -------
    gains : pandas.DataFrame
        :func:`tune_schemes` of every model, with a ``model`` column.
    trials : pandas.DataFrame
        One row per model, loop and seed: ``model`` and the metrics of
        :func:`~paperlib.studies.robot_loops`, plus
        ``wheel_command_variance`` [levels^2]: the variance of the integer wheel
        commands over the same window, averaged over the two wheels (a
        command variance in wheel levels, comparable between models whose
        ``u`` maps to the wheels with different weights).
    """
    if not models:
        raise ValueError("models is empty; give {name: RobotModel}.")
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    if not seeds:
        raise ValueError("seeds is empty; give at least one camera seed.")
    all_gains, all_trials = [], []
    for name, model in models.items():
        known = None if gains is None else gains[gains["model"] == name]
        tuned = (tune_schemes(model, schemes, rule=rule).assign(model=name)
                 if known is None or known.empty else known.reset_index(drop=True))
        all_gains.append(tuned)
        loops = tuned[tuned["admissible"].astype(bool)]
        q = (observer_process_std.get(name) if isinstance(observer_process_std, dict)
             else observer_process_std)
        if q is not None:
            pred = loops[loops["scheme"] == "predictor"]
            if pred.empty:
                raise ValueError(f"model {name!r} has no admissible predictor loop, whose gains "
                                 "the observer loop takes; leave observer_process_std out.")
            loops = pd.concat([loops, pred.assign(scheme="observer")], ignore_index=True)
        if loops.empty:
            continue
        kwargs = {} if q is None else {"process_std": float(q)}
        trials, runs = robot_trials(loops[["scheme", "kp", "ki", "horizon"]], seeds,
                                    params=params, setpoint=setpoint, duration=duration,
                                    model=model, **kwargs)
        trials["wheel_command_variance"] = [
            _wheel_variance(runs[(label, seed)], duration / 3)
            for label, seed in zip(trials["label"], trials["seed"], strict=True)]
        all_trials.append(trials.assign(model=name))
    tuned = pd.concat(all_gains, ignore_index=True)
    trials = (pd.concat(all_trials, ignore_index=True) if all_trials
              else pd.DataFrame(columns=["model", "label", "scheme", "seed"]))
    order = ["model", *[c for c in tuned.columns if c != "model"]]
    return tuned[order], trials[["model", *[c for c in trials.columns if c != "model"]]]


def _wheel_variance(run, start):
    """Variance of the wheel commands from ``start`` [s] on, averaged over the two wheels."""
    rows = run["t"].to_numpy() >= start
    return float(run[["u1", "u2"]].to_numpy()[rows].var(axis=0).mean())


def trial_summary(trials: pd.DataFrame, *, by: Sequence[str] = ("model", "scheme"),
                  metrics: Sequence[str] = SUMMARY_METRICS,
                  reference: str = "none") -> pd.DataFrame:
    """Medians and interquartile ranges of robot trials, and the settling ratio to a reference.

    Parameters
    ----------
    trials : pandas.DataFrame
        One row per loop and seed (:func:`tune_and_trial` or
        :func:`paperlib.studies.robot_loops`), with the ``by`` columns and
        ``metrics``.
    by : sequence of str
        Columns that name a loop; the last is the scheme.
    metrics : sequence of str
        Columns to summarise.
    reference : str
        The scheme whose median settling time the ratios divide (per group of
        the other ``by`` columns): ``settling_ratio`` = reference / loop, so
        above 1 means faster than the reference.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``by``, in the order of first appearance: ``runs`` (seeds),
        and for each metric ``<metric>`` (median), ``<metric>_q25`` and
        ``<metric>_q75``; ``settling_ratio`` (NaN where the group has no
        reference loop).
    """
    by, metrics = list(by), list(metrics)
    missing = sorted(set(by + metrics) - set(getattr(trials, "columns", [])))
    if not isinstance(trials, pd.DataFrame) or missing:
        raise ValueError(f"trials must be a DataFrame of robot trials; missing columns {missing}.")
    if trials.empty:
        raise ValueError("trials is empty; run at least one loop on at least one seed.")
    groups = trials.groupby(by, sort=False)
    out = groups[metrics].median()
    for name in metrics:
        q = groups[name].quantile([0.25, 0.75]).unstack()
        out[f"{name}_q25"], out[f"{name}_q75"] = q[0.25], q[0.75]
    out.insert(0, "runs", groups.size())
    out = out[["runs", *[f"{m}{s}" for m in metrics for s in ("", "_q25", "_q75")]]]
    if "settling_time" in metrics:
        scheme = by[-1]
        settle = out["settling_time"]
        if len(by) == 1:
            ref = settle.get(reference, np.nan)
            out["settling_ratio"] = ref / settle
        else:
            keys = out.index.droplevel(scheme)
            ref = settle.xs(reference, level=scheme) if reference in \
                out.index.get_level_values(scheme) else pd.Series(dtype=float)
            out["settling_ratio"] = ref.reindex(keys).to_numpy() / settle.to_numpy()
    return out


def seeds_lower(trials: pd.DataFrame, loop: str, other: str, metric: str, *,
                model: str | None = None) -> tuple[int, int]:
    """In how many seeds one loop has a lower ``metric`` than another, seed by seed.

    Parameters
    ----------
    trials : pandas.DataFrame
        Robot trials with ``scheme``, ``seed``, ``metric`` (and ``model`` if given).
    loop, other : str
        The two schemes compared.
    metric : str
        A column of ``trials``, e.g. ``"iae"``.
    model : str, optional
        Keep only this ``model``'s rows.

    Returns
    -------
    tuple of int
        ``(seeds where loop < other, seeds both ran)``.
    """
    if metric not in getattr(trials, "columns", []):
        raise ValueError(f"trials has no column {metric!r}.")
    part = trials if model is None else trials[trials["model"] == model]
    table = part.pivot_table(index="seed", columns="scheme", values=metric, aggfunc="first")
    if loop not in table or other not in table:
        raise ValueError(f"trials must hold both {loop!r} and {other!r} loops, got "
                         f"{list(table.columns)}.")
    both = table[[loop, other]].dropna()
    return int((both[loop] < both[other]).sum()), len(both)


def model_ratios(summary: pd.DataFrame, model: str, reference: str,
                 metrics: Sequence[str] = ("iae", "settling_time", "wheel_command_variance")
                 ) -> pd.DataFrame:
    """Median of each metric with one model over the same loop with another, per scheme.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`trial_summary` indexed by ``model, scheme``.
    model, reference : str
        The two models compared (``model / reference``).
    metrics : sequence of str
        Median columns of ``summary``.

    Returns
    -------
    pandas.DataFrame
        One row per scheme that both models ran: the ratio of the medians of
        each metric.
    """
    names = summary.index.get_level_values(0)
    for name in (model, reference):
        if name not in names:
            raise ValueError(f"summary has no model {name!r}; it has {sorted(set(names))}.")
    a, b = summary.loc[model, list(metrics)], summary.loc[reference, list(metrics)]
    shared = [s for s in a.index if s in b.index]
    return a.loc[shared] / b.loc[shared]


def format_summary(summary: pd.DataFrame, metrics: Sequence[str] = SUMMARY_METRICS,
                   digits: int = 3,
                   scale: Mapping[str, tuple[float, str]] | None = None) -> pd.DataFrame:
    """:func:`trial_summary` as text, each metric ``median [q25, q75]`` in one column.

    Parameters
    ----------
    summary : pandas.DataFrame
        The table of :func:`trial_summary`.
    metrics : sequence of str
        Metrics to show.
    digits : int
        Significant digits.
    scale : mapping, optional
        ``{metric: (factor, new name)}``, e.g. ``{"command_variance": (1e6, "command_variance
        [1e-6 u^2]")}``.

    Returns
    -------
    pandas.DataFrame
        Strings, one column per metric, then ``runs`` and ``settling_ratio``
        (rounded to ``digits`` decimals) where present.
    """
    scale = dict(scale or {})
    out = pd.DataFrame(index=summary.index)
    for m in metrics:
        factor, name = scale.get(m, (1.0, m))
        values = summary[[m, f"{m}_q25", f"{m}_q75"]].to_numpy(float) * factor
        out[name] = [f"{a:.{digits}g} [{b:.{digits}g}, {c:.{digits}g}]" for a, b, c in values]
    out["runs"] = summary["runs"]
    if "settling_ratio" in summary:
        out["settling_ratio"] = summary["settling_ratio"].round(digits)
    return out


def integrator_leak(model: RobotModel, duration: float = paper.STEP_DURATION_S) -> dict:
    """How far the theta line's pole at ``z = 1`` is from a true integrator.

    ``1 - a1 z^-1 - a2 z^-2`` has the poles ``p_slow`` (1 when ``a1 + a2 = 1``)
    and ``p``. A slow pole below 1 is a leak: with no command a heading of
    1 rad relaxes towards 0 as ``p_slow^k``, and holding it needs a steady
    command ``(1 - a1 - a2) / K`` per rad instead of none.

    Parameters
    ----------
    model : RobotModel
    duration : float
        A run length [s]; the drift is reported over it and over its half
        (the settling limit of :data:`ROBOT_RULE`).

    Returns
    -------
    dict
        ``a_sum`` (``a1 + a2``), ``slow_pole``, ``pole`` (``p``),
        ``time_constant`` [s] (``-T / ln p_slow``, ``inf`` for an integrator),
        ``drift_half`` and ``drift`` (fraction of a resting heading lost
        over ``duration / 2`` and ``duration``), ``hold_command`` [u per rad]
        (the steady ``u`` that holds 1 rad), ``command_level`` [u] (the
        smallest change of ``u`` that moves a wheel by one integer level,
        ``min(|b1|, |b2|)`` since ``u1 = u / b1``), ``hold_levels`` (the hold
        command in wheel levels) and ``delay`` [samples].
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    a1, a2, gain, delay = channel_terms(model)
    roots = np.roots([1.0, -a1, -a2])
    if np.iscomplexobj(roots) and np.abs(roots.imag).max() > 0:
        raise ValueError(f"the theta line has complex poles {roots}; it is no integrator with "
                         "a velocity pole, check the model.")
    slow, fast = np.sort(roots.real)[::-1]
    if abs(a1 + a2 - 1.0) < 1e-12:         # an integrator up to rounding: exactly 1
        slow = 1.0
    n_half, n = round(duration / 2 / model.dt), round(duration / model.dt)
    with np.errstate(divide="ignore"):
        tau = np.inf if slow >= 1.0 else float(-model.dt / np.log(slow))
    hold = float((1.0 - a1 - a2) / gain)
    level = float(np.abs(model.coefficients.loc[["b1", "b2"], "theta"]).min())
    return {"a_sum": float(a1 + a2), "slow_pole": float(slow), "pole": float(fast),
            "time_constant": tau, "drift_half": float(1.0 - slow ** n_half),
            "drift": float(1.0 - slow ** n), "hold_command": hold, "command_level": level,
            "hold_levels": hold / level, "delay": int(delay)}


def theta_sum_stderr(model: RobotModel, data: pd.DataFrame) -> dict:
    """The leak ``1 - a1 - a2`` of an ELS fit against its own standard error.

    ``se(a1 + a2) = sqrt(se1^2 + se2^2 + 2 r se1 se2)``, with the standard
    errors ``se1, se2`` of ``model.stderr`` and their correlation ``r`` from
    ``(Phi^T Phi)^-1`` of the final ELS regressors of the theta line (the
    columns of eq. 4 and the lagged final residuals). A leak of less than a
    standard error or two is not resolvable from the data.

    Parameters
    ----------
    model : RobotModel
        A fit of :func:`paperlib.identify.fit_els` on ``data``.
    data : pandas.DataFrame
        The record it was fitted on (``t, u1, u2, x, y, theta``).

    Returns
    -------
    dict
        ``leak`` (``1 - a1 - a2``) [-], ``corr`` (``corr(a1, a2)``) [-],
        ``se_a1``, ``se_a2``, ``se_sum`` (standard errors of ``a1``, ``a2``
        and ``a1 + a2``) [-] and ``ratio`` (``leak / se_sum``) [-].
    """
    from ..identify.regressors import line_regressors

    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    if model.method != "els" or model.stderr is None or model.residuals is None:
        raise ValueError(f"model must be an ELS fit with its standard errors and residuals "
                         f"(method {model.method!r}); fit it with "
                         "paperlib.identify.fit_els(data).")
    phi, _, rows = line_regressors(data, "theta", model.delay)
    residuals = model.residuals["theta"].to_numpy()
    if len(residuals) != len(data):
        raise ValueError(f"data has {len(data)} samples, the fit's residuals "
                         f"{len(residuals)}; give the record the model was fitted on.")
    e = residuals[rows]
    lags = [np.r_[np.zeros(j), e[:-j]] for j in range(1, len(model.noise) + 1)]
    full = np.column_stack([phi, *lags])
    cov = np.linalg.inv(full.T @ full)
    r = float(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1]))
    s1, s2 = (float(v) for v in model.stderr.loc[["a1", "a2"], "theta"])
    se_sum = float(np.sqrt(s1**2 + s2**2 + 2 * r * s1 * s2))
    a1, a2 = model.coefficients.loc[["a1", "a2"], "theta"]
    leak = float(1.0 - a1 - a2)
    return {"leak": leak, "corr": r, "se_a1": s1, "se_a2": s2, "se_sum": se_sum,
            "ratio": leak / se_sum}


def with_theta_sum(model: RobotModel, total: float = 1.0) -> RobotModel:
    """``model`` with the theta line's ``a2`` set so that ``a1 + a2 = total``.

    ``total = 1`` makes the slow pole an exact integrator and keeps ``a1``,
    the input terms and the delay; another ``total`` gives a model the leak
    of another (``with_theta_sum(PAPER_MODEL, els_a1 + els_a2)``).

    Parameters
    ----------
    model : RobotModel
    total : float
        The new ``a1 + a2`` of the theta line (at most 1).

    Returns
    -------
    RobotModel
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    if not (np.isfinite(total) and total <= 1.0):
        raise ValueError(f"total must be a finite a1 + a2 <= 1 (1: an integrator), got {total!r}.")
    coefficients = model.coefficients.copy()
    coefficients.loc["a2", "theta"] = float(total) - coefficients.loc["a1", "theta"]
    return model.with_changes(coefficients=coefficients)
