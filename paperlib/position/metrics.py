"""Metrics of the path-following runs: progress, cross-track error, waypoint times, overshoot,
effort, and how the heading moved at the end of a run (arrived, orbit or limit cycle).

Everything is measured on the robot's *actual* pose (:attr:`PathRuns.true`) in isotropic
pixels (y scaled to x pixels, :attr:`PathRuns.aspect`) unless a docstring says otherwise.

A cross-track error alone ranks a robot that stops early as well as one that drives the
whole path: the distance to the path is small where the robot stays. So
:func:`path_metrics` gives beside it the ``progress`` each run made and whether it
finished, and :func:`cross_track_until` measures the cross-track error over a stretch of
the path that every run compared has covered.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..prediction import default_horizon
from ..robot import wrap_angle

if TYPE_CHECKING:
    from .runs import PathRuns

__all__ = ["MOTIONS", "cross_track", "cross_track_until", "heading_cycle", "path_metrics",
           "path_progress", "prediction_error", "sweep_summary"]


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


def path_progress(runs: PathRuns) -> np.ndarray:
    """Fraction of its path each robot has covered, sample by sample.

    At each sample the robot's actual position is projected on the segment it
    drives (the one that ends at the waypoint its controller aims at,
    ``runs.target``), clipped to that segment; the arc length to that point,
    over the path's length (start, then the waypoints), is the progress, kept
    at its largest so far (backing up does not undo it).

    Parameters
    ----------
    runs : PathRuns

    Returns
    -------
    numpy.ndarray
        Shape ``(K, n)``, values in ``[0, 1]`` [-].
    """
    iso = np.array([1.0, runs.aspect])
    out = np.empty(runs.target.shape)
    for i in range(runs.target.shape[1]):
        vertices = _polyline(runs.start[i], runs.paths[i]) * iso
        seg = np.diff(vertices, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        cum = np.r_[0.0, np.cumsum(length)]
        j = runs.target[:, i]
        xy = runs.true[:, i, :2] * iso
        along = ((xy - vertices[j]) * seg[j]).sum(axis=1) / np.maximum(length[j], 1e-12)
        s = cum[j] + np.clip(along, 0.0, length[j])
        out[:, i] = np.maximum.accumulate(s) / max(cum[-1], 1e-12)
    return out


def _passes(xy, vertices, arrive):
    """Sample at which each waypoint is passed: its arrival, or for one missed (``-1``) the
    closest approach to it between the previous pass and the next arrival."""
    passed = np.empty(len(arrive), dtype=int)
    prev = 0
    for j, a in enumerate(arrive):
        if a < 0:
            later = [b for b in arrive[j + 1:] if b >= 0]
            seg = xy[prev:(later[0] + 1 if later else len(xy))]
            a = prev + int(np.argmin(np.hypot(*(seg - vertices[j + 1]).T))) if len(seg) \
                else prev
        passed[j] = prev = int(a)
    return passed


def path_metrics(runs: PathRuns, reach_radius: float | None = None) -> pd.DataFrame:
    """Progress, cross-track error, time to each waypoint, overshoot and effort of every case.

    All measured on the robot's *actual* pose, in isotropic pixels (y scaled
    to x pixels). The evaluation window of a case ends when it first comes
    within ``reach_radius`` of its last waypoint (or at the end of the run).

    * ``cross_track_rms``: RMS distance to the path (start, then the waypoints) [px]
      over the window; read it with ``progress``: a robot that stops early is
      measured on a shorter and easier part of the path;
    * ``progress``: fraction of the path's length covered (:func:`path_progress`;
      1 for a case that reached its last waypoint) [-];
    * ``t_wp{i}``: first time within ``reach_radius`` of waypoint ``i``, after
      the previous one reached [s] (NaN: never); ``t_end`` is that of the last
      one, the time to finish; ``reached_end``: the last waypoint was reached;
      ``missed``: intermediate waypoints never within ``reach_radius``;
      ``reached_all``: none missed;
    * ``overshoot_max``: the largest swing outwards past a waypoint reached [px]: at an
      intermediate waypoint the distance beyond the waypoint along the outer
      bisector of the corner, at the last one the distance beyond it along the
      final segment, each taken from the pass of the previous waypoint on (its
      arrival, or for a waypoint missed, the closest approach to it);
    * ``effort_rms``: RMS wheel command [command units]; ``command_changes``:
      mean ``|u_k - u_{k-1}|`` per wheel and sample;
    * ``length_ratio``: distance driven over the path's length; ``extra_turns``:
      heading turned (``sum |dtheta|``) beyond the path's corners, in full
      turns: weaving, a heading limit cycle and orbiting all add to it
      (:func:`heading_cycle` tells them apart).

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
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"reach_radius must be a positive distance in px, got {reach_radius!r}.")
    iso = np.array([1.0, runs.aspect])
    progress = path_progress(runs)
    rows = []
    for i in range(runs.true.shape[1]):
        xy = runs.true[:, i, :2] * iso
        theta = runs.true[:, i, 2]
        vertices = _polyline(runs.start[i], runs.paths[i]) * iso
        w = len(vertices) - 1
        arrive = np.full(w, -1)
        k0 = 0
        for j in range(w):
            hit = np.flatnonzero(np.hypot(*(xy[k0:] - vertices[j + 1]).T) < radius)
            if hit.size:                 # a missed waypoint leaves the search where it was
                k0 = arrive[j] = k0 + int(hit[0])
        times = np.where(arrive >= 0, runs.t[np.maximum(arrive, 0)], np.nan)
        passed = _passes(xy, vertices, arrive)
        end = arrive[-1] + 1 if arrive[-1] >= 0 else len(runs.t)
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
            if arrive[j - 1] < 0:
                over.append(np.nan)               # never reached: no overshoot to measure
                continue
            # from the pass of the previous waypoint to the arrival at the next one
            begin = passed[j - 2] if j >= 2 else 0
            stop = len(runs.t) if j == w or arrive[j] < 0 else arrive[j] + 1
            over.append(max(0.0, float(((xy[begin:stop] - vertices[j]) @ normal).max())))
        u = runs.commands[window, i]
        corners = _corner_turns(runs.start[i], vertices)
        driven = np.hypot(*np.diff(xy[window], axis=0).T).sum()
        row = dict(runs.cases.iloc[i])
        row.update(cross_track_rms=float(np.sqrt(np.mean(cte ** 2))),
                   cross_track_max=float(cte.max()),
                   progress=1.0 if arrive[-1] >= 0 else float(progress[end - 1, i]),
                   **{f"t_wp{j + 1}": times[j] for j in range(w)}, t_end=times[-1],
                   reached_end=bool(arrive[-1] >= 0),
                   missed=int((arrive[:-1] < 0).sum()),
                   reached_all=bool((arrive >= 0).all()),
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


def _corner_turns(start, vertices):
    """Total heading change the path asks for [rad]: the initial turn and each corner."""
    seg = np.diff(vertices, axis=0)
    angles = np.arctan2(seg[:, 1], seg[:, 0])
    turns = np.abs(wrap_angle(np.diff(np.r_[start[2], angles])))
    return float(turns.sum())


def cross_track_until(runs: PathRuns, progress: float) -> pd.Series:
    """RMS cross-track error of each case over the first ``progress`` of its path.

    The samples from the start to the first one at which :func:`path_progress`
    reaches ``progress``: give the smallest progress of the runs compared and
    every run is measured on the same stretch of path.

    Parameters
    ----------
    runs : PathRuns
    progress : float
        Fraction of the path's length, in ``(0, 1]`` [-].

    Returns
    -------
    pandas.Series
        RMS distance to the path [isotropic px] per case (index of ``runs.cases``);
        NaN for a case that never covered ``progress`` of its path.
    """
    if not (np.isfinite(progress) and 0 < progress <= 1):
        raise ValueError(f"progress must be a fraction of the path in (0, 1], got {progress!r}; "
                         "e.g. the smallest 'progress' of path_metrics over the runs compared.")
    iso = np.array([1.0, runs.aspect])
    covered = path_progress(runs) >= progress - 1e-9
    out = []
    for i in range(runs.true.shape[1]):
        first = np.flatnonzero(covered[:, i])
        if not first.size:
            out.append(np.nan)
            continue
        vertices = _polyline(runs.start[i], runs.paths[i]) * iso
        cte = cross_track(runs.true[:first[0] + 1, i, :2] * iso, vertices)
        out.append(float(np.sqrt(np.mean(cte ** 2))))
    return pd.Series(out, index=runs.cases.index, name="cross_track_until")


#: What :func:`heading_cycle` calls each kind of motion.
MOTIONS = ("arrived", "orbit", "limit cycle", "steady")


def heading_cycle(runs: PathRuns, since: float | None = None) -> pd.DataFrame:
    """How each robot moved over the end of its run: arrived, orbiting or in a limit cycle.

    Over the samples from ``since`` on, on the actual pose:

    * ``turns``: all the turning, ``sum |dtheta| / 2 pi`` [turns], back and forth;
    * ``net_turns``: the turning that adds up, ``sum dtheta / 2 pi`` [turns]; a
      robot circling a point turns once per lap, one swinging back and forth
      ends near where it began;
    * ``swing``: half the range of the heading [rad]; ``period``: of the heading's
      swing [s], twice the mean time between crossings of its mean (NaN with
      fewer than three crossings);
    * ``box_x``, ``box_y``: extent of the positions [image px];
    * ``gap_min``, ``gap_max``: distance to the waypoint aimed at at the end
      [isotropic px]; ``approach``: mean speed towards it [px/s];
    * ``speed``: mean magnitude of the speed along the heading [px/s];
      ``backward``: fraction of the samples driven in reverse [-];
    * ``motion``: ``"arrived"`` (within the acceptance radius of its last waypoint
      at the end), else ``"orbit"`` if ``|net_turns| >= 1``, else ``"limit cycle"``
      if ``turns >= 1`` (the heading swings, a turn or more back and forth, without
      going round), else ``"steady"``.

    Parameters
    ----------
    runs : PathRuns
    since : float, optional
        Start of the window [s]; default the second half of the run.

    Returns
    -------
    pandas.DataFrame
        One row per case: the columns of ``runs.cases`` and the measures above.
    """
    t = runs.t
    since = t[-1] / 2 if since is None else float(since)
    k0 = int(np.searchsorted(t, since - 1e-9))
    if not np.isfinite(since) or k0 > len(t) - 3:
        raise ValueError(f"since = {since!r} s leaves fewer than 3 samples of the {t[-1]:.2f} s "
                         "run; give an earlier time.")
    iso = np.array([1.0, runs.aspect])
    last = runs.paths.shape[1] - 1
    rows = []
    for i in range(runs.true.shape[1]):
        step = wrap_angle(np.diff(runs.true[k0:, i, 2]))
        heading = np.r_[0.0, np.cumsum(step)]
        sign = np.sign(heading - heading.mean())
        cross = np.flatnonzero(sign[1:] * sign[:-1] < 0)
        xy = runs.true[k0:, i, :2]
        goal = runs.paths[i, runs.target[-1, i]] * iso
        gap = np.hypot(*(xy * iso - goal).T)
        theta = runs.true[k0:-1, i, 2]
        forward = (np.diff(xy * iso, axis=0) * np.column_stack([np.cos(theta), np.sin(theta)])
                   ).sum(axis=1) / (t[1] - t[0])
        turns, net = float(np.abs(step).sum() / (2 * np.pi)), float(step.sum() / (2 * np.pi))
        arrived = runs.target[-1, i] == last and gap[-1] < runs.radius
        motion = MOTIONS[0 if arrived else 1 if abs(net) >= 1 else 2 if turns >= 1 else 3]
        row = dict(runs.cases.iloc[i])
        row.update(turns=turns, net_turns=net, swing=float(np.ptp(heading) / 2),
                   period=float(2 * (t[k0 + cross[-1]] - t[k0 + cross[0]]) / (len(cross) - 1))
                   if len(cross) >= 3 else np.nan,
                   box_x=float(np.ptp(xy[:, 0])), box_y=float(np.ptp(xy[:, 1])),
                   gap_min=float(gap.min()), gap_max=float(gap.max()),
                   approach=float((gap[0] - gap[-1]) / (t[-1] - t[k0])),
                   speed=float(np.abs(forward).mean()), backward=float((forward < 0).mean()),
                   motion=motion)
        rows.append(row)
    return pd.DataFrame(rows)


def sweep_summary(metrics: pd.DataFrame,
                  medians: Sequence[str] = ("progress", "cross_track_rms", "overshoot_max")
                  ) -> pd.DataFrame:
    """Completion and time to finish beside the medians of other metrics, per dead time and feed.

    Parameters
    ----------
    metrics : pandas.DataFrame
        :func:`path_metrics` rows (columns ``delay``, ``scheme``, ``reached_end``,
        ``t_end`` and those of ``medians``).
    medians : sequence of str
        Further columns whose median over the seeds is given.

    Returns
    -------
    pandas.DataFrame
        Index ``(delay, scheme)``; ``runs``, ``completed`` (runs that reached the
        last waypoint), ``t_end`` (median time to finish of those that did [s],
        NaN if none) and the medians.
    """
    need = ["delay", "scheme", "reached_end", "t_end", *medians]
    missing = [c for c in need if c not in metrics]
    if missing:
        raise ValueError(f"metrics has no column {missing}: give path_metrics() rows, and "
                         "add any extra column (e.g. cross_track_until) before summarising.")
    groups = metrics.groupby(["delay", "scheme"], sort=False)
    out = pd.DataFrame({"runs": groups.size(),
                        "completed": groups["reached_end"].sum().astype(int),
                        "t_end": groups["t_end"].median()})
    return out.join(groups[list(medians)].median())


def prediction_error(runs: PathRuns) -> pd.Series:
    """How far the pose the controller acted on was from what the camera later showed.

    For a case with dead time ``d`` the fed pose at sample ``k`` stands for
    the measurement ``h = d - 1`` samples later (the predictor's horizon); for
    the ``"none"`` scheme it is the measurement itself, ``h`` samples old by then.

    Parameters
    ----------
    runs : PathRuns
        From :func:`~paperlib.position.runs.follow_paths`; ``h = max(delay - 1, 1)``
        [samples] per case.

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
