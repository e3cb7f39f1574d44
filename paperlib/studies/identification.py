"""Section 3 of the paper on the simulated robot: identification studies.

Each function runs a small, seeded study on :class:`paperlib.robot.VirtualRobot`
and returns a tidy table; notebooks 02 and 06 print and plot them (the sampling-time
rule is in :mod:`paperlib.studies.sampling_time`, the camera-noise studies in
:mod:`~paperlib.studies.monte_carlo` and :mod:`~paperlib.studies.robot_effects`,
the records they all start from in :mod:`~paperlib.studies.records`).

* :func:`delay_vs_noise` - the dead time read off simulated step responses
  at several camera noise levels (Fig. 4).
* :func:`open_closed_loop_study` - consideration 1 of section 3.1: the bias
  of estimates from closed-loop data.

Considerations 2 and 3 (PRBS amplitude, walls) are
:func:`paperlib.studies.robot_effects.amplitude_study` and
:func:`~paperlib.studies.robot_effects.walls_study`.

The robot simulates one run at a time (a hybrid, event-driven simulation), so
every study loops over independent runs; each fit is vectorised.
"""

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from .. import lazy, paper
from ..datasets.schema import COLUMNS, check_positive, check_seeds
from ..identify import estimate_delay
from ..model import OUTPUTS, RobotModel
from ..robot import RobotParams, VirtualRobot
from ..signals import prbs
from .monte_carlo import ESTIMATORS, check_methods
from .records import step_record, study_params

__all__ = ["add_position_noise", "calibration_check", "compare_coefficients",
           "delay_noise_summary", "delay_vs_noise", "disturbance_torque", "heading_loop",
           "open_closed_loop_study", "speed_gain", "turn_gain"]


# ------------------------------------------------------------------------ measurement noise
def add_position_noise(data: pd.DataFrame, noise_std: float, seed: int = 0) -> pd.DataFrame:
    """A copy of a record with Gaussian noise added to the measured positions.

    Parameters
    ----------
    data : pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    noise_std : float
        Standard deviation of the extra noise on ``x`` and ``y`` [px]; 0 returns
        an unchanged copy. ``theta`` is left alone.
    seed : int
        Seed of the noise (``numpy.random.default_rng``).

    Returns
    -------
    pandas.DataFrame
    """
    if not (np.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std must be a finite standard deviation >= 0 px, got "
                         f"{noise_std!r}; use 0 for the record as it is.")
    out = data.copy()
    if noise_std > 0:
        rng = np.random.default_rng(seed)
        noise = noise_std * rng.standard_normal((len(out), 2))
        out["x"] = out["x"].to_numpy(dtype=float) + noise[:, 0]
        out["y"] = out["y"].to_numpy(dtype=float) + noise[:, 1]
    return out


# ------------------------------------------------------------------------------ dead time
def delay_vs_noise(noise_levels: Iterable[float] = (0.35, 1.0, 2.0, 4.0),
                   seeds: Iterable[int] = range(10), params: RobotParams | None = None,
                   dt: float = paper.DT, **step_args) -> pd.DataFrame:
    """Dead time estimated from simulated step responses at several camera noise levels.

    For each camera position noise and seed, the step of Fig. 4
    (:func:`~paperlib.studies.records.step_record`) is run on the robot with
    ``position_noise_px`` set to that level (the heading noise is kept), and
    :func:`paperlib.identify.estimate_delay` reads the dead time off ``x, y, theta``.

    Parameters
    ----------
    noise_levels : sequence of float
        Camera position noise (standard deviation before rounding) [px].
    seeds : iterable of int
        Camera noise seeds.
    params : RobotParams, optional
        Robot parameters (default :data:`paperlib.robot.DEFAULT_PARAMS`).
    dt : float
        Sampling time used to turn the dead time into samples [s].
    **step_args
        Passed to :func:`paperlib.datasets.step_response` (``amplitude``,
        ``start``, ``n``, ``initial``).

    Returns
    -------
    pandas.DataFrame
        One row per run: ``noise_px``, ``seed``, ``dead_time_s`` and
        ``delay`` (``round(dead_time / dt)``, samples).
    """
    params = study_params(params)
    seeds = check_seeds(seeds)
    dt = check_positive(dt, "dt", "seconds")
    rows = []
    for level in noise_levels:
        for seed in seeds:
            data = step_record(params, seed, level, **step_args)
            dead = estimate_delay(data["t"], data[["u1", "u2"]], data[list(OUTPUTS)])
            rows.append((float(level), seed, dead, int(round(dead / dt))))
    return pd.DataFrame(rows, columns=["noise_px", "seed", "dead_time_s", "delay"])


def delay_noise_summary(table: pd.DataFrame, delay: int = paper.DELAY) -> pd.DataFrame:
    """Summary per noise level of :func:`delay_vs_noise`.

    Parameters
    ----------
    table : pandas.DataFrame
        Output of :func:`delay_vs_noise`.
    delay : int
        Reference delay [samples] for the "within one sample" count.

    Returns
    -------
    pandas.DataFrame
        Index ``noise_px``; columns ``mean_ms``, ``std_ms`` (dead time),
        ``min_d``, ``max_d`` [samples], ``share_d_exact`` and
        ``share_within_1`` (fraction of runs with ``d == delay`` and
        ``|d - delay| <= 1``).
    """
    g = table.assign(ms=1000 * table["dead_time_s"],
                     exact=table["delay"] == delay,
                     near=(table["delay"] - delay).abs() <= 1).groupby("noise_px")
    return pd.DataFrame({"mean_ms": g["ms"].mean(), "std_ms": g["ms"].std(ddof=0),
                         "min_d": g["delay"].min(), "max_d": g["delay"].max(),
                         "share_d_exact": g["exact"].mean(), "share_within_1": g["near"].mean()})


# ---------------------------------------------------------------------- closed vs open loop
def disturbance_torque(n: int, std: float, pole: float, seed: int) -> np.ndarray:
    """A slowly varying disturbance torque: first-order filtered Gaussian noise.

    Parameters
    ----------
    n : int
        Samples.
    std : float
        Stationary standard deviation [N m].
    pole : float
        Pole of the filter per sample, ``0 <= pole < 1`` (memory of about
        ``1 / (1 - pole)`` samples).
    seed : int

    Returns
    -------
    numpy.ndarray
        Torque per control sample [N m].
    """
    if not (0 <= pole < 1):
        raise ValueError(f"pole must lie in [0, 1) for a stationary disturbance, got {pole!r}.")
    if not (np.isfinite(std) and std >= 0):
        raise ValueError(f"std must be a torque >= 0 N m, got {std!r}.")
    signal = lazy.scipy_signal()

    white = np.random.default_rng(seed).standard_normal(int(n))
    return std * np.sqrt(1 - pole ** 2) * signal.lfilter([1.0], [1.0, -pole], white)


def heading_loop(params: RobotParams | None, seed: int, dither1: Sequence[float],
                 dither2: Sequence[float], gain: float = 0.0, turn_rate: float = 0.0,
                 torque: Sequence[float] | None = None) -> pd.DataFrame:
    """Run the robot with a proportional heading loop around a turning set-point.

    At sample ``k`` the host measures ``theta_k``, forms the error
    ``e_k = theta_0 + turn_rate k dt - theta_k`` and sends
    ``u1 = dither1_k - gain e_k``, ``u2 = dither2_k + gain e_k`` (``b1T < 0``,
    ``b2T > 0``: this turns towards the set-point). ``gain = 0`` is an
    open-loop experiment with the inputs ``dither1, dither2``.

    Parameters
    ----------
    params : RobotParams
    seed : int
        Camera noise seed.
    dither1, dither2 : array_like
        Open-loop part of the commands [command units].
    gain : float
        Feedback gain [command units per rad]. With eq. (5) the loop gain is
        ``gain * (0.0063 + 0.0065)``; keep it below the critical 0.07-0.08,
        i.e. ``gain < 6``.
    turn_rate : float
        Rate of the heading set-point [rad/s] (it visits every heading, so
        the x and y lines stay excited).
    torque : array_like, optional
        Disturbance torque per sample [N m] (see :func:`disturbance_torque`).

    Returns
    -------
    pandas.DataFrame
        The data schema; ``attrs["collisions"]`` counts wall collisions.
    """
    params = study_params(params)
    dither1 = np.asarray(dither1, dtype=float)
    dither2 = np.asarray(dither2, dtype=float)
    n = len(dither1)
    if dither2.shape != dither1.shape or dither1.ndim != 1 or n < 2:
        raise ValueError("dither1 and dither2 must be 1-D and of the same length >= 2.")
    torque = np.zeros(n) if torque is None else np.asarray(torque, dtype=float)
    if torque.shape != (n,):
        raise ValueError(f"torque must have one value per sample ({n}), got {torque.shape}.")
    robot = VirtualRobot(params, seed=seed)
    pose = robot.reset().to_numpy()
    theta0 = pose[2]
    lo, hi = float(params.command_min), float(params.command_max)
    rows = np.empty((n, len(COLUMNS)))
    # a loop over time: each command depends on the measurement it follows
    for k in range(n):
        error = theta0 + turn_rate * k * robot.dt - pose[2]
        # the robot quantises too; rounding here records what it is sent (half to even)
        u1 = min(max(float(round(dither1[k] - gain * error)), lo), hi)
        u2 = min(max(float(round(dither2[k] + gain * error)), lo), hi)
        rows[k] = (k * robot.dt, u1, u2, *pose)
        if k + 1 < n:
            pose = robot.step(u1, u2, torque[k]).to_numpy()
    data = pd.DataFrame(rows, columns=list(COLUMNS))
    data.attrs["collisions"] = robot.collisions
    return data


def turn_gain(coefficients: pd.DataFrame | pd.Series) -> float:
    """Steady turn rate of the theta line per unit of opposite wheel command.

    ``(b2 - b1) / (1 + a2)`` [rad per sample per command unit] for
    ``u2 = -u1 = 1``: the velocity gain of the integrator-plus-lag form of
    eq. (4) (velocity pole ``-a2``). Eq. (5) gives 0.0294.

    Parameters
    ----------
    coefficients : pandas.DataFrame or pandas.Series
        A coefficient table (its ``theta`` column is used) or the theta line
        itself, indexed ``a1, a2, b1, b2``.

    Returns
    -------
    float
        The turn gain [rad per sample per command unit].
    """
    c = coefficients["theta"] if isinstance(coefficients, pd.DataFrame) else coefficients
    return float((c["b2"] - c["b1"]) / (1 + c["a2"]))


def speed_gain(coefficients: pd.DataFrame | pd.Series) -> float:
    """Steady speed of the x line per unit of common command, ``(b1 + b2) / (1 + a2)``.

    [px per sample per command unit] along the heading; eq. (5) gives 0.2657.

    Parameters
    ----------
    coefficients : pandas.DataFrame or pandas.Series
        A coefficient table (its ``x`` column is used) or the x line itself,
        indexed ``a1, a2, b1, b2``.

    Returns
    -------
    float
        The speed gain [px per sample per command unit].
    """
    c = coefficients["x"] if isinstance(coefficients, pd.DataFrame) else coefficients
    return float((c["b1"] + c["b2"]) / (1 + c["a2"]))


def open_closed_loop_study(seeds: Iterable[int] = range(3), n: int = 1000, gain: float = 4.0,
                           dither: float = 5.0, hold: int = 3, turn_rate: float = 0.3,
                           torque_std: float = 0.002, torque_pole: float = 0.95,
                           params: RobotParams | None = None,
                           methods: Iterable[str] = ("ls", "els")) -> pd.DataFrame:
    """Consideration 1 of section 3.1: estimates from closed-loop against open-loop data.

    For each seed, three records share the same inputs:

    ``closed``
        the heading loop of :func:`heading_loop` (gain ``gain``, PRBS dither of
        level ``dither`` on each wheel), with a slowly varying disturbance
        torque (:func:`disturbance_torque`, seed ``seed``) and the camera noise;
    ``open``
        the inputs the loop *sent*, replayed open loop with an independent
        disturbance and camera noise (seed ``seed + 500``): same input
        spectrum, but the input no longer reacts to the noise;
    ``reference``
        the same inputs, replayed with no disturbance and no camera noise.

    Each record is fitted by LS and ELS (d = 8). The bias of a record is its
    estimate minus the reference estimate of the same estimator.

    Parameters
    ----------
    seeds : iterable of int
    n : int
        Samples per record.
    gain : float
        Heading feedback gain [command units per rad].
    dither : float
        PRBS level of the dither on each wheel [command units].
    hold : int
        PRBS bit length [samples].
    turn_rate : float
        Heading set-point rate [rad/s].
    torque_std : float
        Standard deviation of the disturbance torque [N m]; 0 leaves only the
        (white) camera noise.
    torque_pole : float
        Its pole per sample (0.95: a memory of about 20 samples, longer than d).
    params : RobotParams, optional
    methods : iterable of str
        Estimators (names from :data:`paperlib.studies.monte_carlo.ESTIMATORS`).

    Returns
    -------
    pandas.DataFrame
        One row per seed, record (``closed``, ``open``) and method (of
        ``methods``): the theta line's ``a1, a2, b1, b2``, ``turn_gain`` (see
        :func:`turn_gain`), ``reference_turn_gain``, ``gain_error`` (relative,
        estimate / reference - 1) and ``a1_error`` (estimate - reference).
    """
    params = study_params(params)
    seeds, methods = check_seeds(seeds), check_methods(methods)
    clean = params.with_changes(position_noise_px=0.0, heading_noise_rad=0.0)
    rows = []
    for seed in seeds:
        d1 = prbs(n, dither, hold=hold, seed=seed)
        d2 = prbs(n, dither, hold=hold, seed=seed + 100)
        closed = heading_loop(params, seed, d1, d2, gain, turn_rate,
                              disturbance_torque(n, torque_std, torque_pole, seed))
        u1, u2 = closed["u1"].to_numpy(), closed["u2"].to_numpy()
        opened = heading_loop(params, seed + 500, u1, u2, 0.0, 0.0,
                              disturbance_torque(n, torque_std, torque_pole, seed + 500))
        reference = VirtualRobot(clean, seed=seed).run(u1, u2)
        for method in methods:
            fit = ESTIMATORS[method]
            ref = fit(reference).coefficients
            for kind, data in (("closed", closed), ("open", opened)):
                est = fit(data).coefficients
                rows.append(dict(seed=seed, record=kind, method=method,
                                 **{name: est.loc[name, "theta"] for name in est.index},
                                 turn_gain=turn_gain(est), reference_turn_gain=turn_gain(ref),
                                 a1_error=est.loc["a1", "theta"] - ref.loc["a1", "theta"]))
    table = pd.DataFrame(rows)
    table["gain_error"] = table["turn_gain"] / table["reference_turn_gain"] - 1
    return table


# ------------------------------------------------------------------------- reporting
def compare_coefficients(models: Mapping[str, RobotModel],
                         reference: pd.DataFrame | None = None) -> pd.DataFrame:
    """Coefficients of several fits beside eq. (5), with their standard errors.

    Parameters
    ----------
    models : dict
        Label -> :class:`paperlib.model.RobotModel` (e.g. ``{"ls": ..., "els": ...}``).
    reference : pandas.DataFrame, optional
        The reference coefficients (default :data:`paperlib.paper.COEFFICIENTS`).

    Returns
    -------
    pandas.DataFrame
        Index ``(line, coefficient)``; column ``paper``, then for each label
        the estimate and ``<label>_se`` (NaN when the model has no stderr).
    """
    reference = paper.COEFFICIENTS if reference is None else reference
    if not models:
        raise ValueError("models is empty; pass e.g. {'els': fit_els(data)}.")
    out = {"paper": reference.T.stack()}
    for label, model in models.items():
        if not isinstance(model, RobotModel):
            raise ValueError(f"models[{label!r}] must be a RobotModel, got "
                             f"{type(model).__name__}.")
        c = model.coefficients.loc[reference.index, reference.columns]
        out[label] = c.T.stack()
        se = model.stderr if model.stderr is not None else c * np.nan
        out[f"{label}_se"] = se.loc[reference.index, reference.columns].T.stack()
    table = pd.DataFrame(out)
    table.index.names = ["line", "coefficient"]
    return table


def calibration_check(model: RobotModel, reference: pd.DataFrame | None = None,
                      a_tol: float = 0.05, b_rel: float = 0.25) -> pd.DataFrame:
    """Is a fit close to eq. (5)? ``a1, a2`` within ``a_tol``, ``b1, b2`` within ``b_rel``.

    Parameters
    ----------
    model : RobotModel
    reference : pandas.DataFrame, optional
        Default :data:`paperlib.paper.COEFFICIENTS`.
    a_tol : float
        Largest absolute difference of ``a1`` and ``a2`` [-].
    b_rel : float
        Largest relative difference of ``b1`` and ``b2`` [-] (0.25 = 25 %).

    Returns
    -------
    pandas.DataFrame
        Index ``(line, coefficient)``; columns ``paper``, ``ours``,
        ``difference`` (ours - paper), ``relative`` (difference / |paper|),
        ``tolerance`` (as used: absolute for a, relative for b) and ``ok``.
    """
    reference = paper.COEFFICIENTS if reference is None else reference
    table = compare_coefficients({"ours": model}, reference)[["paper", "ours"]]
    table["difference"] = table["ours"] - table["paper"]
    table["relative"] = table["difference"] / table["paper"].abs()
    is_a = table.index.get_level_values("coefficient").str.startswith("a")
    table["tolerance"] = np.where(is_a, a_tol, b_rel)
    measure = np.where(is_a, table["difference"].abs(), table["relative"].abs())
    table["ok"] = measure <= table["tolerance"]
    return table
