"""Section 3.1 on the simulated robot: what the camera does to the estimators.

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

The studies built on these records (PRBS amplitude, walls, input lag) are in
:mod:`paperlib.studies.robot_effects`; their stored tables in
:mod:`paperlib.studies.stored`.
"""

from dataclasses import dataclass
from functools import partial

import numpy as np
import pandas as pd

from ..datasets.records import prbs_identification
from ..identify import fit_els, fit_iv, fit_ls, fit_pem
from ..model import OUTPUTS
from ..orientation.rootlocus import critical_gain
from ..robot import DEFAULT_PARAMS
from .identification import WALL_FREE_SCALE

__all__ = ["FINE_SCALE", "STUDY_ESTIMATORS", "MonteCarlo", "camera_view", "derived_numbers",
           "estimator_monte_carlo", "noise_free_record"]

#: The estimators the camera-noise studies compare, by name (``"oe"``: PEM with the
#: output-error model); the closed-loop study's ``ESTIMATORS`` holds only LS and ELS.
STUDY_ESTIMATORS = {"ls": fit_ls, "els": fit_els, "iv": fit_iv, "pem": fit_pem,
                    "oe": partial(fit_pem, noise="oe")}
#: Resolution of the perfect camera: positions to 1/FINE_SCALE px.
FINE_SCALE = 100.0


def _params(params):
    return DEFAULT_PARAMS if params is None else params


def _methods(methods):
    methods = tuple(methods)
    unknown = [m for m in methods if m not in STUDY_ESTIMATORS]
    if unknown or not methods:
        raise ValueError(f"methods must be names from {list(STUDY_ESTIMATORS)}, "
                         f"got {list(methods)}.")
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
        Names from :data:`STUDY_ESTIMATORS`.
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
            model = STUDY_ESTIMATORS[method](data)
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
