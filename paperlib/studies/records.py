"""The records every study on the simulated robot or on the linear model starts from.

One place for how a study's experiment is run:

* :func:`study_params` - the robot a study runs (default
  :data:`paperlib.robot.DEFAULT_PARAMS`), checked once.
* :func:`noise_free_record` - the PRBS experiment of the shipped data
  (:func:`paperlib.datasets.prbs_identification`) seen by a *perfect camera*
  (:func:`perfect_camera`), with or without walls; :func:`camera_view` sees
  the same motion through the robot's camera, one noise seed at a time.
* :func:`step_record` - the step of Fig. 4
  (:func:`paperlib.datasets.step_response`), at any camera noise.
* :func:`simulate_coloured` - a record of the linear model eq. (4) with coloured
  equation noise (the what-if Monte Carlo).

**The wall-free trick** (:func:`wall_free`, used by every wall-free record): the
field is enlarged :data:`WALL_FREE_SCALE` times and the positions are shifted back
by :func:`field_offset`, so the robot, started at the same pose of the usual field,
never reaches a wall.

**Starting pose** (:func:`start_pose`): a PRBS record starts at rest at the centre
of its field, heading 0 (for a wall-free record, the centre of the enlarged field:
shifted back, the centre of the usual one). A step record starts where the
shipped step does (the ``initial`` of :func:`paperlib.datasets.step_response`).
"""

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .. import lazy
from ..datasets.records import (
    PRBS_AMPLITUDE,
    PRBS_HOLD,
    PRBS_SAMPLES,
    prbs_identification,
    step_response,
)
from ..model import RobotModel
from ..robot import DEFAULT_PARAMS, RobotParams

__all__ = ["FINE_SCALE", "WALL_FREE_SCALE", "camera_view", "field_offset", "noise_free_record",
           "perfect_camera", "simulate_coloured", "start_pose", "step_record", "study_params",
           "wall_free"]

#: Field enlargement that keeps a robot inside the walls for the studies' records.
WALL_FREE_SCALE = 21
#: Resolution of the perfect camera: positions to 1/FINE_SCALE px.
FINE_SCALE = 100.0


def study_params(params: RobotParams | None = None) -> RobotParams:
    """The robot of a study: ``params``, or :data:`paperlib.robot.DEFAULT_PARAMS` when None.

    Parameters
    ----------
    params : RobotParams, optional
        The robot; None for the calibrated default.

    Returns
    -------
    RobotParams
        ``params`` itself (not a copy), or ``DEFAULT_PARAMS``.

    Raises
    ------
    ValueError
        When ``params`` is not a :class:`paperlib.robot.RobotParams`.
    """
    params = DEFAULT_PARAMS if params is None else params
    if not isinstance(params, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {type(params).__name__}; use "
                         "paperlib.robot.DEFAULT_PARAMS.with_changes(...).")
    return params


def start_pose(params: RobotParams) -> tuple[float, float, float]:
    """Starting pose of a PRBS record: the centre of the field, heading 0.

    Parameters
    ----------
    params : RobotParams
        The robot; its ``field_width_px`` and ``field_height_px`` [px] are used.

    Returns
    -------
    tuple of float
        ``x, y`` [px of ``params``' camera] and ``theta`` [rad].
    """
    return (params.field_width_px / 2, params.field_height_px / 2, 0.0)


def wall_free(params: RobotParams, walls: bool = False,
              scale: float = WALL_FREE_SCALE) -> RobotParams:
    """The robot in a field ``scale`` times larger (``walls=False``), else ``params`` itself.

    Started from :func:`start_pose` of the enlarged field and shifted back by
    :func:`field_offset`, a record agrees with the usual one until its first
    collision and never collides.

    Parameters
    ----------
    params : RobotParams
        The robot.
    walls : bool
        True: keep the usual field (return ``params``).
    scale : float
        Enlargement of the field's width and height [px] (dimensionless factor).

    Returns
    -------
    RobotParams
        ``params`` with ``field_width_px`` and ``field_height_px`` times ``scale``,
        or ``params`` itself when ``walls``.
    """
    if walls:
        return params
    return params.with_changes(field_width_px=params.field_width_px * scale,
                               field_height_px=params.field_height_px * scale)


def field_offset(params: RobotParams, walls: bool = False,
                 scale: float = WALL_FREE_SCALE) -> tuple[float, float]:
    """Shift [px of ``params``' camera] from the field of :func:`wall_free` back to the usual one.

    Parameters
    ----------
    params : RobotParams
        The usual robot (not the enlarged one).
    walls : bool
        True: no enlargement, so no shift.
    scale : float
        Enlargement of :func:`wall_free` (dimensionless factor).

    Returns
    -------
    tuple of float
        ``dx, dy`` to subtract from ``x`` and ``y`` (0 with walls).
    """
    grow = 1.0 if walls else scale
    return (params.field_width_px * (grow - 1) / 2, params.field_height_px * (grow - 1) / 2)


def perfect_camera(params: RobotParams, fine: float = FINE_SCALE) -> RobotParams:
    """The robot seen by a perfect camera: no noise, positions to ``1 / fine`` px.

    The scale and the field are enlarged ``fine`` times (divide the positions by
    ``fine`` to read them in the usual pixels).

    Parameters
    ----------
    params : RobotParams
        The robot.
    fine : float
        Resolution factor (dimensionless): ``px_per_m_x``, ``px_per_m_y`` and the field
        [px] are multiplied by it.

    Returns
    -------
    RobotParams
        A copy with ``position_noise_px = 0`` and ``heading_noise_rad = 0`` and the
        scales and field enlarged ``fine`` times.
    """
    return params.with_changes(position_noise_px=0.0, heading_noise_rad=0.0,
                               px_per_m_x=params.px_per_m_x * fine,
                               px_per_m_y=params.px_per_m_y * fine,
                               field_width_px=params.field_width_px * fine,
                               field_height_px=params.field_height_px * fine)


def noise_free_record(params: RobotParams | None = None, seed: int = 1, n: int = PRBS_SAMPLES,
                      amplitude: float = PRBS_AMPLITUDE, hold: int = PRBS_HOLD,
                      walls: bool = True) -> pd.DataFrame:
    """The PRBS experiment of the shipped data seen by a perfect camera.

    Same inputs and starting pose (:func:`start_pose`) as
    :func:`paperlib.datasets.prbs_identification` (``seed`` picks the PRBS), on the
    same robot, but the camera has no noise and resolves positions to
    ``1/FINE_SCALE`` px (:func:`perfect_camera`).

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
        False: the wall-free field of :func:`wall_free`; positions are shifted back
        to the usual field.

    Returns
    -------
    pandas.DataFrame
        The data schema, positions in px of the usual camera (to 0.01 px);
        ``attrs["collisions"]``.
    """
    p = study_params(params)
    big = wall_free(perfect_camera(p), walls)
    data = prbs_identification(big, seed=seed, n=n, amplitude=amplitude, hold=hold,
                               initial=start_pose(big))
    collisions = data.attrs["collisions"]
    dx, dy = field_offset(p, walls)
    data["x"] = data["x"] / FINE_SCALE - dx
    data["y"] = data["y"] / FINE_SCALE - dy
    data.attrs["collisions"] = collisions
    return data


def camera_view(record: pd.DataFrame, seed: int,
                params: RobotParams | None = None) -> pd.DataFrame:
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
        Gives the noise levels [px, rad].

    Returns
    -------
    pandas.DataFrame
    """
    p = study_params(params)
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((len(record), 3))
    out = record.copy()
    out["x"] = np.round(record["x"].to_numpy() + p.position_noise_px * noise[:, 0])
    out["y"] = np.round(record["y"].to_numpy() + p.position_noise_px * noise[:, 1])
    out["theta"] = record["theta"].to_numpy() + p.heading_noise_rad * noise[:, 2]
    return out


def step_record(params: RobotParams | None = None, seed: int = 3,
                position_noise_px: float | None = None, **step_args) -> pd.DataFrame:
    """The step of both wheels of Fig. 4 on the robot, at any camera position noise.

    Parameters
    ----------
    params : RobotParams, optional
        The robot.
    seed : int
        Camera noise seed (the shipped record: 3).
    position_noise_px : float, optional
        Camera position noise (standard deviation before rounding) [px]; the
        robot's when None. The heading noise is kept.
    **step_args
        Passed to :func:`paperlib.datasets.step_response` (``amplitude``,
        ``start``, ``n``, ``initial``: the shipped record's pose by default).

    Returns
    -------
    pandas.DataFrame
        The data schema; ``attrs["collisions"]``.
    """
    p = study_params(params)
    if position_noise_px is not None:
        if not (np.isfinite(position_noise_px) and position_noise_px >= 0):
            raise ValueError(f"noise levels must be >= 0 px, got {position_noise_px!r}.")
        p = p.with_changes(position_noise_px=float(position_noise_px))
    return step_response(p, seed=seed, **step_args)


def simulate_coloured(model: RobotModel, u1: Sequence[float], u2: Sequence[float],
                      noise_level: float, noise_ma: tuple[float, float] = (0.8, 0.3),
                      seed: int = 0) -> pd.DataFrame:
    """Data from eq. (4) with coloured (moving-average) equation noise on every line.

    Each line ``c`` gets ``v_k = s_c (e_k + c1 e_{k-1} + c2 e_{k-2})`` added to
    its right-hand side, ``e`` white unit normal (``numpy.random.default_rng(seed)``),
    ``s_c = noise_level * std(b1 u1 + b2 u2)`` of that line (so the level is
    the ratio of noise to input forcing, the same for x [px], y [px] and
    theta [rad]). This is the noise model that extended least squares
    estimates and that biases least squares.

    Parameters
    ----------
    model : RobotModel
    u1, u2 : array_like
        Commands [command units].
    noise_level : float
        Noise-to-forcing ratio (>= 0) [-].
    noise_ma : tuple of float
        ``(c1, c2)`` of the moving-average colouring [-].
    seed : int

    Returns
    -------
    pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    """
    u1 = np.asarray(u1, dtype=float)
    u2 = np.asarray(u2, dtype=float)
    if not (np.isfinite(noise_level) and noise_level >= 0):
        raise ValueError(f"noise_level must be >= 0, got {noise_level!r}.")
    n, d = len(u1), model.delay
    rng = np.random.default_rng(seed)
    u1d = np.r_[np.zeros(d), u1][:n]
    u2d = np.r_[np.zeros(d), u2][:n]
    signal = lazy.scipy_signal()

    ma = np.r_[1.0, np.asarray(noise_ma, dtype=float)]
    noise = {}
    for c in ("theta", "x", "y"):            # the draw order of the shipped studies
        a1, a2, b1, b2 = model.coefficients[c]
        scale = noise_level * np.std(b1 * u1d + b2 * u2d)
        noise[c] = scale * signal.lfilter(ma, [1.0], rng.standard_normal(n))
    return model.simulate(u1, u2, equation_noise=pd.DataFrame(noise))
