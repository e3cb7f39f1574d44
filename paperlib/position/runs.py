"""Path following on the simulated robot: closed loops, their metrics and the delay sweep.

A *case* is one robot driven through the waypoints by a
:class:`paperlib.position.WaypointFollower` fed by one of three schemes:

* ``"none"``: the raw, late camera measurement;
* ``"predictor"``: the recursive d-step predictor of section 5 on all three
  outputs (Fig. 8 with x, y and theta), :class:`paperlib.prediction.RecursivePredictor`;
* ``"observer"``: the observer-based predictor, :class:`paperlib.prediction.ObserverPredictor`.

(:data:`paperlib.orientation.schemes.PATH_SCHEMES`, names and labels of the one vocabulary of
:mod:`paperlib.orientation.schemes`.)

All cases of a study run as one :class:`paperlib.robot.fleet.RobotFleet`, stepped in
lockstep; each case has its camera seed and its dead time (``delay``
samples: the robot's own 8 plus extra samples on the command link). Cases
with the same ``field`` share one field and see each other (several robots);
by default every case is alone in its own field.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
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
    predict_record,
)
from ..robot import DEFAULT_PARAMS, RobotFleet, RobotParams, footprints_overlap, wrap_angle
from .law import WaypointFollower

__all__ = ["PathRuns", "cross_track", "delay_sweep", "follow_paths", "overlap_report",
           "path_cases", "path_metrics", "prediction_error", "swap_cases", "swap_waypoints"]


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


# ------------------------------------------------------------------------------ metrics
def _polyline(start, path):
    """Vertices of a case's path: its start position, then its waypoints."""
    return np.vstack([start[:2], path])


def cross_track(points: ArrayLike, vertices: ArrayLike) -> np.ndarray:
    """Distance from each point to a polyline (the nearest of its segments).

    Parameters
    ----------
    points : array_like
        Shape ``(K, 2)`` [px].
    vertices : array_like
        Shape ``(w, 2)``, w >= 2 [px].

    Returns
    -------
    numpy.ndarray
        Shape ``(K,)`` [px].
    """
    p = np.asarray(points, dtype=float)[:, None, :]
    a = np.asarray(vertices, dtype=float)[:-1][None]
    b = np.asarray(vertices, dtype=float)[1:][None]
    ab = b - a
    length2 = np.maximum((ab ** 2).sum(-1), 1e-12)
    s = np.clip(((p - a) * ab).sum(-1) / length2, 0.0, 1.0)
    nearest = a + s[..., None] * ab
    return np.sqrt(((p - nearest) ** 2).sum(-1)).min(axis=1)


def path_metrics(runs: PathRuns, reach_radius: float | None = None) -> pd.DataFrame:
    """Cross-track error, time to each waypoint, overshoot and effort of every case.

    All measured on the robot's *actual* pose, in isotropic pixels (y scaled
    to x pixels). The evaluation window of a case ends when it first comes
    within ``reach_radius`` of its last waypoint (or at the end of the run).

    * ``cross_track_rms``: RMS distance to the path (start, then the waypoints) [px];
    * ``t_wp{i}``: first time within ``reach_radius`` of waypoint ``i``, after
      the previous one reached [s] (NaN: never); ``t_end`` is that of the last
      one; ``reached_end``: the last waypoint was reached; ``missed``:
      intermediate waypoints never within ``reach_radius``; ``reached_all``: none missed;
    * ``overshoot_max``: the largest swing outwards past a waypoint reached [px]: at an
      intermediate waypoint the distance beyond the waypoint along the outer
      bisector of the corner, at the last one the distance beyond it along the
      final segment, each taken from the previous waypoint on;
    * ``effort_rms``: RMS wheel command [command units]; ``command_changes``:
      mean ``|u_k - u_{k-1}|`` per wheel and sample;
    * ``length_ratio``: distance driven over the path's length; ``extra_turns``:
      heading turned beyond the path's corners, in full turns (weaving and
      orbiting add to both).

    Parameters
    ----------
    runs : PathRuns
    reach_radius : float, optional
        [px]; default the controller's acceptance radius.

    Returns
    -------
    pandas.DataFrame
        One row per case: the columns of ``runs.cases`` and the metrics.
    """
    radius = runs.radius if reach_radius is None else float(reach_radius)
    iso = np.array([1.0, runs.aspect])
    rows = []
    dt = runs.t[1] - runs.t[0]
    for i in range(runs.true.shape[1]):
        xy = runs.true[:, i, :2] * iso
        theta = runs.true[:, i, 2]
        vertices = _polyline(runs.start[i], runs.paths[i]) * iso
        w = len(vertices) - 1
        times = np.full(w, np.nan)
        k0 = 0
        for j in range(w):
            dist = np.hypot(*(xy[k0:] - vertices[j + 1]).T)
            hit = np.flatnonzero(dist < radius)
            if hit.size:                 # a missed waypoint leaves the search where it was
                k0 = k0 + int(hit[0])
                times[j] = runs.t[k0]
        end = int(round(times[-1] / dt)) + 1 if np.isfinite(times[-1]) else len(runs.t)
        window = slice(0, end)
        cte = cross_track(xy[window], vertices)
        over = []
        for j in range(1, w + 1):
            inward = vertices[j] - vertices[j - 1]
            inward = inward / max(np.hypot(*inward), 1e-12)
            if j < w:
                outward = vertices[j + 1] - vertices[j]
                outward = outward / max(np.hypot(*outward), 1e-12)
                normal = inward - outward
                norm = np.hypot(*normal)
                normal = inward if norm < 1e-9 else normal / norm
            else:
                normal = inward
            if not np.isfinite(times[j - 1]):
                over.append(np.nan)               # never reached: no overshoot to measure
                continue
            # from the arrival at the previous waypoint to the arrival at the next one
            known = [times[i] for i in range(j - 1) if np.isfinite(times[i])]
            begin = int(round(known[-1] / dt)) if known else 0
            stop = len(runs.t) if j == w or not np.isfinite(times[j]) \
                else int(round(times[j] / dt)) + 1
            over.append(max(0.0, float(((xy[begin:stop] - vertices[j]) @ normal).max())))
        u = runs.commands[window, i]
        corners = _corner_turns(runs.start[i], vertices)
        driven = np.hypot(*np.diff(xy[window], axis=0).T).sum()
        row = dict(runs.cases.iloc[i])
        row.update(cross_track_rms=float(np.sqrt(np.mean(cte ** 2))),
                   cross_track_max=float(cte.max()),
                   **{f"t_wp{j + 1}": times[j] for j in range(w)}, t_end=times[-1],
                   reached_end=bool(np.isfinite(times[-1])),
                   missed=int(np.isnan(times[:-1]).sum()),
                   reached_all=bool(np.isfinite(times).all()),
                   overshoot_max=float(np.nanmax(over)) if np.isfinite(over).any() else np.nan,
                   overshoot_last=float(over[-1]),
                   effort_rms=float(np.sqrt(np.mean(u ** 2))),
                   command_changes=float(np.abs(np.diff(u, axis=0)).mean()) if len(u) > 1
                   else 0.0,
                   length_ratio=float(driven / np.hypot(*np.diff(vertices, axis=0).T).sum()),
                   extra_turns=float((np.abs(np.diff(theta[window])).sum() - corners)
                                     / (2 * np.pi)))
        rows.append(row)
    return pd.DataFrame(rows)


def prediction_error(runs: PathRuns) -> pd.Series:
    """How far the pose the controller acted on was from what the camera later showed.

    For a case with dead time ``d`` the fed pose at sample ``k`` stands for
    the measurement ``h = d - 1`` samples later (the predictor's horizon); for
    the ``"none"`` scheme it is the measurement itself, ``h`` samples old by then.

    Parameters
    ----------
    runs : PathRuns
        From :func:`follow_paths`; ``h = max(delay - 1, 1)`` [samples] per case.

    Returns
    -------
    pandas.Series
        RMS distance [isotropic px] per case, index of ``runs.cases``.
    """
    iso = np.array([1.0, runs.aspect])
    out = []
    for i, d in enumerate(runs.cases["delay"].to_numpy()):
        h = max(default_horizon(int(d)), 1)          # >= 1: the fed pose is compared h later
        err = (runs.fed[:-h, i, :2] - runs.measured[h:, i, :2]) * iso
        out.append(float(np.sqrt(np.mean((err ** 2).sum(axis=1)))))
    return pd.Series(out, index=runs.cases.index, name="prediction_error")


def _corner_turns(start, vertices):
    """Total heading change the path asks for [rad]: the initial turn and each corner."""
    seg = np.diff(vertices, axis=0)
    angles = np.arctan2(seg[:, 1], seg[:, 0])
    turns = np.abs(wrap_angle(np.diff(np.r_[start[2], angles])))
    return float(turns.sum())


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
        One row per field: ``field, scheme, delay, seed``, ``min_distance_cm`` (centres,
        actual poses), ``overlap_samples`` (samples where two squares share
        area), ``all_arrived`` (every robot within the acceptance radius of its
        goal at the end) and ``t_all_arrived`` [s].
    """
    rows = []
    iso = np.array([1.0, runs.aspect])
    for field, group in runs.cases.groupby("field", sort=True):
        index = group.index.to_numpy()
        poses = runs.true[:, index]
        closest = np.inf
        overlaps = np.zeros(len(runs.t), dtype=bool)
        for a in range(len(index)):
            for b in range(a + 1, len(index)):
                dx = (poses[:, a, 0] - poses[:, b, 0]) / params.px_per_m_x
                dy = (poses[:, a, 1] - poses[:, b, 1]) / params.px_per_m_y
                closest = min(closest, float(np.hypot(dx, dy).min()))
                overlaps |= footprints_overlap(poses[:, a], poses[:, b], params)
        goal = runs.paths[index, -1] * iso
        dist = np.hypot(*(poses[:, :, :2] * iso - goal[None]).transpose(2, 0, 1))
        inside = (dist < runs.radius).all(axis=1)
        first = np.flatnonzero(inside)
        rows.append(dict(field=int(field), scheme=group["scheme"].iloc[0],
                         delay=int(group["delay"].iloc[0]), seed=int(group["seed"].iloc[0]),
                         min_distance_cm=100 * closest, overlap_samples=int(overlaps.sum()),
                         all_arrived=bool(inside[-1]),
                         t_all_arrived=float(runs.t[first[0]]) if first.size else np.nan))
    return pd.DataFrame(rows)
