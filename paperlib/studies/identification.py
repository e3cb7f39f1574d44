"""Section 3 of the paper on the simulated robot: identification studies.

Each function runs a small, seeded study on :class:`paperlib.robot.VirtualRobot`
and returns a tidy table; notebooks 02 and 05 print and plot them (the sampling-time
rule is in :mod:`paperlib.studies.sampling_time`, the camera-noise studies in
:mod:`~paperlib.studies.camera_noise` and :mod:`~paperlib.studies.robot_effects`).

* :func:`delay_vs_noise` - the dead time read off simulated step responses
  at several camera noise levels (Fig. 4).
* :func:`open_closed_loop_study` - consideration 1 of section 3.1: the bias
  of estimates from closed-loop data.
* :func:`excitation_study` - considerations 2 and 3: the amplitude of the PRBS
  against the unmodelled nonlinearity and against the collisions with the walls.

The robot simulates one run at a time (a hybrid, event-driven simulation), so
every study loops over independent runs; each fit is vectorised.
"""

import numpy as np
import pandas as pd

from .. import paper
from ..datasets.records import prbs_identification, step_response
from ..datasets.schema import COLUMNS, check_positive, check_seeds
from ..identify import estimate_delay, fit_els, fit_ls
from ..model import OUTPUTS, RobotModel
from ..robot import DEFAULT_PARAMS, RobotParams, VirtualRobot
from ..signals import prbs

__all__ = ["ESTIMATORS", "WALL_FREE_SCALE", "calibration_check", "add_position_noise",
           "compare_coefficients", "delay_noise_summary", "delay_vs_noise", "disturbance_torque",
           "excitation_study", "excitation_summary", "heading_loop", "open_closed_loop_study",
           "prbs_run", "speed_gain", "turn_gain"]

#: Estimators compared by the studies.
ESTIMATORS = {"ls": fit_ls, "els": fit_els}
#: Field enlargement that keeps a robot inside the walls for the studies' records.
WALL_FREE_SCALE = 21


def _params(params):
    params = DEFAULT_PARAMS if params is None else params
    if not isinstance(params, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {type(params).__name__}; use "
                         "paperlib.robot.DEFAULT_PARAMS.with_changes(...).")
    return params




# ------------------------------------------------------------------------ measurement noise
def add_position_noise(data, noise_std, seed=0):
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
def delay_vs_noise(noise_levels=(0.35, 1.0, 2.0, 4.0), seeds=range(10), params=None,
                   dt=paper.DT, **step_args):
    """Dead time estimated from simulated step responses at several camera noise levels.

    For each camera position noise and seed, :func:`paperlib.datasets.step_response`
    is run on the robot with ``position_noise_px`` set to that level (the
    heading noise is kept), and :func:`paperlib.identify.estimate_delay` reads
    the dead time off ``x, y, theta``.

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
    params = _params(params)
    seeds = check_seeds(seeds)
    dt = check_positive(dt, "dt", "seconds")
    rows = []
    for level in noise_levels:
        if not (np.isfinite(level) and level >= 0):
            raise ValueError(f"noise levels must be >= 0 px, got {level!r}.")
        noisy = params.with_changes(position_noise_px=float(level))
        for seed in seeds:
            data = step_response(noisy, seed=seed, **step_args)
            dead = estimate_delay(data["t"], data[["u1", "u2"]], data[list(OUTPUTS)])
            rows.append((float(level), seed, dead, int(round(dead / dt))))
    return pd.DataFrame(rows, columns=["noise_px", "seed", "dead_time_s", "delay"])


def delay_noise_summary(table, delay=paper.DELAY):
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
def disturbance_torque(n, std, pole, seed):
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
    from scipy import signal  # on first use: importing scipy.signal costs seconds

    white = np.random.default_rng(seed).standard_normal(int(n))
    return std * np.sqrt(1 - pole ** 2) * signal.lfilter([1.0], [1.0, -pole], white)


def heading_loop(params, seed, dither1, dither2, gain=0.0, turn_rate=0.0, torque=None):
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
    params = _params(params)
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


def turn_gain(coefficients):
    """Steady turn rate of the theta line per unit of opposite wheel command.

    ``(b2 - b1) / (1 + a2)`` [rad per sample per command unit] for
    ``u2 = -u1 = 1``: the velocity gain of the integrator-plus-lag form of
    eq. (4) (velocity pole ``-a2``). Eq. (5) gives 0.0294.
    """
    c = coefficients["theta"] if isinstance(coefficients, pd.DataFrame) else coefficients
    return float((c["b2"] - c["b1"]) / (1 + c["a2"]))


def speed_gain(coefficients):
    """Steady speed of the x line per unit of common command, ``(b1 + b2) / (1 + a2)``.

    [px per sample per command unit] along the heading; eq. (5) gives 0.2657.
    """
    c = coefficients["x"] if isinstance(coefficients, pd.DataFrame) else coefficients
    return float((c["b1"] + c["b2"]) / (1 + c["a2"]))


def open_closed_loop_study(seeds=range(3), n=1000, gain=4.0, dither=5.0, hold=3,
                           turn_rate=0.3, torque_std=0.002, torque_pole=0.95, params=None):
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

    Returns
    -------
    pandas.DataFrame
        One row per seed, record (``closed``, ``open``) and method (``ls``,
        ``els``): the theta line's ``a1, a2, b1, b2``, ``turn_gain`` (see
        :func:`turn_gain`), ``reference_turn_gain``, ``gain_error`` (relative,
        estimate / reference - 1) and ``a1_error`` (estimate - reference).
    """
    params = _params(params)
    seeds = check_seeds(seeds)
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
        for method, fit in ESTIMATORS.items():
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


# ------------------------------------------------------------------- amplitude, collisions
def prbs_run(amplitude=10.0, seed=1, n=3600, hold=3, walls=True, params=None):
    """The PRBS experiment of :func:`paperlib.datasets.prbs_identification`, with or without walls.

    ``walls=True`` is the generator itself, started from the field centre
    (the shipped data for ``seed=1, n=3600, amplitude=10``). ``walls=False``
    runs the same inputs and camera noise in a field
    :data:`WALL_FREE_SCALE` times larger, started from its centre, and shifts
    the positions back: until the first collision the two records agree, and
    the wall-free one never collides.

    Parameters
    ----------
    amplitude : float
        PRBS level [command units].
    seed : int
        PRBS and camera noise seed (as the generator).
    n : int
        Samples.
    hold : int
        PRBS bit length [samples].
    walls : bool
    params : RobotParams, optional

    Returns
    -------
    pandas.DataFrame
        The data schema; ``attrs["collisions"]``.
    """
    params = _params(params)
    cx, cy = params.field_width_px / 2, params.field_height_px / 2
    if walls:
        return prbs_identification(params, seed=seed, n=n, amplitude=amplitude, hold=hold,
                                   initial=(cx, cy, 0.0))
    s = WALL_FREE_SCALE
    big = params.with_changes(field_width_px=params.field_width_px * s,
                              field_height_px=params.field_height_px * s)
    data = prbs_identification(big, seed=seed, n=n, amplitude=amplitude, hold=hold,
                               initial=(cx * s, cy * s, 0.0))
    data["x"] -= cx * (s - 1)
    data["y"] -= cy * (s - 1)
    return data


def excitation_study(amplitudes=(3.0, 10.0, 30.0), seeds=range(2), n=1200, hold=3,
                     params=None):
    """Considerations 2 and 3 of section 3.1: PRBS amplitude, nonlinearity and collisions.

    For each amplitude and seed, the PRBS experiment (:func:`prbs_run`) is
    run with the walls and without them (same inputs, same camera noise) and
    fitted by ELS (d = 8). Without walls, the change of the identified gains
    with the amplitude is the unmodelled nonlinearity (dry friction, the
    heading turning within the velocity lag, camera noise at low speed); the
    difference between the two is what the collisions do.

    Parameters
    ----------
    amplitudes : sequence of float
        PRBS levels [command units].
    seeds : iterable of int
    n : int
        Samples per record.
    hold : int
        PRBS bit length [samples].
    params : RobotParams, optional

    Returns
    -------
    pandas.DataFrame
        One row per amplitude, seed and ``walls`` (bool): ``collisions``,
        the ELS ``x_a1``, ``theta_a1``, ``speed_gain`` [px/sample/unit] and
        ``turn_gain`` [rad/sample/unit], and ``physical_speed_gain``: the
        robot's true steady speed per unit at that command
        (:meth:`RobotParams.steady_speed_px`) [px/sample/unit].
    """
    params = _params(params)
    seeds = check_seeds(seeds)
    rows = []
    for amplitude in amplitudes:
        check_positive(amplitude, "amplitude", "command units")
        physical = params.steady_speed_px(amplitude) * params.control_period / amplitude
        for seed in seeds:
            for walls in (True, False):
                data = prbs_run(amplitude, seed, n, hold, walls, params)
                c = fit_els(data).coefficients
                rows.append(dict(amplitude=float(amplitude), seed=seed, walls=walls,
                                 collisions=int(data.attrs["collisions"]),
                                 x_a1=c.loc["a1", "x"], theta_a1=c.loc["a1", "theta"],
                                 speed_gain=speed_gain(c), turn_gain=turn_gain(c),
                                 physical_speed_gain=physical))
    return pd.DataFrame(rows)


def excitation_summary(table):
    """Means over seeds of :func:`excitation_study`, walls and no walls side by side.

    Returns
    -------
    pandas.DataFrame
        Index ``amplitude``; columns ``collisions``, and for each of
        ``speed_gain``, ``turn_gain``, ``x_a1`` the wall-free value
        (``<name>_free``) and the value with walls (``<name>_walls``), and
        ``physical_speed_gain``.
    """
    mean = table.groupby(["amplitude", "walls"]).mean(numeric_only=True)
    free, walled = mean.xs(False, level="walls"), mean.xs(True, level="walls")
    out = pd.DataFrame({"collisions": walled["collisions"]})
    for name in ("speed_gain", "turn_gain", "x_a1"):
        out[f"{name}_free"] = free[name]
        out[f"{name}_walls"] = walled[name]
    out["physical_speed_gain"] = free["physical_speed_gain"]
    return out


# ------------------------------------------------------------------------- reporting
def compare_coefficients(models, reference=None):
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


def calibration_check(model, reference=None, a_tol=0.05, b_rel=0.25):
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
