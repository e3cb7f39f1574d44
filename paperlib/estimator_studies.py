"""Studies of the estimators on the simulated robot (section 3.1): what the camera does to them.

The robot's physics does not depend on the camera: the same inputs from the
same pose give the same motion whatever the camera noise. So one run of the
robot with a *perfect camera* (no noise, positions resolved to 1/100 px:
:func:`noise_free_record`) gives both

* the **noise-free reference**: least squares on that record is the best
  the eq. (4) structure can do on this robot (no measurement noise, so no
  noise bias), and
* any number of **camera records** (:func:`camera_view`): the same motion
  seen through the robot's camera, each with its own noise seed, for a
  Monte Carlo over the camera noise alone (:func:`estimator_monte_carlo`).

:func:`amplitude_study` separates the nonlinearity from the noise bias at
several PRBS amplitudes, and :func:`walls_study` measures what the
collisions do, each over many seeds. :func:`input_lag_study` asks what
smears the dead time over two samples (the extra input lag the heading
residuals ask for), by switching parts of the robot off.

Most of these studies take minutes on a slow machine, so their tables are
also stored in ``data/studies/`` (:data:`STUDIES` says with which arguments):
``python -m paperlib.estimator_studies`` regenerates them,
``python -m paperlib.estimator_studies --check`` verifies the files and
recomputes the first seed of each, and :func:`load_studies` reads them back.
"""

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass, fields
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__, paths
from .datasets import load, prbs_identification
from .experiments import (
    WALL_FREE_SCALE,
    open_closed_loop_study,
    speed_gain,
    turn_gain,
    validation_residuals,
)
from .identify import (
    fit_arx_line,
    fit_els,
    fit_iv,
    fit_ls,
    fit_metrics,
    fit_pem,
    information_criteria,
    ljung_box,
    normalised_autocorrelation,
    validate,
)
from .model import OUTPUTS
from .robot import DEFAULT_PARAMS
from .rootlocus import critical_gain

__all__ = ["ESTIMATORS", "FINE_SCALE", "LAG_VARIANTS", "STUDIES", "MonteCarlo",
           "amplitude_study", "camera_view", "check_studies", "derived_numbers",
           "estimator_monte_carlo", "input_lag_study", "load_studies", "main",
           "noise_free_record", "run_study", "validation_scores", "walls_study",
           "whiteness_table", "write_studies"]

#: The estimators the studies compare, by name (``"oe"``: PEM with the output-error model).
ESTIMATORS = {"ls": fit_ls, "els": fit_els, "iv": fit_iv, "pem": fit_pem,
              "oe": partial(fit_pem, noise="oe")}
#: Resolution of the perfect camera: positions to 1/FINE_SCALE px.
FINE_SCALE = 100.0


def _params(params):
    return DEFAULT_PARAMS if params is None else params


def _methods(methods):
    methods = tuple(methods)
    unknown = [m for m in methods if m not in ESTIMATORS]
    if unknown or not methods:
        raise ValueError(f"methods must be names from {list(ESTIMATORS)}, got {list(methods)}.")
    return methods


def _seeds(seeds):
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty; give at least one seed.")
    return seeds



def noise_free_record(params=None, seed=1, n=3600, amplitude=10.0, hold=3, walls=True):
    """The PRBS experiment of the shipped data seen by a perfect camera.

    Same inputs and starting pose as
    :func:`paperlib.datasets.prbs_identification` (``seed`` picks the
    PRBS), on the same robot, but the camera has no noise and resolves
    positions to ``1/FINE_SCALE`` px (the field and the scale are enlarged by
    ``FINE_SCALE`` and the positions divided back).

    Parameters
    ----------
    params : RobotParams, optional
        The robot; its camera noise is ignored.
    seed : int
        PRBS seed (the shipped record: 1).
    n : int
        Samples.
    amplitude : float
        PRBS level [command units].
    hold : int
        PRBS bit length [samples].
    walls : bool
        False: a field ``WALL_FREE_SCALE`` times larger (and centred the same), so the robot
        never reaches a wall; positions are shifted back to the usual field.

    Returns
    -------
    pandas.DataFrame
        The data schema, positions in px of the usual camera (to 0.01 px);
        ``attrs["collisions"]``.
    """
    p = _params(params)
    grow = 1.0 if walls else WALL_FREE_SCALE
    fine = p.with_changes(position_noise_px=0.0, heading_noise_rad=0.0,
                          px_per_m_x=p.px_per_m_x * FINE_SCALE,
                          px_per_m_y=p.px_per_m_y * FINE_SCALE,
                          field_width_px=p.field_width_px * FINE_SCALE * grow,
                          field_height_px=p.field_height_px * FINE_SCALE * grow)
    data = prbs_identification(fine, seed=seed, n=n, amplitude=amplitude, hold=hold)
    collisions = data.attrs["collisions"]
    data["x"] = data["x"] / FINE_SCALE - p.field_width_px * (grow - 1) / 2
    data["y"] = data["y"] / FINE_SCALE - p.field_height_px * (grow - 1) / 2
    data.attrs["collisions"] = collisions
    return data


def camera_view(record, seed, params=None):
    """A perfect-camera record as the robot's camera sees it.

    The camera model of :class:`paperlib.robot.VirtualRobot` (``_capture``):
    Gaussian noise of ``position_noise_px`` on x and y, then rounding to whole
    pixels, and Gaussian noise of ``heading_noise_rad`` on the heading. It is
    applied here to a recorded motion so that many noise realisations share
    one run of the physics.

    Parameters
    ----------
    record : pandas.DataFrame
        From :func:`noise_free_record`.
    seed : int
        Seed of the camera noise (``numpy.random.default_rng``).
    params : RobotParams, optional
        Gives the noise levels.

    Returns
    -------
    pandas.DataFrame
    """
    p = _params(params)
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((len(record), 3))
    out = record.copy()
    out["x"] = np.round(record["x"].to_numpy() + p.position_noise_px * noise[:, 0])
    out["y"] = np.round(record["y"].to_numpy() + p.position_noise_px * noise[:, 1])
    out["theta"] = record["theta"].to_numpy() + p.heading_noise_rad * noise[:, 2]
    return out


@dataclass(frozen=True)
class MonteCarlo:
    """Result of :func:`estimator_monte_carlo`.

    Attributes
    ----------
    coefficients : pandas.DataFrame
        Tidy: ``seed, method, line, coefficient, value, stderr, reference,
        error`` (``stderr``: the standard error the fit quotes;
        ``error = value - reference``).
    derived : pandas.DataFrame
        One row per seed and method: ``critical_gain``, the stability-limit
        loop gain of eq. (6) built from the model (``z^-7``, as the paper's
        0.07; eq. (5) gives 0.0728), and, with a validation record,
        ``rmse_x``, ``rmse_y`` [px], ``rmse_theta`` [rad] of the
        ``horizon``-step prediction.
    reference : RobotModel
        Least squares on the noise-free record.
    reference_derived : dict
        The same derived numbers for the reference.
    """

    coefficients: pd.DataFrame
    derived: pd.DataFrame
    reference: object
    reference_derived: dict

    def summary(self):
        """Bias and spread of each coefficient per method and line, beside the quoted error.

        Returns
        -------
        pandas.DataFrame
            ``method, line, coefficient, bias`` (mean error against the
            reference), ``spread`` (standard deviation over the seeds),
            ``quoted_stderr`` (mean of the standard errors the fits report)
            and ``seeds``.
        """
        g = self.coefficients.groupby(["method", "line", "coefficient"], sort=False)
        out = g["error"].agg(bias="mean", spread="std")
        out["quoted_stderr"] = g["stderr"].mean()
        out["seeds"] = g["seed"].nunique()
        return out.reset_index()

    def derived_summary(self):
        """Mean and spread over the seeds of the derived numbers, with the reference's.

        Returns
        -------
        pandas.DataFrame
            Index: the methods, then ``reference``; columns ``(quantity, stat)``
            with ``stat`` ``mean`` and ``std`` (NaN for the reference).
        """
        numbers = [c for c in self.derived.columns if c not in ("seed", "method")]
        out = self.derived.groupby("method", sort=False)[numbers].agg(["mean", "std"])
        for name in numbers:
            out.loc["reference", (name, "mean")] = self.reference_derived[name]
        return out


def derived_numbers(model, validation=None, horizon=10):
    """The numbers a model's use depends on: critical loop gain and k-step prediction error.

    Parameters
    ----------
    model : RobotModel
    validation : pandas.DataFrame, optional
        A record the fit never saw.
    horizon : int
        Steps ahead of the prediction [samples].

    Returns
    -------
    dict
        ``critical_gain``: the stability-limit loop gain of eq. (6) built from
        the model (``z^-7``, as the paper's 0.07; eq. (5) gives 0.0728); with a
        validation record, ``rmse_x``, ``rmse_y`` [px] and ``rmse_theta`` [rad]
        of the ``horizon``-step prediction on it.
    """
    return _derived(model, validation, horizon)


def _derived(model, validation, horizon):
    # the paper's stability limit is the loop gain K of eq. (6) at the boundary: the critical
    # multiplier of G (whose own gain is the model's K) times that K
    loop = model.theta_tf(extra_delay=1, single_input=True)
    row = {"critical_gain": critical_gain(loop) * model.theta_gain()}
    if validation is not None:
        pred = model.predict(validation, horizon)
        for c in OUTPUTS:
            err = (validation[c] - pred[c]).to_numpy()
            row[f"rmse_{c}"] = float(np.sqrt(np.nanmean(err ** 2)))
    return row


def estimator_monte_carlo(seeds=range(30), methods=("ls", "els", "pem"), validation=None,
                          horizon=10, params=None, record_seed=1, n=3600):
    """Bias and spread of each estimator over camera-noise realisations of one experiment.

    The PRBS experiment (``record_seed``, ``n`` samples) is run once with a
    perfect camera (:func:`noise_free_record`); least squares on it is the
    reference. Each seed gives a camera record (:func:`camera_view`), which
    every method fits (d = 8).

    Parameters
    ----------
    seeds : iterable of int
        Camera-noise seeds, one record each.
    methods : iterable of str
        Names from :data:`ESTIMATORS`.
    validation : pandas.DataFrame, optional
        A record none of the fits saw, for the ``horizon``-step prediction error.
    horizon : int
        Steps ahead of that prediction.
    params : RobotParams, optional
    record_seed, n : int
        The experiment (the shipped one: 1, 3600).

    Returns
    -------
    MonteCarlo
    """
    seeds, methods = _seeds(seeds), _methods(methods)
    record = noise_free_record(params, seed=record_seed, n=n)
    reference = fit_ls(record)
    ref = reference.coefficients
    rows, derived = [], []
    for seed in seeds:
        data = camera_view(record, seed, params)
        for method in methods:
            model = ESTIMATORS[method](data)
            c = model.coefficients
            rows += [(seed, method, line, name, c.loc[name, line],
                      model.stderr.loc[name, line], ref.loc[name, line])
                     for line in OUTPUTS for name in c.index]
            derived.append({"seed": seed, "method": method,
                            **_derived(model, validation, horizon)})
    table = pd.DataFrame(rows, columns=["seed", "method", "line", "coefficient", "value",
                                        "stderr", "reference"])
    table["error"] = table["value"] - table["reference"]
    return MonteCarlo(table, pd.DataFrame(derived), reference,
                      _derived(reference, validation, horizon))


def amplitude_study(amplitudes=(3.0, 10.0, 30.0), seeds=range(10), methods=("ls", "els", "pem"),
                    n=1200, hold=3, params=None, record_seed=1, noise_free_methods=("ls",)):
    """PRBS amplitude: the nonlinearity (noise-free, wall-free) against the noise bias.

    For each amplitude the wall-free PRBS experiment is run once with a
    perfect camera. Least squares on it (``method="noise-free"``) shows how
    the best eq. (4) fit changes with the amplitude: that change is the
    robot's nonlinearity (dry friction, ...), since there are neither noise
    nor walls. Each seed then gives a camera record of the same motion,
    fitted by every method: the difference from the noise-free fit is what
    the camera noise does to that estimator at that amplitude.

    The structure of eq. (4) does not describe the robot exactly, so there is
    no single "true" value: each criterion has its own best fit of the
    noise-free record. ``noise_free_methods`` adds those fits (e.g. ``"pem"``,
    ``"oe"``) as ``method="noise-free-pem"`` and so on.

    Parameters
    ----------
    amplitudes : iterable of float
        PRBS levels [command units].
    seeds : iterable of int
        Camera-noise seeds.
    methods : iterable of str
        Estimators of the camera records (names from :data:`ESTIMATORS`).
    n, hold : int
        Samples per record and PRBS bit length [samples].
    params : RobotParams, optional
    record_seed : int
        PRBS seed.
    noise_free_methods : iterable of str
        Estimators of the noise-free record; ``"ls"`` is reported as
        ``"noise-free"``, the others as ``"noise-free-<name>"``.

    Returns
    -------
    pandas.DataFrame
        One row per amplitude, method and seed (seed -1 for the noise-free
        fits): ``speed_gain`` [px/sample/unit], ``turn_gain``
        [rad/sample/unit], ``x_a1``, ``theta_a1``.
    """
    seeds, methods = _seeds(seeds), _methods(methods)
    reference_methods = _methods(noise_free_methods)
    rows = []
    for amplitude in amplitudes:
        if not (np.isfinite(amplitude) and amplitude > 0):
            raise ValueError(f"every amplitude must be > 0 command units, got {amplitude!r}.")
        record = noise_free_record(params, seed=record_seed, n=n, amplitude=float(amplitude),
                                   hold=hold, walls=False)
        fits = [("noise-free" if m == "ls" else f"noise-free-{m}", -1, ESTIMATORS[m](record))
                for m in reference_methods]
        for seed in seeds:
            data = camera_view(record, seed, params)
            fits += [(m, seed, ESTIMATORS[m](data)) for m in methods]
        for method, seed, model in fits:
            c = model.coefficients
            rows.append({"amplitude": float(amplitude), "method": method, "seed": seed,
                         "speed_gain": speed_gain(c), "turn_gain": turn_gain(c),
                         "x_a1": c.loc["a1", "x"], "theta_a1": c.loc["a1", "theta"]})
    return pd.DataFrame(rows)


def walls_study(seeds=range(10), methods=("els", "pem"), n=1200, amplitude=10.0, hold=3,
                params=None):
    """What the collisions do: the same PRBS with and without walls, per seed.

    Each seed is its own PRBS experiment (``seed`` as in the shipped
    generator), run through the robot's camera (its noise seeded by
    ``seed``) once in the usual field and once in a field without reachable
    walls. The shift of each coefficient, in standard errors of the fit
    with walls, says whether the collisions matter.

    Returns
    -------
    pandas.DataFrame
        One row per seed, method, line and coefficient: ``collisions``,
        ``with_walls``, ``without``, ``stderr`` and ``shift`` (in standard errors).
    """
    seeds, methods = _seeds(seeds), _methods(methods)
    rows = []
    for seed in seeds:
        walled = noise_free_record(params, seed=seed, n=n, amplitude=amplitude, hold=hold)
        free = noise_free_record(params, seed=seed, n=n, amplitude=amplitude, hold=hold,
                                 walls=False)
        seen_walled, seen_free = camera_view(walled, seed, params), camera_view(free, seed, params)
        for method in methods:
            a, b = ESTIMATORS[method](seen_walled), ESTIMATORS[method](seen_free)
            for line in OUTPUTS:
                for name in a.coefficients.index:
                    se = a.stderr.loc[name, line]
                    rows.append({"seed": seed, "method": method, "line": line,
                                 "coefficient": name, "collisions": walled.attrs["collisions"],
                                 "with_walls": a.coefficients.loc[name, line],
                                 "without": b.coefficients.loc[name, line], "stderr": se})
    table = pd.DataFrame(rows)
    table["shift"] = (table["with_walls"] - table["without"]) / table["stderr"]
    return table


# ------------------------------------------------------------ judging fitted models
def validation_scores(models, data, horizon=10):
    """One-step, k-step and free-run fit of several models on one record.

    Parameters
    ----------
    models : mapping of str to RobotModel
    data : pandas.DataFrame
        A record the fits never saw (data schema).
    horizon : int
        Steps of the k-step prediction [samples].

    Returns
    -------
    pandas.DataFrame
        Index: the model names; columns ``(score, line)`` with scores
        ``one_step``, ``<horizon>_step`` and ``free_run`` (fit [%], see
        :func:`paperlib.identify.fit_metrics`).
    """
    if not models:
        raise ValueError("models is empty; give at least one name -> RobotModel.")
    rows = {}
    for name, model in models.items():
        v = validate(model, data)
        k = fit_metrics(data, model.predict(data, horizon))["fit_percent"]
        rows[name] = {("one_step", c): v.loc[c, "one_step_fit_percent"] for c in OUTPUTS}
        rows[name].update({(f"{horizon}_step", c): k.loc[c] for c in OUTPUTS})
        rows[name].update({("free_run", c): v.loc[c, "free_run_fit_percent"] for c in OUTPUTS})
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.columns = pd.MultiIndex.from_tuples(table.columns, names=["score", "line"])
    return table


def whiteness_table(models, validation, lags=20):
    """Ljung-Box whiteness tests of several models, on the estimation and an unseen record.

    For each model: its own residuals on the estimation record (for ELS and
    PEM the innovations left by their noise model ``C``; the degrees of
    freedom lose the ``q`` noise parameters), its raw one-step errors on
    ``validation``, and, for a model with a noise model, those errors
    filtered by ``1 / C(q)`` (:func:`paperlib.experiments.validation_residuals`).

    Parameters
    ----------
    models : mapping of str to RobotModel
    validation : pandas.DataFrame
    lags : int
        Lags of the test.

    Returns
    -------
    pandas.DataFrame
        Index ``(record, model)`` with records ``estimation``, ``validation
        raw`` and ``validation 1/C``; columns ``(quantity, line)`` with
        quantities ``r1`` (lag-1 autocorrelation), ``Q`` (the statistic),
        ``dof`` and ``p`` (p-value; below 0.05: not white).
    """
    if not models:
        raise ValueError("models is empty; give at least one name -> RobotModel.")
    sets = []
    for name, model in models.items():
        q = 0 if model.noise is None else len(model.noise)
        sets.append(("estimation", name, model.residuals, q))
        sets.append(("validation raw", name, validation_residuals(model, validation), 0))
        if model.noise is not None:
            sets.append(("validation 1/C", name,
                         validation_residuals(model, validation, whiten=True), 0))
    rows = {}
    for record, name, residuals, q in sets:
        test = ljung_box(residuals[list(OUTPUTS)], lags=lags, fitted=q)
        row = {}
        for c in OUTPUTS:
            e = residuals[c].to_numpy(dtype=float)
            e = e[np.isfinite(e)]
            row[("r1", c)] = normalised_autocorrelation(e - e.mean(), 1)[1]
            row[("Q", c)] = test.loc[c, "statistic"]
            row[("dof", c)] = test.loc[c, "dof"]
            row[("p", c)] = test.loc[c, "p_value"]
        rows[(record, name)] = row
    order = {"estimation": 0, "validation raw": 1, "validation 1/C": 2}
    keys = sorted(rows, key=lambda key: order[key[0]])        # stable: models keep their order
    table = pd.DataFrame.from_dict({key: rows[key] for key in keys}, orient="index")
    table.index.names = ["record", "model"]
    table.columns = pd.MultiIndex.from_tuples(table.columns, names=["quantity", "line"])
    return table


# ------------------------------------------------------------- what smears the dead time
#: Robots of :func:`input_lag_study`: the calibrated one and three with a cause switched off.
LAG_VARIANTS = {
    "the robot": {},
    "no servo lag": {"servo_time_constant": 1e-4},
    "camera in step with the control": {"frame_rate": 1.0 / DEFAULT_PARAMS.control_period},
    "both": {"servo_time_constant": 1e-4, "frame_rate": 1.0 / DEFAULT_PARAMS.control_period},
}


def input_lag_study(variants=None, n=1200, seed=1, delay=8, params=None):
    """How much of the heading's answer to ``u_{k-d}`` arrives one sample later, and why.

    For each robot the PRBS experiment is run with a perfect camera
    (:func:`noise_free_record`, no walls) and the theta line is fitted by
    least squares twice (:func:`paperlib.identify.fit_arx_line`, ``na = 2``):
    with one input lag (eq. 4) and with ``u_{k-d-1}`` added.

    Parameters
    ----------
    variants : mapping of str to dict, optional
        Name -> changes of :class:`paperlib.robot.RobotParams` (default
        :data:`LAG_VARIANTS`).
    n, seed, delay : int
        Samples, PRBS seed and delay ``d`` [samples].
    params : RobotParams, optional
        The robot the changes apply to.

    Returns
    -------
    pandas.DataFrame
        Index ``variant``; ``a1_eq4`` (a1 of eq. 4), ``pole_eq4`` (its velocity
        pole ``-a2``), ``a1_two_lags``, ``late_share`` (``|b_{k-d-1}|`` over
        ``|b_{k-d}| + |b_{k-d-1}|``, both wheels summed) and ``delta_bic``
        (BIC with the extra lag minus without; negative: the data ask for it).
    """
    variants = LAG_VARIANTS if variants is None else dict(variants)
    if not variants:
        raise ValueError("variants is empty; give at least one robot (name -> parameter changes).")
    base = _params(params)
    known = {f.name for f in fields(base)}
    rows = []
    for name, changes in variants.items():
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"variant {name!r} changes {unknown}, which are not RobotParams "
                             "fields; use names of paperlib.robot.RobotParams.")
        record = noise_free_record(base.with_changes(**changes), seed=seed, n=n, walls=False)
        one, e1 = fit_arx_line(record, "theta", 2, 1, delay)
        two, e2 = fit_arx_line(record, "theta", 2, 2, delay)
        first = delay + 1                  # rows both structures predict
        late = abs(two["b1_1"]) + abs(two["b2_1"])
        rows.append({"variant": name, "a1_eq4": one["a1"], "pole_eq4": -one["a2"],
                     "a1_two_lags": two["a1"],
                     "late_share": late / (late + abs(two["b1_0"]) + abs(two["b2_0"])),
                     "delta_bic": information_criteria(e2[first:], len(two))["bic"]
                     - information_criteria(e1[first:], len(one))["bic"]})
    return pd.DataFrame(rows).set_index("variant")


# ------------------------------------------------------------------ stored study tables
#: Arguments of the stored studies (``data/studies/``); ``monte_carlo`` is validated on the
#: shipped ``validation_trajectory``.
STUDIES = {
    "monte_carlo": {"seeds": list(range(30)), "methods": ["ls", "els", "pem"], "horizon": 10},
    "amplitude": {"amplitudes": [3.0, 10.0, 30.0], "seeds": list(range(10)),
                  "methods": ["ls", "els", "pem"], "n": 1200,
                  "noise_free_methods": ["ls", "pem", "oe"]},
    "walls": {"seeds": list(range(20)), "methods": ["els", "pem"], "n": 3600},
    "open_closed_loop": {"seeds": list(range(20)), "n": 1000},
    "input_lag": {"n": 1200},
}
_SIDECAR = "studies.json"


def _folder(folder):
    return Path(paths.DATA / "studies" if folder is None else folder)


def run_study(name, **changes):
    """Run one stored study with its arguments of :data:`STUDIES` (``changes`` override them).

    Returns
    -------
    dict of str to pandas.DataFrame
        The tables the study stores: ``monte_carlo_coefficients`` and
        ``monte_carlo_derived`` for ``"monte_carlo"``, else one table named
        like the study.
    """
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; choose from {list(STUDIES)}.")
    args = {**STUDIES[name], **changes}
    if name == "monte_carlo":
        mc = estimator_monte_carlo(validation=load("validation_trajectory"), **args)
        return {"monte_carlo_coefficients": mc.coefficients, "monte_carlo_derived": mc.derived}
    if name == "amplitude":
        return {name: amplitude_study(**args)}
    if name == "walls":
        return {name: walls_study(**args)}
    if name == "open_closed_loop":
        return {name: open_closed_loop_study(**args)}
    return {name: input_lag_study(**args).reset_index()}


def _csv_bytes(table):
    # pandas writes the shortest repr of each float, which reads back exactly
    return table.to_csv(index=False, lineterminator="\n").encode("utf-8")


def write_studies(names=None, folder=None):
    """Run the stored studies and write their tables and ``studies.json`` (arguments, sha256).

    Parameters
    ----------
    names : iterable of str, optional
        Studies to (re)write (default: all of :data:`STUDIES`); the others'
        entries in the sidecar are kept.
    folder : path-like, optional
        Default ``data/studies/``.

    Returns
    -------
    pathlib.Path
        The sidecar.
    """
    names = list(STUDIES) if names is None else list(names)
    folder = _folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sidecar = folder / _SIDECAR
    meta = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    for name in names:
        for table_name, table in run_study(name).items():
            csv = _csv_bytes(table)
            (folder / f"{table_name}.csv").write_bytes(csv)
            meta[table_name] = {"study": name, "function": f"paperlib.estimator_studies.run_study"
                                f"({name!r})", "arguments": STUDIES[name], "rows": len(table),
                                "sha256": hashlib.sha256(csv).hexdigest(),
                                "paperlib_version": __version__, "numpy_version": np.__version__}
    sidecar.write_text(json.dumps(dict(sorted(meta.items())), indent=1) + "\n")
    return sidecar


def load_studies(folder=None):
    """Read the stored study tables after checking each against its sha256.

    Returns
    -------
    dict of str to pandas.DataFrame
        ``monte_carlo_coefficients``, ``monte_carlo_derived``, ``amplitude``,
        ``walls``, ``open_closed_loop``, ``input_lag`` (index ``variant``);
        each table's sidecar entry is in its ``attrs["metadata"]``.
    """
    folder = _folder(folder)
    sidecar = folder / _SIDECAR
    if not sidecar.is_file():
        raise FileNotFoundError(f"{sidecar} is missing; regenerate the tables with "
                                "`python -m paperlib.estimator_studies`.")
    out = {}
    for table_name, meta in json.loads(sidecar.read_text()).items():
        path = folder / f"{table_name}.csv"
        data = path.read_bytes() if path.is_file() else b""
        if hashlib.sha256(data).hexdigest() != meta["sha256"]:
            raise ValueError(f"{path.name} is missing or does not match its sha256 in "
                             f"{_SIDECAR}; regenerate it with "
                             "`python -m paperlib.estimator_studies`.")
        table = pd.read_csv(path)
        if table_name == "input_lag":
            table = table.set_index("variant")
        table.attrs["metadata"] = meta
        out[table_name] = table
    return out


def check_studies(folder=None):
    """Verify the stored tables: checksums, and the first seed (or variant) recomputed.

    Returns
    -------
    list of str
        The problems found (empty: the stored tables are what the code gives).
    """
    try:
        stored = load_studies(folder)
    except (OSError, ValueError) as error:
        return [str(error)]
    problems = []
    for name, args in STUDIES.items():
        if "seeds" in args:
            first = {"seeds": args["seeds"][:1]}
        else:
            first = {"variants": dict(list(LAG_VARIANTS.items())[:1])}
        for table_name, fresh in run_study(name, **first).items():
            table = stored[table_name]
            table = table.reset_index() if table_name == "input_lag" else table
            fresh = fresh.reset_index(drop=True)
            if "seed" in fresh:
                table = table[table["seed"].isin(fresh["seed"].unique())]
            table = table.head(len(fresh)).reset_index(drop=True)
            for column in fresh.columns:
                a, b = fresh[column].to_numpy(), table[column].to_numpy()
                same = (np.allclose(a.astype(float), b.astype(float), rtol=1e-9, atol=1e-12)
                        if np.issubdtype(a.dtype, np.number) else bool((a == b).all()))
                if not same:
                    problems.append(f"{table_name}.csv: column {column!r} differs from a fresh "
                                    "run of its first seed; regenerate the studies.")
    return problems


def main(argv=None):
    """Command line: regenerate ``data/studies/`` (default), some studies, or ``--check``."""
    parser = argparse.ArgumentParser(prog="python -m paperlib.estimator_studies",
                                     description="Regenerate or check the stored study tables.")
    parser.add_argument("--check", action="store_true",
                        help="verify checksums and recompute the first seed of each study")
    parser.add_argument("--only", nargs="*", default=None, choices=list(STUDIES),
                        help="studies to regenerate (default: all)")
    parser.add_argument("--out", default=None, help="folder (default: data/studies/)")
    args = parser.parse_args(argv)
    if args.check:
        problems = check_studies(args.out)
        for problem in problems:
            print(problem)
        print("studies OK" if not problems else f"{len(problems)} problem(s)")
        return 1 if problems else 0
    sidecar = write_studies(args.only, args.out)
    print(f"wrote {sidecar.parent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
