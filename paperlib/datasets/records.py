"""The shipped datasets: how they are made, written, checked and read.

Three experiments on the simulated robot (:mod:`paperlib.robot`), each a CSV
file in ``data/`` with the columns of :data:`paperlib.datasets.schema.COLUMNS` and a
JSON sidecar (units, sampling time, seed, robot parameters, generator, and
the sha256 of the CSV bytes):

``step_response``
    Both wheels step from 0 to 15 at sample 8 (t = 0.216 s), 2.5 s long, like
    Fig. 4 of the paper; used to read off the dead time.
``prbs_identification``
    Independent PRBS on ``u1`` and ``u2`` (amplitude 10, each bit held for 3
    samples), 3600 samples (97.2 s), started in the middle of the field,
    like Fig. 5; used to fit eq. (4).
``validation_trajectory``
    A general trajectory across the field (Fig. 9): the robot is steered
    through a fixed list of way-points by a slow proportional heading law
    closed around :meth:`paperlib.robot.VirtualRobot.step`; used for the
    10-step-ahead prediction.

``python -m paperlib.datasets`` regenerates all three bit for bit;
``python -m paperlib.datasets --check`` verifies the shipped files against
their sidecars. :func:`load` reads a shipped dataset, :func:`read` reads and
validates anyone's CSV.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import io
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .. import __version__
from ..robot import DEFAULT_PARAMS, RobotParams, VirtualRobot
from ..signals import prbs, step
from . import paths
from .schema import COLUMNS, DataError, validate_data

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping, Sequence

__all__ = ["DESCRIPTIONS", "FORMATS", "GENERATORS", "NAMES", "PRBS_AMPLITUDE", "PRBS_HOLD",
           "PRBS_SAMPLES", "UNITS", "WAYPOINTS", "DatasetNotFoundError", "check", "generate",
           "load", "main", "metadata", "prbs_identification", "read", "step_response",
           "to_csv_bytes", "validation_trajectory", "write"]

#: Names of the shipped datasets, in the order they are generated.
NAMES = ("step_response", "prbs_identification", "validation_trajectory")
#: Units of the columns.
UNITS = {"t": "s", "u1": "command units (integer, -64..63), right motor",
         "u2": "command units (integer, -64..63), left motor",
         "x": "px (image x axis, to the right)", "y": "px (image y axis, pointing down)",
         "theta": "rad (from the image x axis towards y, unwrapped)"}
#: printf formats of the columns: fixed, so the bytes are reproducible.
FORMATS = ("%.3f", "%d", "%d", "%d", "%d", "%.6f")
#: Way-points of the validation trajectory [px], visited in order.
WAYPOINTS = ((300, 60), (300, 170), (80, 170), (190, 60), (60, 60), (180, 180), (320, 110),
             (120, 110))
#: Length of the shipped PRBS record ``prbs_identification`` [samples] (97.2 s).
PRBS_SAMPLES = 3600
#: PRBS level of the shipped record, on both wheels [command units].
PRBS_AMPLITUDE = 10.0
#: Samples each PRBS bit of the shipped record is held (3 x 27 ms).
PRBS_HOLD = 3


class DatasetNotFoundError(DataError, FileNotFoundError):
    """A CSV file that does not exist (both a ValueError and a FileNotFoundError)."""


# -- the experiments ------------------------------------------------------------------------
def step_response(params: RobotParams | None = None, seed: int = 3, amplitude: float = 15.0,
                  start: int = 8, n: int = 93,
                  initial: tuple[float, float, float] = (390.0, 50.0, 2.9)) -> pd.DataFrame:
    """Step of both wheels, like Fig. 4.

    Parameters
    ----------
    params : RobotParams, optional
        Robot parameters (:data:`paperlib.robot.DEFAULT_PARAMS`).
    seed : int
        Camera noise seed.
    amplitude : float
        Step size on both wheels [command units].
    start : int
        Sample at which the step starts (8 samples = 0.216 s).
    n : int
        Number of samples (93 = 2.5 s).
    initial : tuple of float
        Initial ``x, y`` [px] and ``theta`` [rad].

    Returns
    -------
    pandas.DataFrame
        Columns ``t, u1, u2, x, y, theta``; ``attrs["collisions"]`` counts the
        wall collisions.
    """
    u = step(n, amplitude, start)
    robot = _robot(params, seed)
    return _with_collisions(robot.run(u, u, initial=_pose(initial)), robot)


def prbs_identification(params: RobotParams | None = None, seed: int = 1,
                        n: int = PRBS_SAMPLES, amplitude: float = PRBS_AMPLITUDE,
                        hold: int = PRBS_HOLD,
                        initial: tuple[float, float, float] | None = None, *,
                        changes: Sequence[tuple[float, Mapping[str, Any]]] | None = None
                        ) -> pd.DataFrame:
    """A PRBS on both wheels, like Fig. 5, for fitting eq. (4).

    The two inputs are not independent: :func:`paperlib.signals.prbs` gives
    every seed the same maximum-length sequence started at another point, so
    ``u2`` is ``u1`` shifted (for the shipped record, ``seed=1``: delayed by
    252 samples, 6.8 s). They are uncorrelated at the lags eq. (4) uses.

    Parameters
    ----------
    params : RobotParams, optional
        Robot parameters.
    seed : int
        Seed of the camera noise and of ``u1``'s PRBS; ``u2`` uses ``seed + 100``
        (the same sequence, shifted).
    n : int
        Number of samples (:data:`PRBS_SAMPLES`, 3600 = 97.2 s).
    amplitude : float
        PRBS level [command units] (:data:`PRBS_AMPLITUDE`, 10).
    hold : int
        Samples each PRBS bit is held (:data:`PRBS_HOLD`, 3).
    initial : tuple of float, optional
        Initial ``x, y`` [px], ``theta`` [rad]; the middle of the field, heading 0,
        when omitted.
    changes : sequence of (float, mapping), optional
        Scheduled changes of the robot's build during the record
        (:class:`paperlib.robot.VirtualRobot`'s ``changes``); none for the shipped record.

    Returns
    -------
    pandas.DataFrame
        Columns ``t, u1, u2, x, y, theta``; ``attrs["collisions"]`` counts the
        wall collisions.
    """
    u1 = prbs(n, amplitude, hold=hold, seed=seed)
    u2 = prbs(n, amplitude, hold=hold, seed=seed + 100)
    robot = _robot(params, seed, changes)
    return _with_collisions(robot.run(u1, u2, initial=_pose(initial)), robot)


def validation_trajectory(params: RobotParams | None = None, seed: int = 7, n: int = 1000,
                          waypoints: Sequence[tuple[float, float]] = WAYPOINTS,
                          speed: float = 6.0, turn_gain: float = 3.0, reach_px: float = 15.0,
                          initial: tuple[float, float, float] = (120.0, 60.0, 0.0)
                          ) -> pd.DataFrame:
    """A general trajectory through way-points, for the prediction plot (Fig. 9).

    At each sample the host turns the measured bearing error ``e`` [rad] to
    the current way-point into ``u1 = c - g e``, ``u2 = c + g e`` with
    ``c = speed * max(cos e, 0)`` (slow down when facing away) and moves to
    the next way-point (cyclically) within ``reach_px``. The gain is low, so
    the loop stays well damped despite the dead time; the commands are the
    robot's integer commands.

    Parameters
    ----------
    params : RobotParams, optional
        Robot parameters.
    seed : int
        Camera noise seed.
    n : int
        Number of samples (1000 = 27 s).
    waypoints : sequence of (float, float)
        Points to visit [px].
    speed : float
        Common command when heading straight at the way-point [command units].
    turn_gain : float
        Differential command per radian of bearing error [command units/rad].
    reach_px : float
        Distance at which a way-point counts as reached [px].
    initial : tuple of float
        Initial ``x, y`` [px] and ``theta`` [rad].

    Returns
    -------
    pandas.DataFrame
        Columns ``t, u1, u2, x, y, theta``; ``attrs["collisions"]`` counts the
        wall collisions.
    """
    robot = _robot(params, seed)
    p = robot.params
    targets = [(float(wx), float(wy)) for wx, wy in waypoints]
    if not targets:
        raise ValueError("waypoints is empty; give at least one (x, y) point in px.")
    rows = np.empty((n, 6))
    pose = robot.reset(_pose(initial)).to_numpy()
    target = 0
    for k in range(n):
        x, y, theta = pose
        wx, wy = targets[target]
        if math.hypot(wx - x, wy - y) < reach_px:
            target = (target + 1) % len(targets)
            wx, wy = targets[target]
        # bearing in the metric image axes (the heading's axes), from pixels
        bearing = math.atan2((wy - y) / p.px_per_m_y, (wx - x) / p.px_per_m_x)
        error = (bearing - theta + math.pi) % (2 * math.pi) - math.pi
        common = speed * max(math.cos(error), 0.0)
        u1 = float(round(common - turn_gain * error))
        u2 = float(round(common + turn_gain * error))
        rows[k] = (k * robot.dt, u1, u2, x, y, theta)
        if k + 1 < n:
            pose = robot.step(u1, u2).to_numpy()
    return _with_collisions(pd.DataFrame(rows, columns=list(COLUMNS)), robot)


#: Generator of each dataset, called with its default (documented) arguments.
GENERATORS = {"step_response": step_response, "prbs_identification": prbs_identification,
              "validation_trajectory": validation_trajectory}
DESCRIPTIONS = {
    "step_response": "Both wheels step from 0 to 15 at sample 8 (t = 0.216 s); 2.5 s (Fig. 4).",
    "prbs_identification": "PRBS of amplitude 10 on u1 and u2, each bit held for 3 samples: "
                           "one maximum-length sequence, u2 = u1 delayed by 252 samples "
                           "(6.8 s); 97.2 s from the middle of the field (Fig. 5).",
    "validation_trajectory": "Steered through way-points across the field by a slow "
                             "proportional heading law; 27 s (Fig. 9).",
}


def _robot(params, seed, changes=None):
    return VirtualRobot(DEFAULT_PARAMS if params is None else params, seed=seed,
                        changes=changes)


def _with_collisions(data, robot):
    """Attach the robot's wall-collision count to ``data.attrs["collisions"]``."""
    data.attrs["collisions"] = robot.collisions
    return data


def _pose(initial):
    if initial is None:
        return None
    x, y, theta = initial
    return {"x": x, "y": y, "theta": theta}


def _check_name(name):
    if name not in GENERATORS:
        raise ValueError(f"unknown dataset {name!r}; the shipped datasets are {list(NAMES)} "
                         "(use read(path) for your own CSV).")
    return name


# -- writing and checking -----------------------------------------------------------------------
def to_csv_bytes(data: pd.DataFrame) -> bytes:
    """The CSV bytes of a dataset, with the fixed column formats of :data:`FORMATS`.

    Parameters
    ----------
    data : pandas.DataFrame
        Columns ``t, u1, u2, x, y, theta``; ``u1, u2, x, y`` must hold whole numbers.

    Returns
    -------
    bytes
    """
    data = validate_data(data, min_samples=1)
    values = data.to_numpy()
    whole = values[:, 1:5]
    if np.any(whole != np.rint(whole)):
        raise DataError("u1, u2, x and y must be whole numbers to be written with the shipped "
                        "format; round them first.")
    buffer = io.StringIO()
    np.savetxt(buffer, values, fmt=list(FORMATS), delimiter=",", header=",".join(COLUMNS),
               comments="", newline="\n")
    return buffer.getvalue().encode("ascii")


def generate(name: str,
             params: RobotParams | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Run the generator of a shipped dataset with its documented arguments.

    Parameters
    ----------
    name : str
        One of :data:`NAMES`.
    params : RobotParams, optional
        Robot parameters (the calibrated :data:`paperlib.robot.DEFAULT_PARAMS`).

    Returns
    -------
    (pandas.DataFrame, dict)
        The data and its sidecar metadata (with the sha256 of its CSV bytes).
    """
    _check_name(name)
    params = DEFAULT_PARAMS if params is None else params
    if not isinstance(params, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {type(params).__name__}.")
    function = GENERATORS[name]
    data = function(params)
    csv = to_csv_bytes(data)
    defaults = {key: parameter.default
                for key, parameter in inspect.signature(function).parameters.items()
                if key not in ("params", "changes")}   # the shipped records change nothing
    meta = {
        "name": name,
        "description": DESCRIPTIONS[name],
        "file": f"{name}.csv",
        "columns": {column: UNITS[column] for column in COLUMNS},
        "dt": params.control_period,
        "n_samples": len(data),
        "duration_s": round(len(data) * params.control_period, 6),
        "seed": defaults["seed"],
        "generator": f"paperlib.datasets.{function.__name__}",
        "generator_args": defaults,
        "collisions": int(data.attrs["collisions"]),
        "robot_params": params.to_dict(),
        "sha256": hashlib.sha256(csv).hexdigest(),
        "paperlib_version": __version__,
        "numpy_version": np.__version__,
    }
    # tuples become lists, as they will when read back from the JSON sidecar
    return data, json.loads(json.dumps(meta))


def write(name: str, folder: str | os.PathLike[str] | None = None,
          params: RobotParams | None = None) -> Path:
    """Generate one dataset and write ``<name>.csv`` and ``<name>.json`` into ``folder``.

    Parameters
    ----------
    name : str
        One of :data:`NAMES`.
    folder : path-like, optional
        Target folder (``data/`` of the repository).
    params : RobotParams, optional
        Robot parameters.

    Returns
    -------
    pathlib.Path
        The CSV written.
    """
    folder = Path(paths.DATA if folder is None else folder)
    folder.mkdir(parents=True, exist_ok=True)
    data, meta = generate(name, params)
    csv_path = folder / f"{name}.csv"
    csv_path.write_bytes(to_csv_bytes(data))
    (folder / f"{name}.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n",
                                         encoding="ascii")
    return csv_path


def metadata(name: str, folder: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The JSON sidecar of a shipped dataset as a dict.

    Parameters
    ----------
    name : str
        One of :data:`NAMES`.
    folder : path-like, optional
        Folder holding the datasets (``data/`` of the repository).

    Returns
    -------
    dict
        The sidecar: units, sampling time ``dt`` [s], seed, robot parameters, sha256, ...
    """
    _check_name(name)
    path = Path(paths.DATA if folder is None else folder) / f"{name}.json"
    if not path.exists():
        raise DatasetNotFoundError(f"{path} is missing; regenerate the data with "
                                   "`python -m paperlib.datasets`.")
    return json.loads(path.read_text(encoding="ascii"))


def check(folder: str | os.PathLike[str] | None = None, regenerate: bool = True) -> list[str]:
    """Compare the shipped files with their sidecars (and with a fresh generation).

    Parameters
    ----------
    folder : path-like, optional
        Folder holding the datasets (``data/``).
    regenerate : bool
        Also regenerate each dataset and compare its bytes with the file.

    Returns
    -------
    list of str
        One message per problem; empty when everything matches.
    """
    folder = Path(paths.DATA if folder is None else folder)
    problems = []
    for name in NAMES:
        csv_path = folder / f"{name}.csv"
        if not csv_path.exists():
            problems.append(f"{csv_path} is missing")
            continue
        digest = hashlib.sha256(csv_path.read_bytes()).hexdigest()
        meta = metadata(name, folder)
        if digest != meta["sha256"]:
            problems.append(f"{csv_path.name}: sha256 {digest} differs from the sidecar's "
                            f"{meta['sha256']}")
        if regenerate:
            fresh = generate(name, RobotParams.from_dict(meta["robot_params"]))[1]["sha256"]
            if fresh != digest:
                problems.append(f"{csv_path.name}: regenerating gives sha256 {fresh}, the file "
                                f"has {digest}")
    return problems


# -- reading ------------------------------------------------------------------------------
def read(path: str | os.PathLike[str], min_samples: int = 3) -> pd.DataFrame:
    """Read a CSV recording with the dataset schema and validate it.

    Parameters
    ----------
    path : path-like
        CSV with a header line and the columns ``t, u1, u2, x, y, theta``
        (any order): ``t`` [s] uniformly spaced, ``u1, u2`` [command units],
        ``x, y`` [px], ``theta`` [rad, unwrapped].
    min_samples : int
        Fewest rows accepted.

    Returns
    -------
    pandas.DataFrame
        Float columns in schema order.

    Raises
    ------
    DatasetNotFoundError
        No file at ``path`` (a ValueError and a FileNotFoundError).
    paperlib.datasets.schema.DataError
        Not a CSV, wrong columns, NaN/inf values, too few rows, non-uniform ``t``.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetNotFoundError(f"no CSV file at {path}; check the path (the shipped "
                                   f"datasets are read with load(name), name in {list(NAMES)}).")
    try:
        data = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise DataError(f"{path.name} is not a readable CSV ({exc}); write a comma-separated "
                        f"file with the header {','.join(COLUMNS)}.") from None
    return validate_data(data, min_samples=min_samples, name=path.name)


def load(name: str, folder: str | os.PathLike[str] | None = None) -> pd.DataFrame:
    """Read a shipped dataset after checking its sha256 against the sidecar.

    Parameters
    ----------
    name : str
        ``"step_response"``, ``"prbs_identification"`` or ``"validation_trajectory"``.
    folder : path-like, optional
        Folder holding the datasets (``data/`` of the repository).

    Returns
    -------
    pandas.DataFrame
        Columns ``t, u1, u2, x, y, theta``; the sidecar is in ``.attrs["metadata"]``.
    """
    _check_name(name)
    folder = Path(paths.DATA if folder is None else folder)
    meta = metadata(name, folder)
    csv_path = folder / meta["file"]
    if not csv_path.is_file():
        raise DatasetNotFoundError(f"{csv_path} is missing; regenerate the data with "
                                   "`python -m paperlib.datasets`.")
    digest = hashlib.sha256(csv_path.read_bytes()).hexdigest()
    if digest != meta["sha256"]:
        raise DataError(f"{csv_path.name} does not match its sidecar (sha256 {digest}, expected "
                        f"{meta['sha256']}); restore it or run `python -m paperlib.datasets`, "
                        "and use read(path) for modified copies.")
    data = read(csv_path)
    data.attrs["metadata"] = meta
    return data


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: regenerate ``data/`` (default) or ``--check`` it.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (``--check``, ``--out FOLDER``); ``sys.argv[1:]`` when omitted.

    Returns
    -------
    int
        Exit status: 0 on success, 1 if ``--check`` found problems.
    """
    parser = argparse.ArgumentParser(prog="python -m paperlib.datasets",
                                     description="Regenerate or check the shipped datasets.")
    parser.add_argument("--check", action="store_true",
                        help="verify the files against their sidecars and a fresh generation")
    parser.add_argument("--out", default=None, help="folder to write to (default: data/)")
    args = parser.parse_args(argv)
    if args.check:
        problems = check(args.out)
        for problem in problems:
            print(problem)
        print("datasets OK" if not problems else f"{len(problems)} problem(s)")
        return 1 if problems else 0
    for name in NAMES:
        path = write(name, args.out)
        print(f"wrote {path} ({metadata(name, path.parent)['n_samples']} samples)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
