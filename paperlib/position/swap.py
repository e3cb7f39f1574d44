"""Several robots in one field on many geometries: starts drawn on a circle, goals permuted.

One swap of three robots is one geometry: whether the avoidance rule keeps the
footprints apart there says little about the next. :func:`swap_geometries`
draws ``count`` of them from a seed (centre, radius and spacing of the starts on
a circle, and a goal pattern: the points opposite the starts, so that all paths
cross near the centre, a rotation of the starts, or a pairwise swap with the
other robots parked at their own starts); :func:`swap_study` runs every
geometry with every feed and dead time, and optionally without the rule, as one
batch of :func:`~paperlib.position.runs.follow_paths`; :func:`swap_failures`
counts, per feed and dead time, the fields in which footprints touched and
those in which the robots did not all arrive.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import paper
from ..model import PAPER_MODEL, RobotModel
from ..orientation.schemes import PATH_SCHEMES
from ..robot import DEFAULT_PARAMS, RobotParams
from .runs import PathRuns, follow_paths, overlap_report, swap_cases

__all__ = ["SwapGeometries", "goal_patterns", "swap_failures", "swap_geometries",
           "swap_study"]


def goal_patterns(robots: int = 3) -> list[tuple[str, tuple[int, ...] | None]]:
    """The goal assignments of a swap, by name: opposite points, rotations, pairwise swaps.

    Parameters
    ----------
    robots : int
        Robots in the field (>= 2).

    Returns
    -------
    list of (str, tuple or None)
        ``("opposite", None)``: each robot to the point of the circle opposite its
        start; ``("rotate k", p)`` and ``("swap i-j", p)``: robot ``r`` to the start
        of robot ``p[r]`` (robots numbered from 1 in the names).
    """
    if isinstance(robots, bool) or int(robots) != robots or robots < 2:
        raise ValueError(f"robots must be a whole number >= 2, got {robots!r}.")
    n = int(robots)
    out: list[tuple[str, tuple[int, ...] | None]] = [("opposite", None)]
    out += [(f"rotate {k}", tuple((r + k) % n for r in range(n))) for k in range(1, n)]
    for i, j in itertools.combinations(range(n), 2):
        perm = list(range(n))
        perm[i], perm[j] = j, i
        out.append((f"swap {i + 1}-{j + 1}", tuple(perm)))
    return out


@dataclass
class SwapGeometries:
    """Start poses and goals of ``g`` fields of ``r`` robots.

    Attributes
    ----------
    starts : numpy.ndarray
        Shape ``(g, r, 3)``: ``x, y`` [px], ``theta`` [rad], each robot facing its goal
        (a parked robot faces the centre).
    goals : numpy.ndarray
        Shape ``(g, r, 1, 2)``: one waypoint per robot [px].
    table : pandas.DataFrame
        One row per geometry: ``geometry, pattern, centre_x, centre_y`` [px],
        ``radius`` [isotropic px] and ``closest_start`` [isotropic px].
    """

    starts: np.ndarray
    goals: np.ndarray
    table: pd.DataFrame


def swap_geometries(count: int, seed: int, robots: int = 3,
                    centre: tuple[float, float] = (240.0, 180.0),
                    radius: tuple[float, float] = (95.0, 120.0), jitter: float = 20.0,
                    min_gap: float = 1.2, params: RobotParams = DEFAULT_PARAMS
                    ) -> SwapGeometries:
    """Draw ``count`` swap geometries: starts on a circle, goals by :func:`goal_patterns`.

    Geometry ``i`` takes the pattern ``i`` modulo the number of patterns, so any
    ``count`` of at least that number holds every pattern. Its circle has a centre
    within ``jitter`` of ``centre`` and a radius drawn in ``radius``; the starts
    lie on it at a random rotation, with gaps drawn around the circle of at least
    ``min_gap``.

    Parameters
    ----------
    count : int
        Geometries (>= 1).
    seed : int
        Seed of the draw.
    robots : int
        Robots per field.
    centre : tuple
        Mean centre ``(x, y)`` [image px].
    radius : tuple
        Range of the circle's radius [isotropic px; y is scaled back to image px].
    jitter : float
        Largest shift of the centre along x and y [px].
    min_gap : float
        Smallest angle between neighbouring starts on the circle [rad].
    params : RobotParams
        Camera scales (isotropic axes).

    Returns
    -------
    SwapGeometries
    """
    if isinstance(count, bool) or int(count) != count or count < 1:
        raise ValueError(f"count must be a whole number of geometries >= 1, got {count!r}.")
    patterns = goal_patterns(robots)
    n = int(robots)
    if not (0 < min_gap and n * min_gap < 2 * np.pi):
        raise ValueError(f"min_gap = {min_gap!r} rad cannot fit {n} starts on a circle: keep it "
                         f"in (0, {2 * np.pi / n:.3f}).")
    low, high = radius
    if not (0 < low <= high):
        raise ValueError(f"radius must be a range (low, high) with 0 < low <= high px, got "
                         f"{radius!r}.")
    rng = np.random.default_rng(seed)
    aspect = params.px_per_m_y / params.px_per_m_x
    starts = np.empty((int(count), n, 3))
    goals = np.empty((int(count), n, 1, 2))
    rows = []
    for g in range(int(count)):
        c = np.asarray(centre, dtype=float) + rng.uniform(-jitter, jitter, 2)
        r = rng.uniform(low, high)
        gaps = rng.dirichlet(np.full(n, 4.0)) * 2 * np.pi
        while gaps.min() < min_gap:
            gaps = rng.dirichlet(np.full(n, 4.0)) * 2 * np.pi
        phi = rng.uniform(0, 2 * np.pi) + np.r_[0.0, np.cumsum(gaps[:-1])]
        xy = np.column_stack([c[0] + r * np.cos(phi), c[1] + r * np.sin(phi) * aspect])
        name, perm = patterns[g % len(patterns)]
        goal = 2 * c - xy if perm is None else xy[list(perm)]
        aim = np.where(np.hypot(*(goal - xy).T)[:, None] > 1e-9, goal - xy, c - xy)
        starts[g] = np.column_stack([xy, np.arctan2(aim[:, 1] / aspect, aim[:, 0])])
        goals[g, :, 0] = goal
        iso = xy * [1.0, 1.0 / aspect]
        closest = min(np.hypot(*(iso[a] - iso[b])) for a, b in itertools.combinations(range(n), 2))
        rows.append(dict(geometry=g, pattern=name, centre_x=c[0], centre_y=c[1], radius=r,
                         closest_start=float(closest)))
    return SwapGeometries(starts=starts, goals=goals, table=pd.DataFrame(rows))


def swap_study(geometries: SwapGeometries, *, avoid: float,
               schemes: Sequence[str] = PATH_SCHEMES, delays: Iterable[int] = (paper.DELAY,),
               seed: int = 0, without_rule: tuple[str, int] | None = ("predictor", paper.DELAY),
               duration: float = 5.0, params: RobotParams = DEFAULT_PARAMS,
               model: RobotModel = PAPER_MODEL, **law: object) -> tuple[pd.DataFrame, PathRuns]:
    """Every geometry with every feed and dead time (and one feed without the rule), one batch.

    Parameters
    ----------
    geometries : SwapGeometries
        From :func:`swap_geometries`.
    avoid : float
        Influence distance of the avoidance rule [px] (``avoid`` of
        :class:`~paperlib.position.WaypointFollower`).
    schemes : sequence of str
        Feeds, from :data:`~paperlib.orientation.schemes.PATH_SCHEMES`.
    delays : iterable of int
        Dead times [samples], each >= the robot's own.
    seed : int
        Camera seeds: geometry ``i`` takes the field seed ``seed + i`` of
        :func:`~paperlib.position.runs.swap_cases` for all its feeds and dead times.
    without_rule : tuple, optional
        ``(scheme, delay)`` run once more on every geometry without the
        avoidance rule; None: not run.
    duration : float
        Length of every run [s].
    params, model
        The robots and the model of the predictors and of the wheel map.
    **law
        Further keywords of :class:`~paperlib.position.WaypointFollower`
        (``k_rho``, ``k_alpha``, ``v_max``, ``radius``, ``command_limit``).

    Returns
    -------
    report : pandas.DataFrame
        :func:`~paperlib.position.runs.overlap_report` of every field, with
        ``geometry``, ``pattern`` and ``rule`` (False for the runs without it).
    runs : PathRuns
    """
    if not isinstance(geometries, SwapGeometries):
        raise ValueError("geometries must be a SwapGeometries; draw it with swap_geometries().")
    if not (np.isfinite(avoid) and avoid > 0):
        raise ValueError(f"avoid must be a positive distance in px, got {avoid!r}.")
    delays = list(delays)
    robots = geometries.starts.shape[1]
    frames, field = [], 0
    for g in range(len(geometries.starts)):
        runs = [(list(schemes), delays, True)]
        if without_rule is not None:
            runs.append(([without_rule[0]], [int(without_rule[1])], False))
        for sch, dls, rule in runs:
            cases = swap_cases(sch, dls, seeds=[seed + g], robots=robots)
            cases = cases.assign(field=cases["field"] + field, geometry=g, rule=rule,
                                 avoid=avoid if rule else np.nan)
            field = int(cases["field"].max()) + 1
            frames.append(cases)
    cases = pd.concat(frames, ignore_index=True)
    g, r = cases["geometry"].to_numpy(), cases["robot"].to_numpy()
    runs = follow_paths(geometries.goals[g, r], cases, geometries.starts[g, r],
                        duration=duration, params=params, model=model, **law)
    report = overlap_report(runs, params).drop(columns="avoid")
    report.insert(4, "pattern", geometries.table["pattern"].to_numpy()[report["geometry"]])
    return report, runs


def swap_failures(report: pd.DataFrame) -> pd.DataFrame:
    """The avoidance rule's failures over the geometries, per rule, dead time and feed.

    Parameters
    ----------
    report : pandas.DataFrame
        :func:`swap_study`'s report.

    Returns
    -------
    pandas.DataFrame
        Index ``(rule, delay, scheme)``; ``fields`` (geometries run), ``touching``
        (fields in which two footprints shared area at some sample), ``not_arrived``
        (fields in which some robot was not at its goal at the end), ``failed``
        (either), ``closest_cm`` and ``median_closest_cm`` (closest approach of two
        centres over the fields, smallest and median [cm]) and ``t_arrived``
        (median time until all had arrived [s]).
    """
    need = {"rule", "delay", "scheme", "geometry", "overlap_samples", "all_arrived",
            "min_distance_cm", "t_all_arrived"}
    if not isinstance(report, pd.DataFrame) or not need <= set(report):
        raise ValueError(f"report must be swap_study()'s report, with columns {sorted(need)}.")
    rows = report.assign(touching=report["overlap_samples"] > 0,
                         not_arrived=~report["all_arrived"].astype(bool))
    rows["failed"] = rows["touching"] | rows["not_arrived"]
    groups = rows.groupby(["rule", "delay", "scheme"], sort=False)
    return groups.agg(fields=("geometry", "size"), touching=("touching", "sum"),
                      not_arrived=("not_arrived", "sum"), failed=("failed", "sum"),
                      closest_cm=("min_distance_cm", "min"),
                      median_closest_cm=("min_distance_cm", "median"),
                      t_arrived=("t_all_arrived", "median"))
