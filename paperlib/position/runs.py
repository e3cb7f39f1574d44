"""Path following on the simulated robot: closed loops, the feeds, the delay sweep, the swap.

A *case* is one robot driven through the waypoints by a
:class:`paperlib.position.WaypointFollower` fed by one of three schemes:

* ``"none"``: the raw, late camera measurement;
* ``"predictor"``: the recursive d-step predictor of section 5 on all three
  outputs (Fig. 8 with x, y and theta), :class:`paperlib.prediction.RecursivePredictor`;
* ``"observer"``: the observer-based predictor, :class:`paperlib.prediction.ObserverPredictor`.

(:data:`paperlib.orientation.schemes.PATH_SCHEMES`, names and labels of the one vocabulary of
:mod:`paperlib.orientation.schemes`.)

The metrics of the runs are :mod:`paperlib.position.metrics`; the swap on many
geometries is :mod:`paperlib.position.swap`.

All cases of a study run as one :class:`paperlib.robot.fleet.RobotFleet`, stepped in
lockstep; each case has its camera seed and its dead time (``delay``
samples: the robot's own 8 plus extra samples on the command link). Cases
with the same ``field`` share one field and see each other (several robots);
by default every case is alone in its own field.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .. import paper
from ..model import PAPER_MODEL, RobotModel
from ..orientation.schemes import PATH_SCHEMES
from ..prediction import (
    ObserverPredictor,
    RecursivePredictor,
    camera_noise_std,
    default_horizon,
    noise_gain,
    predict_record,
)
from ..robot import DEFAULT_PARAMS, RobotFleet, RobotParams, footprints_overlap, wrap_angle
from .law import WaypointFollower
from .metrics import cross_track, path_metrics, prediction_error

__all__ = ["PathRuns", "compare_feeds", "cross_track", "delay_sweep", "follow_paths",
           "overlap_report", "path_cases", "path_metrics", "prediction_error", "swap_cases",
           "swap_waypoints"]


@dataclass
class PathRuns:
    """Recorded closed loops of a fleet, one column per case.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], shape ``(K,)``.
    measured, fed, true : numpy.ndarray
        Shape ``(K, n, 3)``: the camera's pose, the pose the controller acted
        on (measurement or prediction) and the robot's actual pose at each
        sample (``x, y`` [px], ``theta`` [rad]).
    commands : numpy.ndarray
        Shape ``(K, n, 2)``: ``u1, u2`` sent at each sample [command units].
    target : numpy.ndarray
        Shape ``(K, n)``: index of the waypoint aimed at.
    paths : numpy.ndarray
        Shape ``(n, w, 2)``: each case's waypoints [px].
    start : numpy.ndarray
        Shape ``(n, 3)``: initial poses.
    cases : pandas.DataFrame
        One row per case: ``scheme, delay, seed, field`` and any extra columns given.
    radius : float
        The controller's acceptance radius [px].
    aspect : float
        ``px_per_m_x / px_per_m_y``: y pixels to isotropic (x) pixels.
    """

    t: np.ndarray
    measured: np.ndarray
    fed: np.ndarray
    true: np.ndarray
    commands: np.ndarray
    target: np.ndarray
    paths: np.ndarray
    start: np.ndarray
    cases: pd.DataFrame
    radius: float
    aspect: float

    def to_pandas(self, case: int) -> pd.DataFrame:
        """One case as a DataFrame: the data schema plus ``*_fed`` and ``*_true`` columns.

        Parameters
        ----------
        case : int
            Column of the case (row of :attr:`cases`).

        Returns
        -------
        pandas.DataFrame
            Columns ``t`` [s], ``u1, u2`` [command units], measured ``x, y`` [px] and
            ``theta`` [rad], their ``*_fed`` and ``*_true`` versions, and ``target``
            (index of the waypoint aimed at); ``attrs`` holds the case's row.
        """
        df = pd.DataFrame({"t": self.t, "u1": self.commands[:, case, 0],
                           "u2": self.commands[:, case, 1]})
        for j, c in enumerate(("x", "y", "theta")):
            df[c] = self.measured[:, case, j]
        for j, c in enumerate(("x", "y", "theta")):
            df[f"{c}_fed"] = self.fed[:, case, j]
            df[f"{c}_true"] = self.true[:, case, j]
        df["target"] = self.target[:, case]
        df.attrs.update(self.cases.iloc[case].to_dict())
        return df

    def poses(self, case: int, model: RobotModel = PAPER_MODEL) -> dict[str, object]:
        """One case's poses for drawing: ``scheme``, ``t`` and arrays ``(K, 3)``.

        ``true`` and ``measured`` as recorded; ``ghost`` the eq. (5) prediction
        ``d - 1`` samples past the measurement: for a compensated case the pose
        its controller acted on, for the camera feed the same prediction made
        afterwards from its record (what the predictor would have fed it).

        Parameters
        ----------
        case : int
            Column of the case (row of :attr:`cases`).
        model : RobotModel
            Predictor model of the camera-feed case (its delay is set to the case's).

        Returns
        -------
        dict
            ``scheme`` (str), ``t`` [s] shape ``(K,)``, and ``true``, ``measured``,
            ``ghost`` of shape ``(K, 3)``: ``x, y`` [px], ``theta`` [rad] (``ghost``
            NaN for the last ``h`` samples of a camera-feed case).
        """
        scheme = str(self.cases["scheme"].iloc[case])
        ghost = self.fed[:, case]
        if scheme == "none":
            delay = int(self.cases["delay"].iloc[case])
            h = max(default_horizon(delay), 1)       # >= 1: the ghost shifts by h
            record = self.to_pandas(case)[["t", "u1", "u2", "x", "y", "theta"]]
            predicted = predict_record(RecursivePredictor(model.with_changes(delay=delay)),
                                       record, h)[["x", "y", "theta"]].to_numpy()
            ghost = np.full_like(predicted, np.nan)
            ghost[:len(ghost) - h] = predicted[h:]
        return dict(scheme=scheme, t=self.t, true=self.true[:, case],
                    measured=self.measured[:, case], ghost=ghost)


def path_cases(schemes: Sequence[str] = PATH_SCHEMES, delays: Sequence[int] = (paper.DELAY,),
               seeds: Iterable[int] = range(10)) -> pd.DataFrame:
    """Every combination of scheme, dead time and camera seed, one robot each.

    The case table of the position runs (:func:`follow_paths`); the heading loops' case
    table is :func:`paperlib.orientation.cases.make_cases`.

    Parameters
    ----------
    schemes : sequence of str
        Feeds of the controller, from :data:`~paperlib.orientation.schemes.PATH_SCHEMES`.
    delays : sequence of int
        Dead times [samples], each >= the robot's own (default the paper's 8).
    seeds : iterable of int
        Camera seeds.

    Returns
    -------
    pandas.DataFrame
        Columns ``scheme, delay, seed, field`` (each case in its own field).
    """
    rows = [(s, int(d), int(seed)) for d in delays for s in schemes for seed in seeds]
    if not rows:
        raise ValueError("no cases: give at least one scheme, delay and seed.")
    cases = pd.DataFrame(rows, columns=["scheme", "delay", "seed"])
    cases["field"] = np.arange(len(cases))
    return cases


def compare_feeds(record: pd.DataFrame,
                  process_std: Mapping[str, Mapping[str, float]] | None = None, *,
                  model: RobotModel = PAPER_MODEL, params: RobotParams = DEFAULT_PARAMS,
                  horizon: int | None = None, samples: int = 600
                  ) -> tuple[pd.DataFrame, dict[str, RecursivePredictor]]:
    """The predictors of the feeds side by side: the camera noise each passes, and its error.

    Rows: ``"eq. (5) predictor"`` (:class:`~paperlib.prediction.RecursivePredictor`),
    ``"observer predictor"`` (:class:`~paperlib.prediction.ObserverPredictor` with the
    camera's noise as measurement and as model error, the setting of the path runs) and
    ``"observer, <name>"`` for each entry of ``process_std``.

    Parameters
    ----------
    record : pandas.DataFrame
        A robot record of the data schema (``t, u1, u2, x, y, theta``) to predict.
    process_std : dict, optional
        ``name -> {output: model error}`` [px or rad per sample]: further observers.
    model : RobotModel
        The predictors' model (eq. 5).
    params : RobotParams
        The camera whose noise the observers assume
        (:func:`~paperlib.prediction.camera_noise_std`).
    horizon : int, optional
        Steps ahead [samples]; default ``model.delay - 1``.
    samples : int
        Length of the noise record of :func:`~paperlib.prediction.noise_gain` [samples].

    Returns
    -------
    table : pandas.DataFrame
        One row per predictor; columns ``("noise gain", c)`` (standard deviation of
        the prediction of white camera noise, per unit of noise [-]) and
        ``("RMSE h ahead", c)`` (error of the ``h``-step prediction of ``record``
        [px, rad]) for ``c`` in ``x, y, theta``.
    predictors : dict
        The predictors by row name (their ``gains`` for the observers).
    """
    columns = ["t", "u1", "u2", "x", "y", "theta"]
    if not isinstance(record, pd.DataFrame) or not set(columns) <= set(record):
        raise ValueError(f"record must be a DataFrame with columns {columns}, e.g. "
                         "paperlib.datasets.load('validation_trajectory').")
    r = camera_noise_std(params)
    feeds = {"eq. (5) predictor": RecursivePredictor(model),
             "observer predictor": ObserverPredictor(model, measurement_std=r)}
    for name, q in (process_std or {}).items():
        feeds[f"observer, {name}"] = ObserverPredictor(model, measurement_std=r, process_std=q)
    h = default_horizon(model.delay) if horizon is None else int(horizon)
    rows = {}
    for name, p in feeds.items():
        pred = predict_record(p, record[columns], h)
        rows[name] = {("noise gain", c): v for c, v in noise_gain(p, h, samples).items()}
        rows[name].update({(f"RMSE {h} ahead", c): float(np.sqrt(np.nanmean(
            (pred[c] - record[c]) ** 2))) for c in p.outputs})
    return pd.DataFrame.from_dict(rows, orient="index"), feeds


def follow_paths(waypoints: ArrayLike, cases: pd.DataFrame, start: ArrayLike, *,
                 duration: float = 10.0, params: RobotParams = DEFAULT_PARAMS,
                 model: RobotModel = PAPER_MODEL, process_std: dict[str, float] | None = None,
                 **law: object) -> PathRuns:
    """Run every case's closed loop on the simulated robot, all in one batch.

    Parameters
    ----------
    waypoints : array_like
        Shape ``(w, 2)`` for all cases, or ``(n, w, 2)`` [px].
    cases : pandas.DataFrame
        Columns ``scheme`` (one of :data:`~paperlib.orientation.schemes.PATH_SCHEMES`),
        ``delay`` [samples, >= the robot's own, ``model.delay``], ``seed`` and ``field``
        (see :func:`path_cases`).
    start : array_like
        Initial poses, shape ``(3,)`` or ``(n, 3)``: ``x, y`` [px], ``theta`` [rad].
    duration : float
        Length of every run [s].
    params : RobotParams
        The robots (their own dead time is the model's ``delay``).
    model : RobotModel
        The model of the predictors and of the wheel map (eq. 5); a case with
        ``delay`` d uses it with its delay set to d.
    process_std : dict, optional
        Model error of each line for the observer (default: equal to the
        camera's error, :func:`paperlib.prediction.camera_noise_std`).
    **law
        Keyword arguments of :class:`paperlib.position.WaypointFollower`
        (``k_rho``, ``k_alpha``, ``v_max``, ``radius``, ``command_limit``, ``avoid``).
        A column ``avoid`` in ``cases`` gives each case its own avoidance
        distance (NaN: none) instead.

    Returns
    -------
    PathRuns
    """
    cases = _check_cases(cases, model)
    n = len(cases)
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive time in seconds, got {duration!r}.")
    steps = int(round(duration / params.control_period))
    start = np.array(np.broadcast_to(np.asarray(start, dtype=float), (n, 3)))
    if "avoid" in cases:
        law = law | {"avoid": cases["avoid"].to_numpy(dtype=float)}
    follower = WaypointFollower(waypoints, n, model=model, params=params,
                                fields=cases["field"].to_numpy(), **law)
    fleet = RobotFleet(n, params, seeds=cases["seed"].tolist(),
                       extra_delay=(cases["delay"] - model.delay).to_numpy())
    predicted = np.flatnonzero(cases["scheme"].to_numpy() != "none")
    predictor = None
    if predicted.size:
        # one predictor for every compensated case: the eq. (5) ones are the observer's
        # special case with the gain [1, 0] (see paperlib.prediction.kalman)
        chosen = cases.iloc[predicted]
        predictor = ObserverPredictor(model, predicted.size, delay=chosen["delay"].to_numpy(),
                                      measurement_std=camera_noise_std(params),
                                      process_std=process_std,
                                      filtered=(chosen["scheme"] == "observer").to_numpy())
    measured = np.empty((steps, n, 3))
    fed = np.empty((steps, n, 3))
    true = np.empty((steps, n, 3))
    commands = np.empty((steps, n, 2))
    target = np.empty((steps, n), dtype=int)
    z = fleet.reset(start)
    u = np.zeros((2, n))
    for k in range(steps):
        true[k] = fleet.true_values()
        measured[k] = z
        pose = z.copy()
        if predictor is not None:
            if k == 0:
                predictor.reset(z[predicted])
            else:
                predictor.update(z[predicted], u[:, predicted])
            pose[predicted] = predictor.predict()
        fed[k] = pose
        u = np.array(follower.command(pose))
        target[k] = follower.target
        commands[k] = u.T
        z = fleet.step_values(u[0], u[1])
    return PathRuns(t=np.arange(steps) * params.control_period, measured=measured, fed=fed,
                    true=true, commands=commands, target=target, paths=follower.paths.copy(),
                    start=start, cases=cases.reset_index(drop=True), radius=follower.radius,
                    aspect=follower.aspect)


def _check_cases(cases, model):
    if not isinstance(cases, pd.DataFrame) or not {"scheme", "delay", "seed"} <= set(cases):
        raise ValueError("cases must be a DataFrame with columns scheme, delay, seed (and "
                         "optionally field); build it with path_cases().")
    if len(cases) == 0:
        raise ValueError("cases is empty; give at least one case.")
    cases = cases.copy()
    bad = sorted(set(cases["scheme"]) - set(PATH_SCHEMES))
    if bad:
        raise ValueError(f"unknown scheme(s) {bad}; use {list(PATH_SCHEMES)}.")
    delay = cases["delay"].to_numpy()
    if (delay != np.round(delay)).any() or (delay < model.delay).any():
        raise ValueError(f"delay must be a whole number of samples >= the robot's own dead time "
                         f"({model.delay}); extra samples are added on the command link.")
    if "field" not in cases:
        cases["field"] = np.arange(len(cases))
    return cases


def delay_sweep(waypoints: ArrayLike, start: ArrayLike, *, schemes: Sequence[str] = PATH_SCHEMES,
                delays: Sequence[int] = (paper.DELAY, paper.DELAY + 4, paper.DELAY + 8),
                seeds: Iterable[int] = range(10),
                duration: float = 10.0, params: RobotParams = DEFAULT_PARAMS,
                model: RobotModel = PAPER_MODEL, process_std: dict[str, float] | None = None,
                reach_radius: float | None = None,
                **law: object) -> tuple[pd.DataFrame, PathRuns]:
    """The what-if of the dead time: every scheme at every delay over every seed, one batch.

    Parameters
    ----------
    waypoints : array_like
        Shape ``(w, 2)`` [px], the same path for every case.
    start : array_like
        Initial pose ``x, y`` [px], ``theta`` [rad], shape ``(3,)``.
    schemes : sequence of str
        Schemes of :data:`~paperlib.orientation.schemes.PATH_SCHEMES`.
    delays : sequence of int
        Dead times [samples], each >= the robot's own.
    seeds : iterable of int
        Camera seeds.
    duration : float
        Length of every run [s].
    params : RobotParams
        The robots.
    model : RobotModel
        Model of the predictors and of the wheel map.
    process_std : dict, optional
        Model error of each line for the observer (see :func:`follow_paths`).
    reach_radius : float, optional
        Acceptance radius of :func:`path_metrics` [px]; default the controller's.
    **law
        Keyword arguments of :class:`paperlib.position.WaypointFollower`.

    Returns
    -------
    metrics : pandas.DataFrame
        :func:`path_metrics` of every case.
    runs : PathRuns
    """
    cases = path_cases(schemes, delays, seeds)
    runs = follow_paths(waypoints, cases, start, duration=duration, params=params, model=model,
                        process_std=process_std, **law)
    return path_metrics(runs, reach_radius), runs


# ----------------------------------------------------------------------- several robots
def swap_waypoints(centre: tuple[float, float], radius: float, n: int = 3,
                   angle: float = np.pi / 2) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal poses of ``n`` robots that swap to the opposite points of a circle.

    Parameters
    ----------
    centre : tuple
        ``(x, y)`` [px].
    radius : float
        Of the circle [isotropic px]; y is scaled back to image pixels.
    n : int
        Robots, equally spaced on the circle from ``angle``.
    angle : float
        Image angle of the first robot [rad].

    Returns
    -------
    start : numpy.ndarray
        Shape ``(n, 3)``: poses facing the centre.
    goals : numpy.ndarray
        Shape ``(n, 1, 2)``: the diametrically opposite points [px].
    """
    phi = angle + 2 * np.pi * np.arange(n) / n
    cx, cy = centre
    aspect = DEFAULT_PARAMS.px_per_m_y / DEFAULT_PARAMS.px_per_m_x
    x = cx + radius * np.cos(phi)
    y = cy + radius * np.sin(phi) * aspect
    start = np.column_stack([x, y, wrap_angle(phi + np.pi)])
    goals = np.column_stack([2 * cx - x, 2 * cy - y])[:, None, :]
    return start, goals


def swap_cases(schemes: Sequence[str] = ("none", "predictor"),
               delays: Sequence[int] = (paper.DELAY,), seeds: Iterable[int] = (0,),
               robots: int = 3) -> pd.DataFrame:
    """Cases of the swap: ``robots`` robots per field, one field per scheme, delay and seed.

    Parameters
    ----------
    schemes : sequence of str
        Schemes of the fields.
    delays : sequence of int
        Dead times [samples].
    seeds : iterable of int
        Field seeds (whole numbers >= 0).
    robots : int
        Robots per field.

    Returns
    -------
    pandas.DataFrame
        Columns ``scheme, delay, seed, field, robot``; the camera seed of robot
        ``r`` in a field is ``100 seed + r``.
    """
    rows = []
    field = 0
    for d in delays:
        for s in schemes:
            for seed in seeds:
                rows += [(s, int(d), 100 * int(seed) + r, field, r) for r in range(robots)]
                field += 1
    return pd.DataFrame(rows, columns=["scheme", "delay", "seed", "field", "robot"])


def overlap_report(runs: PathRuns, params: RobotParams = DEFAULT_PARAMS) -> pd.DataFrame:
    """For each field of a multi-robot run: the closest approach and whether footprints overlapped.

    Parameters
    ----------
    runs : PathRuns
        A run of :func:`swap_cases` (column ``field`` groups the robots).
    params : RobotParams
        Footprint and pixel scales (``px_per_m_x``, ``px_per_m_y`` [px per m]).

    Returns
    -------
    pandas.DataFrame
        One row per field: ``field, scheme, delay, seed``, any further column of
        ``runs.cases`` (its value for the field's first robot), ``min_distance_cm``
        (centres, actual poses), ``overlap_samples`` (samples where two squares share
        area), ``all_arrived`` (every robot within the acceptance radius of its
        goal at the end) and ``t_all_arrived`` [s].
    """
    rows = []
    iso = np.array([1.0, runs.aspect])
    extra = [c for c in runs.cases if c not in ("field", "scheme", "delay", "seed", "robot")]
    groups = list(runs.cases.groupby("field", sort=True))
    # every pair of robots of a field, all fields in one call of footprints_overlap
    pairs = [(a, b, f) for f, (_, g) in enumerate(groups)
             for i, a in enumerate(g.index) for b in g.index[i + 1:]]
    a, b, of = (np.array([p[j] for p in pairs], dtype=int) for j in range(3))
    gap = np.hypot((runs.true[:, a, 0] - runs.true[:, b, 0]) / params.px_per_m_x,
                   (runs.true[:, a, 1] - runs.true[:, b, 1]) / params.px_per_m_y)
    touch = footprints_overlap(runs.true[:, a], runs.true[:, b], params)
    goal = runs.paths[:, -1] * iso
    inside_all = np.hypot(*(runs.true[:, :, :2] * iso - goal[None]).transpose(2, 0, 1)) \
        < runs.radius
    for f, (field, group) in enumerate(groups):
        mine = of == f
        closest = float(gap[:, mine].min()) if mine.any() else np.inf
        overlaps = touch[:, mine].any(axis=1)
        inside = inside_all[:, group.index.to_numpy()].all(axis=1)
        first = np.flatnonzero(inside)
        rows.append(dict(field=int(field), scheme=group["scheme"].iloc[0],
                         delay=int(group["delay"].iloc[0]), seed=int(group["seed"].iloc[0]),
                         **{c: group[c].iloc[0] for c in extra},
                         min_distance_cm=100 * closest, overlap_samples=int(overlaps.sum()),
                         all_arrived=bool(inside[-1]),
                         t_all_arrived=float(runs.t[first[0]]) if first.size else np.nan))
    return pd.DataFrame(rows)
