"""Section 6 of the paper: the metrics of the Fig. 10 trials, and where the compensators part.

:func:`trial_metrics` measures the runs of
:func:`paperlib.studies.robot_loops.robot_trials` with every metric of
:mod:`paperlib.orientation.metrics` and the settling band as an argument;
:func:`compensator_parting` shows on the model that the paper's predictor
and the Smith predictor are one loop until something the model does not know acts.
"""

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from .. import paper
from ..model import RobotModel
from ..orientation.cases import OPTIONAL_COLUMNS, cases_for_gains
from ..orientation.metrics import (
    SETTLING_BAND,
    band_free_metrics,
    command_variance,
    setpoint_crossings,
    settling_profile,
    steady_offset,
    step_metrics_batch,
)
from ..orientation.runners import simulate_cases

__all__ = ["compensator_parting", "fig10_summary", "trial_metrics"]


def trial_metrics(runs: Mapping[tuple[str, int], pd.DataFrame], *, band: float = SETTLING_BAND,
                  steady_start: float | None = None, variance_start: float | None = None,
                  column: str = "theta_true",
                  bands: Sequence[float] | None = None) -> pd.DataFrame:
    """Every step metric of robot runs, with the settling band as an argument.

    Parameters
    ----------
    runs : mapping
        ``{(label, seed): DataFrame}`` of :func:`robot_trials` (or of
        :func:`paperlib.orientation.runners.closed_loop`): columns ``t`` [s], ``setpoint``,
        ``u`` [u] and ``column`` [rad]; every run of one label has the same length.
    band : float
        Settling band and hysteresis of the crossings, a fraction of the step
        (default :data:`~paperlib.orientation.metrics.SETTLING_BAND`, 0.05: 5 %).
    steady_start : float, optional
        Start of the window of the steady offset [s]; default two thirds of the run.
    variance_start : float, optional
        Start of the window of the command variance [s]; default a third of
        the run (as :func:`robot_trials`).
    column : str
        The heading measured: ``"theta_true"`` (the robot's actual heading, the
        default) or ``"theta"`` (the camera's).

    Returns
    -------
    pandas.DataFrame
        One row per run: ``label, seed, scheme, kp, ki``, ``rise_time`` [s]
        (10-90 %), ``settling_time`` [s] (within ``band``; ``inf`` if outside
        at the end), ``overshoot`` [%], ``iae`` [rad s], ``steady_offset``
        [rad] (mean ``r - y`` from ``steady_start``), ``command_variance``
        [u^2] (from ``variance_start``) and ``crossings`` (swings across the
        set-point beyond the band, :func:`paperlib.orientation.metrics.setpoint_crossings`),
        the band-free ``itae`` [rad s^2] and ``time_to_90`` [s]
        (:func:`paperlib.orientation.band_free_metrics`), the settling times in
        ``bands`` if given, and the ``band`` used.
    """
    if not runs:
        raise ValueError("runs is empty; give the runs of robot_trials.")
    by_label = {}
    for (label, seed), df in runs.items():
        missing = {"t", "setpoint", "u", column} - set(df.columns)
        if missing:
            raise ValueError(f"run {(label, seed)} lacks the columns {sorted(missing)}; give "
                             "closed_loop results.")
        by_label.setdefault(label, []).append((seed, df))
    tables = []
    for label, items in by_label.items():
        first = items[0][1]
        t = first["t"].to_numpy(float)
        if any(len(df) != t.size for _, df in items):
            raise ValueError(f"the runs of {label!r} differ in length; run them with one duration.")
        y = np.column_stack([df[column].to_numpy(float) for _, df in items])
        u = np.column_stack([df["u"].to_numpy(float) for _, df in items])
        r = float(first["setpoint"].iloc[-1])
        duration = t[-1] + (t[1] - t[0])
        steady = 2 * duration / 3 if steady_start is None else float(steady_start)
        start_u = duration / 3 if variance_start is None else float(variance_start)
        table = step_metrics_batch(t, y, r, band=band).drop(columns="final_error")
        table.insert(0, "ki", first.attrs.get("ki", np.nan))
        table.insert(0, "kp", first.attrs.get("kp", np.nan))
        table.insert(0, "scheme", first.attrs.get("scheme", ""))
        table.insert(0, "seed", [seed for seed, _ in items])
        table.insert(0, "label", label)
        table["steady_offset"] = steady_offset(t, y, r, steady)
        table["command_variance"] = command_variance(t, u, start=start_u)
        table["crossings"] = setpoint_crossings(t, y, r, band=band)
        for name, values in band_free_metrics(t, y, r).items():
            table[name] = values.to_numpy()
        if bands is not None:
            for name, values in settling_profile(t, y, r, bands).items():
                table[name] = values.to_numpy()
        tables.append(table)
    return pd.concat(tables, ignore_index=True).assign(band=float(band))


def compensator_parting(model: RobotModel, gains: pd.DataFrame,
                        variants: Mapping[str, Mapping[str, object]], *,
                        duration: float = paper.STEP_DURATION_S) -> pd.DataFrame:
    """Where the predictor and the Smith predictor loops part, with one common PI, on the model.

    With the same PI on an exact, noise-free model the two compensated loops
    are one loop (they differ by rounding); each variant adds something the
    model does not know (a push, a model error, a delay error, noise).

    Parameters
    ----------
    model : RobotModel
        The plant (eq. 5).
    gains : pandas.DataFrame
        Two loops, schemes ``"predictor"`` and ``"smith"`` (index or column), with
        ``kp``, ``ki`` and optionally ``horizon``
        (see :func:`~paperlib.orientation.cases_for_gains`).
    variants : mapping
        ``{label: {case column: value}}``, e.g. ``{"nominal": {}, "plant delay 9":
        {"true_delay": 9}}``; the columns are those of :func:`paperlib.orientation.make_cases`.
    duration : float
        Length of the runs [s].

    Returns
    -------
    pandas.DataFrame
        One row per variant: the largest difference between the two loops'
        actual headings ``max |d theta|`` [rad] and commands ``max |d u|`` [u],
        over the run, and ``identical`` (both below 1e-12).
    """
    pair = cases_for_gains(gains, [0], 0.0, model=model)
    if sorted(pair["scheme"]) != ["predictor", "smith"]:
        raise ValueError("gains must hold exactly one 'predictor' and one 'smith' loop.")
    if not variants:
        raise ValueError("variants is empty; give at least {'nominal': {}}.")
    # every variant's pair of loops in one batch; columns a variant leaves out keep their defaults
    table = pd.concat([pair.assign(**columns) for columns in variants.values()], ignore_index=True)
    table = table.fillna({k: v for k, v in OPTIONAL_COLUMNS.items() if not np.isnan(v)})
    run = simulate_cases(model, table, duration=duration, record=True)
    rows = {}
    for i, label in enumerate(variants):
        first, second = np.flatnonzero(table.index // 2 == i)
        d_theta, d_u = (float(np.abs(x[:, first] - x[:, second]).max())
                        for x in (run.theta_true, run.u))
        rows[label] = {"max |d theta| [rad]": d_theta, "max |d u| [u]": d_u,
                       "identical": max(d_theta, d_u) < 1e-12}
    return pd.DataFrame(rows).T.astype({"max |d theta| [rad]": float, "max |d u| [u]": float,
                                        "identical": bool})


def fig10_summary(paper_medians: pd.DataFrame, fair_medians: pd.DataFrame, *, band: float,
                  bound_ratio: float, linear_ratio: float,
                  margin: float | None = None) -> pd.DataFrame:
    """The numbers of the two Fig. 10 comparisons that go into the paper-vs-ours table.

    Parameters
    ----------
    paper_medians, fair_medians : pandas.DataFrame
        Median metrics per scheme (index ``"none"``, ``"predictor"``; columns
        ``rise_time``, ``settling_time``, ``iae``, ``crossings``), of the loops
        tuned by the paper's procedure and by the fair criterion.
    band : float
        Settling band the medians were taken with (fraction of the step).
    bound_ratio : float
        Best settling ratio of the robot gain sweep
        (:func:`paperlib.studies.best_settling`).
    linear_ratio : float
        Settling ratio of the fair rule on the linear, noiseless model.
    margin : float, optional
        The gain margin of the paper's procedure behind ``paper_medians``,
        named in its rows.

    Returns
    -------
    pandas.DataFrame
        Columns ``quantity, ours, unit, note`` (the paper gives no number for any of them).
    """
    need = {"rise_time", "settling_time", "iae", "crossings"}
    for name, table in (("paper_medians", paper_medians), ("fair_medians", fair_medians)):
        if not (need <= set(table.columns) and {"none", "predictor"} <= set(table.index)):
            raise ValueError(f"{name} must have rows none, predictor and columns {sorted(need)} "
                             "(the medians of median_spread).")
    pp, fair = paper_medians, fair_medians
    procedure = "paper's procedure" + ("" if margin is None else f" (gain margin {margin:g})")

    def ratio(table, column):
        """Median without compensation over median with the predictor.

        Parameters
        ----------
        table : pandas.DataFrame
            Medians, rows ``none`` and ``predictor``.
        column : str
            The metric (e.g. ``"rise_time"`` [s], ``"iae"``).

        Returns
        -------
        float
            ``table.loc["none", column] / table.loc["predictor", column]`` (dimensionless).
        """
        return table.loc["none", column] / table.loc["predictor", column]

    rows = [
        (f"{procedure}: rise-time ratio, without / with predictor (robot, median)",
         ratio(pp, "rise_time"), "-", "Fig. 10: faster"),
        (f"{procedure}: IAE ratio, without / with predictor (robot, median)",
         ratio(pp, "iae"), "-", "Fig. 10: faster"),
        (f"{procedure}: set-point crossings, without / with predictor (robot, median)",
         f"{pp.loc['none', 'crossings']:g} / {pp.loc['predictor', 'crossings']:g}", "-",
         "Fig. 10: more oscillations with compensation"),
        (f"{procedure}: {band:.0%} settling without compensation (robot, median)",
         pp.loc["none", "settling_time"], "s", "Fig. 10: a long time to intercept the set-point"),
        (f"fair comparison: {band:.0%} settling ratio without / with predictor (robot)",
         ratio(fair, "settling_time"), "-", "one tuning criterion for both loops"),
        ("fair comparison: IAE ratio, without / with predictor (robot, median)",
         ratio(fair, "iae"), "-", "one tuning criterion for both loops"),
        ("best settling ratio for any gains of the sweep (robot, chosen on its own runs)",
         bound_ratio, "-", "an upper bound for any tuning rule on that grid"),
        ("settling ratio without / with predictor (linear model)", linear_ratio, "-",
         "fair rule on eq. (5) without quantisation and noise")]
    table = pd.DataFrame(rows, columns=["quantity", "ours", "unit", "note"])
    table["ours"] = [round(float(v), 3) if not isinstance(v, str) else v for v in table["ours"]]
    return table
