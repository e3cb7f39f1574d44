"""Section 3.1 on the simulated robot: what the PRBS amplitude, the walls and the input lag do.

Each study runs the robot with a perfect camera
(:func:`~paperlib.studies.records.noise_free_record`) and, where the
camera matters, sees the same motion through many camera records
(:func:`~paperlib.studies.records.camera_view`):

* :func:`amplitude_study` separates the nonlinearity from the noise bias at
  several PRBS amplitudes (consideration 2 of section 3.1);
* :func:`walls_study` measures what the collisions do (consideration 3);
* :func:`input_lag_study` asks what smears the dead time over two samples
  (the extra input lag the heading residuals ask for), by switching parts of
  the robot off.

:func:`considerations_summary` reduces the tables of the three considerations
to what :func:`paperlib.figures.plot_considerations` draws.
"""

from collections.abc import Iterable, Mapping
from dataclasses import fields

import pandas as pd

from .. import paper
from ..datasets.records import PRBS_AMPLITUDE, PRBS_HOLD
from ..datasets.schema import check_positive, check_seeds
from ..identify import fit_arx_line, information_criteria
from ..model import OUTPUTS
from ..robot import DEFAULT_PARAMS, RobotParams
from .identification import speed_gain, turn_gain
from .monte_carlo import ESTIMATORS, check_methods
from .records import camera_view, noise_free_record, study_params

__all__ = ["LAG_VARIANTS", "amplitude_study", "considerations_summary", "input_lag_study",
           "walls_study"]


def amplitude_study(amplitudes: Iterable[float] = (3.0, 10.0, 30.0),
                    seeds: Iterable[int] = range(10),
                    methods: Iterable[str] = ("ls", "els", "pem"), n: int = 1200,
                    hold: int = PRBS_HOLD,
                    params: RobotParams | None = None, record_seed: int = 1,
                    noise_free_methods: Iterable[str] = ("ls",)) -> pd.DataFrame:
    """PRBS amplitude: the nonlinearity (noise-free, wall-free) against the noise bias.

    For each amplitude the wall-free PRBS experiment is run once with a
    perfect camera. Least squares on it (``method="noise-free"``) shows how
    the least-squares fit of eq. (4) changes with the amplitude, with neither
    noise nor walls: that change mixes the robot's nonlinearity (dry friction,
    ...) with the mismatch of the eq. (4) structure, which depends on the
    criterion; the physical speed gain beside it tells the two apart. Each seed
    then gives a camera record of the same motion,
    fitted by every method: the difference from the noise-free fit is what
    the camera noise does to that estimator at that amplitude. Beside them,
    the robot's physical speed gain at that command
    (:meth:`paperlib.robot.RobotParams.steady_speed_px`).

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
        [rad/sample/unit], ``x_a1``, ``theta_a1`` and ``physical_speed_gain``:
        the robot's steady speed per unit at that command, from its
        parameters [px/sample/unit].
    """
    seeds, methods = check_seeds(seeds), check_methods(methods)
    reference_methods = check_methods(noise_free_methods)
    p = study_params(params)
    rows = []
    for amplitude in amplitudes:
        amplitude = check_positive(amplitude, "every amplitude", "command units")
        physical = p.steady_speed_px(amplitude) * p.control_period / amplitude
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
                         "x_a1": c.loc["a1", "x"], "theta_a1": c.loc["a1", "theta"],
                         "physical_speed_gain": physical})
    return pd.DataFrame(rows)


def walls_study(seeds: Iterable[int] = range(10), methods: Iterable[str] = ("els", "pem"),
                n: int = 1200, amplitude: float = PRBS_AMPLITUDE, hold: int = PRBS_HOLD,
                params: RobotParams | None = None) -> pd.DataFrame:
    """What the collisions do: the same PRBS with and without walls, per seed.

    Each seed is its own PRBS experiment (``seed`` as in the shipped
    generator), run through the robot's camera (its noise seeded by
    ``seed``) once in the usual field and once in a field without reachable
    walls (:func:`~paperlib.studies.records.wall_free`). The shift of each
    coefficient, in standard errors of the fit with walls, says whether the
    collisions matter.

    Parameters
    ----------
    seeds : iterable of int
        PRBS and camera-noise seeds, one experiment each.
    methods : iterable of str
        Names from :data:`paperlib.studies.monte_carlo.ESTIMATORS`.
    n, hold : int
        Samples per record and PRBS bit length [samples].
    amplitude : float
        PRBS level [command units].
    params : RobotParams, optional

    Returns
    -------
    pandas.DataFrame
        One row per seed, method, line and coefficient: ``collisions``,
        ``with_walls``, ``without``, ``stderr`` and ``shift`` (in standard errors).
    """
    seeds, methods = check_seeds(seeds), check_methods(methods)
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


#: Robots of :func:`input_lag_study`: the calibrated one and three with a cause switched off.
LAG_VARIANTS = {
    "the robot": {},
    "no servo lag": {"servo_time_constant": 1e-4},
    "camera in step with the control": {"frame_rate": 1.0 / DEFAULT_PARAMS.control_period},
    "both": {"servo_time_constant": 1e-4, "frame_rate": 1.0 / DEFAULT_PARAMS.control_period},
}


def input_lag_study(variants: Mapping[str, dict] | None = None, n: int = 1200, seed: int = 1,
                    delay: int = paper.DELAY, params: RobotParams | None = None) -> pd.DataFrame:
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
    base = study_params(params)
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


def considerations_summary(loop: pd.DataFrame, amplitude: pd.DataFrame,
                           walls: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """The three considerations of section 3.1 reduced to what their figure shows.

    Parameters
    ----------
    loop : pandas.DataFrame
        :func:`paperlib.studies.open_closed_loop_study`.
    amplitude : pandas.DataFrame
        :func:`amplitude_study`.
    walls : pandas.DataFrame
        :func:`walls_study`.

    Returns
    -------
    dict of str to pandas.DataFrame
        ``"loop"``: index ``(method, seed)``, columns ``open``, ``closed``
        (turn-gain error, relative); ``"amplitude"``: index ``(method,
        amplitude)``, columns ``mean``, ``std`` of the speed gain over the
        seeds (NaN spread for the single noise-free fits); ``"walls"``: one row
        per method and colliding record, ``collisions`` and ``shift`` (the
        largest ``|shift|`` of its coefficients, in standard errors).
    """
    wide = loop.pivot_table(index=["method", "seed"], columns="record", values="gain_error")
    wide = wide.reindex(list(dict.fromkeys(loop["method"])), level="method")[["open", "closed"]]
    wide.columns.name = None
    by = amplitude.groupby(["method", "amplitude"], sort=False)
    gains = by["speed_gain"].agg(["mean", "std"])
    hit = walls[walls["collisions"] > 0]                 # a record without collision: no shift
    worst = hit.assign(size=hit["shift"].abs()).groupby(["method", "seed"], sort=False).agg(
        collisions=("collisions", "first"), shift=("size", "max")).reset_index()
    return {"loop": wide, "amplitude": gains, "walls": worst}
