"""The Monte Carlo of the estimators: many records of one experiment, every estimator on each.

One engine, :func:`estimator_monte_carlo`, fits the estimators
of :data:`~paperlib.identify.ESTIMATORS`
to a set of records and compares each coefficient with a reference model. Two
sources of records:

* :func:`camera_records` - section 3.1 on the simulated robot. The robot's physics
  does not depend on the camera: one run with a *perfect camera*
  (:func:`~paperlib.studies.records.noise_free_record`) gives both the
  **noise-free reference** (least squares on it: the best eq. (4) fit by the
  least-squares criterion; each other estimator has its own best on that record)
  and any number of **camera records**
  (:func:`~paperlib.studies.records.camera_view`), each with its own noise seed.
* :func:`coloured_records` - beyond the paper (notebook 11): eq. (4) itself with
  coloured equation noise at several levels
  (:func:`~paperlib.studies.records.simulate_coloured`); the reference is the
  true model.

:class:`MonteCarlo` holds the result; :meth:`MonteCarlo.summary` gives the bias
and spread beside the quoted standard error, :func:`bias_summary` the bias with
its t statistic per noise level.
"""

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import paper
from ..batches import SizedIterable
from ..batches import progress as progress_bar
from ..datasets.records import PRBS_AMPLITUDE, PRBS_SAMPLES
from ..datasets.schema import check_seeds
from ..identify import ESTIMATORS, fit_ls
from ..model import OUTPUTS, PAPER_MODEL, RobotModel
from ..orientation.stability import critical_gain
from ..robot import RobotParams
from ..signals import prbs
from .records import camera_view, noise_free_record, simulate_coloured

__all__ = ["MonteCarlo", "bias_summary", "camera_records", "check_methods",
           "coloured_records", "derived_numbers", "estimator_monte_carlo"]


#: What a source gives :func:`estimator_monte_carlo`: the reference model, and the records
#: with their labels (``{"seed": 3}``, ``{"noise_level": 0.5, "seed": 3}``).
_Records = tuple[RobotModel, Iterable[tuple[dict, pd.DataFrame]]]


def check_methods(methods: Iterable[str]) -> tuple[str, ...]:
    """``methods`` as a non-empty tuple of names of :data:`~paperlib.identify.ESTIMATORS`.

    Parameters
    ----------
    methods : iterable of str
        Estimator names (``"ls"``, ``"els"``, ...).

    Returns
    -------
    tuple of str
        The same names in order; raises ValueError if empty or a name is unknown.
    """
    methods = tuple(methods)
    unknown = [m for m in methods if m not in ESTIMATORS]
    if unknown or not methods:
        raise ValueError(f"methods must be names from {list(ESTIMATORS)}, "
                         f"got {list(methods)}.")
    return methods


@dataclass(frozen=True)
class MonteCarlo:
    """Result of :func:`estimator_monte_carlo`.

    Attributes
    ----------
    coefficients : pandas.DataFrame
        Tidy: the labels of the records (``seed``, and ``noise_level`` for
        :func:`coloured_records`), ``method, line, coefficient, value, stderr,
        reference, error`` (``stderr``: the standard error the fit quotes;
        ``error = value - reference``).
    derived : pandas.DataFrame
        One row per record and method: its labels, ``method`` and
        :func:`derived_numbers` (empty when not asked for).
    reference : RobotModel
        The model the estimates are compared with.
    reference_derived : dict
        The same derived numbers for the reference.
    """

    coefficients: pd.DataFrame
    derived: pd.DataFrame
    reference: object
    reference_derived: dict

    @property
    def groups(self) -> list[str]:
        """The labels of the records but the seed (``[]``, or ``["noise_level"]``)."""
        columns = list(self.coefficients.columns)
        return [c for c in columns[:columns.index("method")] if c != "seed"]

    def summary(self) -> pd.DataFrame:
        """Bias and spread of each coefficient per method and line, beside the quoted error.

        Returns
        -------
        pandas.DataFrame
            The record labels but the seed (e.g. ``noise_level``), ``method, line,
            coefficient, bias`` (mean error against the reference), ``spread``
            (standard deviation over the seeds), ``quoted_stderr`` (mean of the
            standard errors the fits report) and ``seeds``.
        """
        g = self.coefficients.groupby([*self.groups, "method", "line", "coefficient"],
                                      sort=False)
        out = g["error"].agg(bias="mean", spread="std")
        out["quoted_stderr"] = g["stderr"].mean()
        out["seeds"] = g["seed"].nunique()
        return out.reset_index()

    def derived_summary(self) -> pd.DataFrame:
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


def derived_numbers(model: RobotModel, validation: pd.DataFrame | None = None,
                    horizon: int = paper.PREDICTION_HORIZON) -> dict:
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
        the model (``z^-7``, as the paper's 0.07; eq. (5) gives 0.0728) [-]; with a
        validation record, ``rmse_x``, ``rmse_y`` [px] and ``rmse_theta`` [rad]
        of the ``horizon``-step prediction on it.
    """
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


def camera_records(seeds: Iterable[int] = range(30), params: RobotParams | None = None,
                   record_seed: int = 1, n: int = PRBS_SAMPLES) -> _Records:
    """Camera records of one PRBS experiment on the robot, and its noise-free reference.

    The experiment (``record_seed``, ``n`` samples) is run once with a perfect
    camera (:func:`~paperlib.studies.records.noise_free_record`, with walls);
    least squares on it is the reference. Each seed gives a camera record
    (:func:`~paperlib.studies.records.camera_view`).

    Parameters
    ----------
    seeds : iterable of int
        Camera-noise seeds, one record each.
    params : RobotParams, optional
    record_seed, n : int
        The experiment (the shipped one: 1, 3600 samples).

    Returns
    -------
    tuple
        The reference (:class:`paperlib.model.RobotModel`) and the records, labelled
        ``{"seed": seed}`` (made one at a time, as they are fitted).
    """
    seeds = check_seeds(seeds)
    record = noise_free_record(params, seed=record_seed, n=n)
    return fit_ls(record), SizedIterable(
        lambda: (({"seed": s}, camera_view(record, s, params)) for s in seeds), len(seeds))


def coloured_records(model: RobotModel = PAPER_MODEL,
                     noise_levels: Iterable[float] = (0.0, 0.5, 1.0),
                     seeds: Iterable[int] = range(10), n_samples: int = 1500,
                     amplitude: float = PRBS_AMPLITUDE, hold: int = 2,
                     noise_ma: tuple[float, float] = (0.8, 0.3)) -> _Records:
    """Records of eq. (4) with coloured equation noise, the true model as the reference.

    For every noise level and seed: two independent PRBS (:func:`paperlib.signals.prbs`,
    seeds ``2 seed`` and ``2 seed + 1``), then
    :func:`~paperlib.studies.records.simulate_coloured` (noise seed ``seed``).

    Parameters
    ----------
    model : RobotModel
        The true model (default eq. 5); its delay is the one fitted.
    noise_levels : iterable of float
        Noise-to-forcing ratios [-].
    seeds : iterable of int
        Monte Carlo seeds.
    n_samples : int
        Samples per record.
    amplitude : float
        PRBS level [command units].
    hold : int
        PRBS bit length [samples].
    noise_ma : tuple of float
        Moving-average colouring of the noise [-].

    Returns
    -------
    tuple
        ``model`` and the records, labelled ``{"noise_level": level, "seed": seed}``.
    """
    seeds, levels = check_seeds(seeds), [float(v) for v in noise_levels]

    def records() -> Iterator[tuple[dict, pd.DataFrame]]:
        for level in levels:
            for seed in seeds:
                u1 = prbs(n_samples, amplitude, hold=hold, seed=2 * seed)
                u2 = prbs(n_samples, amplitude, hold=hold, seed=2 * seed + 1)
                yield ({"noise_level": level, "seed": seed},
                       simulate_coloured(model, u1, u2, level, noise_ma, seed))

    return model, SizedIterable(records, len(levels) * len(seeds))


def estimator_monte_carlo(records: _Records, methods: Iterable[str] = ("ls", "els", "pem"),
                          validation: pd.DataFrame | None = None,
                          horizon: int = paper.PREDICTION_HORIZON,
                          derived: bool = True,
                          options: Mapping[str, dict] | None = None,
                          progress: bool | None = None) -> MonteCarlo:
    """Bias and spread of each estimator over many records of one experiment.

    Every method fits every record with the reference's delay; each fit is a
    separate estimation (a loop over the records).

    Parameters
    ----------
    records : tuple
        The reference model and the labelled records: :func:`camera_records` or
        :func:`coloured_records`.
    methods : iterable of str
        Names from :data:`paperlib.identify.ESTIMATORS`.
    validation : pandas.DataFrame, optional
        A record none of the fits saw, for the ``horizon``-step prediction error.
    horizon : int
        Steps ahead of that prediction [samples].
    derived : bool
        Compute :func:`derived_numbers` of every fit (the critical gain costs a
        root locus per fit).
    options : mapping of str to dict, optional
        Extra keyword arguments per method, e.g. ``{"els": {"iterations": 20}}``.
    progress : bool, optional
        Show a progress bar over the records; default: when the first record
        promises more than a few seconds and ``PAPERLIB_PROGRESS`` is not ``0``
        (:func:`paperlib.batches.progress`).

    Returns
    -------
    MonteCarlo
    """
    reference, labelled = records
    methods, options = check_methods(methods), dict(options or {})
    ref = reference.coefficients
    rows, numbers, labels = [], [], []
    total = len(labelled) if hasattr(labelled, "__len__") else None
    bar = progress_bar(total, "Monte Carlo records", None, unit="record", show=progress)
    for label, data in labelled:
        labels = list(label)
        for method in methods:
            model = ESTIMATORS[method](data, delay=reference.delay, **options.get(method, {}))
            c = model.coefficients
            rows += [(*label.values(), method, line, name, c.loc[name, line],
                      model.stderr.loc[name, line], ref.loc[name, line])
                     for line in OUTPUTS for name in c.index]
            if derived:
                numbers.append({**label, "method": method,
                                **derived_numbers(model, validation, horizon)})
        bar.update(1)
    bar.close()
    table = pd.DataFrame(rows, columns=[*labels, "method", "line", "coefficient", "value",
                                        "stderr", "reference"])
    table["error"] = table["value"] - table["reference"]
    return MonteCarlo(table, pd.DataFrame(numbers), reference,
                      derived_numbers(reference, validation, horizon) if derived else {})


def bias_summary(mc: MonteCarlo) -> pd.DataFrame:
    """Mean error of each coefficient with its t statistic, per noise level and method.

    Parameters
    ----------
    mc : MonteCarlo
        :func:`estimator_monte_carlo` of :func:`coloured_records`.

    Returns
    -------
    pandas.DataFrame
        Index ``noise_level, method, line, coefficient`` (sorted); columns ``bias``
        (mean error), ``std`` (over the runs), ``runs`` and ``t`` (bias over its
        standard error).
    """
    keys = [*mc.groups, "method", "line", "coefficient"]
    g = mc.coefficients.groupby(keys)["error"]
    out = pd.DataFrame({"bias": g.mean(), "std": g.std(ddof=1), "runs": g.size()})
    out["t"] = out["bias"] / (out["std"] / np.sqrt(out["runs"]))
    return out
