"""What if...? Batches of closed loops, PI tuning and estimator Monte Carlo.

:func:`simulate_cases` runs thousands of orientation loops at once: a loop
over time, arrays over the cases. Each case has its own true delay,
predictor delay and horizon, PI gains, model errors, measurement noise and
seed. The control law is :class:`paperlib.control.LoopController`, the same
object :func:`paperlib.control.closed_loop` runs with one case, and the plant
is the theta line of eq. (4) stepped by :func:`paperlib.control.theta_line_step`,
as in :class:`paperlib.control.ModelPlant`; so a case here and the same case
through ``closed_loop`` agree to rounding.

Conventions of a case (columns of ``cases``):

``true_delay``
    the plant's delay ``D`` [samples].
``predictor_delay``, ``horizon``
    the controller model's delay ``Dm`` and the steps it compensates (see
    :mod:`paperlib.control`); ``horizon`` is ignored when ``scheme`` is ``"none"``.
``kp``, ``ki``
    PI gains [u per rad] and [u per rad per sample].
``gain_error``
    multiplicative error of the controller model's ``b1T, b2T``: they are
    ``(1 + gain_error)`` times the plant's.
``pole_error``
    additive error of the model's velocity pole: ``a1T + pole_error`` and
    ``a2T - pole_error``, which moves the pole ``p`` of ``(z - 1)(z - p)`` by
    exactly ``pole_error`` and keeps the integrator (when ``a1T + a2T = 1``).
``noise_std``, ``seed``
    white measurement noise on theta [rad] and its seed
    (:func:`paperlib.control.gaussian_noise`).
``scheme``
    ``"none"``, ``"predictor"`` or ``"smith"``.

Optional columns: ``disturbance`` [u units, input side, see
:class:`paperlib.control.ModelPlant`] from ``disturbance_time`` [s] on, and
``output_step`` [rad] at ``output_step_time`` [s] (both times default to half
the duration). The input weights ``(w1, w2)`` are the plant model's, so the
plant's channel gain is ``theta_gain()`` (2 for eq. 5) and the command limits
of the anti-windup are those of :func:`paperlib.control.command_limits_u`.
"""

import itertools

import numpy as np
import pandas as pd

from . import control as ctl
from . import paper
from .model import PAPER_MODEL, RobotModel
from .rootlocus import critical_gain, schur_stable
from .signals import prbs

#: Columns every ``cases`` table must have.
CASE_COLUMNS = ("true_delay", "predictor_delay", "horizon", "kp", "ki", "gain_error",
                "pole_error", "noise_std", "seed", "scheme")
#: Optional columns and their defaults (NaN times mean half the duration).
OPTIONAL_COLUMNS = {"disturbance": 0.0, "disturbance_time": np.nan,
                    "output_step": 0.0, "output_step_time": np.nan}


def perturbed_model(model, gain_error=0.0, pole_error=0.0, delay=None):
    """The controller's model of a case: ``model`` with the errors of :mod:`paperlib.whatif`.

    Parameters
    ----------
    model : RobotModel
        The plant.
    gain_error : float
        ``b1T, b2T`` multiplied by ``1 + gain_error``.
    pole_error : float
        Added to ``a1T`` and subtracted from ``a2T`` (moves the velocity pole).
    delay : int, optional
        The model's delay [samples]; default the plant's.

    Returns
    -------
    RobotModel
    """
    coefficients = model.coefficients.copy()
    coefficients.loc["a1", "theta"] = coefficients.loc["a1", "theta"] + pole_error
    coefficients.loc["a2", "theta"] = coefficients.loc["a2", "theta"] - pole_error
    coefficients.loc["b1", "theta"] = coefficients.loc["b1", "theta"] * (1.0 + gain_error)
    coefficients.loc["b2", "theta"] = coefficients.loc["b2", "theta"] * (1.0 + gain_error)
    return model.with_changes(coefficients=coefficients,
                              delay=model.delay if delay is None else int(delay))


def validate_cases(cases, duration=paper.STEP_DURATION_S):
    """Check a ``cases`` table and return a clean copy with the optional columns filled.

    Raises
    ------
    ValueError
        Not a DataFrame, a missing column, a non-finite or out-of-range value
        (delays >= 1, horizon within the scheme's range, noise >= 0, seeds
        whole numbers >= 0, known schemes).
    """
    if not isinstance(cases, pd.DataFrame):
        raise ValueError(f"cases must be a pandas DataFrame with columns {list(CASE_COLUMNS)}, "
                         f"got {type(cases).__name__}.")
    missing = [c for c in CASE_COLUMNS if c not in cases.columns]
    if missing:
        raise ValueError(f"cases is missing the columns {missing}; every case needs "
                         f"{list(CASE_COLUMNS)} (see paperlib.whatif.random_cases).")
    if len(cases) == 0:
        raise ValueError("cases is empty; give at least one case.")
    clean = cases.reset_index(drop=True).copy()
    for column, default in OPTIONAL_COLUMNS.items():
        if column not in clean.columns:
            clean[column] = default
    numeric = [c for c in CASE_COLUMNS if c != "scheme"] + list(OPTIONAL_COLUMNS)
    try:
        values = clean[numeric].to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"cases has non-numeric values ({exc}); only 'scheme' is text.") \
            from None
    required = values[:, :len(CASE_COLUMNS) - 1]
    if not np.isfinite(required).all():
        bad = [numeric[j] for j in np.flatnonzero(~np.isfinite(required).all(axis=0))]
        raise ValueError(f"cases has NaN or inf in {bad}; every case needs finite values.")
    for name in ("true_delay", "predictor_delay"):
        v = clean[name].to_numpy(dtype=float)
        if (v < 1).any() or (v != np.round(v)).any():
            raise ValueError(f"{name} must be whole numbers of samples >= 1; got "
                             f"{sorted(set(v[(v < 1) | (v != np.round(v))]))[:5]}.")
    h = clean["horizon"].to_numpy(dtype=float)
    if (h != np.round(h)).any() or (h < 0).any():
        raise ValueError("horizon must be whole numbers of samples >= 0.")
    if (clean["noise_std"] < 0).any():
        raise ValueError("noise_std must be >= 0 rad.")
    s = clean["seed"].to_numpy(dtype=float)
    if (s < 0).any() or (s != np.round(s)).any():
        raise ValueError("seed must be whole numbers >= 0.")
    if (1.0 + clean["gain_error"] == 0).any():
        raise ValueError("gain_error = -1 gives the controller's model a zero gain; "
                         "keep gain_error > -1.")
    schemes = clean["scheme"].astype(str)
    unknown = sorted(set(schemes) - set(ctl.SCHEMES))
    if unknown:
        raise ValueError(f"unknown scheme(s) {unknown}; use one of {list(ctl.SCHEMES)}.")
    clean["scheme"] = schemes
    for name in ("true_delay", "predictor_delay", "horizon", "seed"):
        clean[name] = clean[name].astype(int)
    for name in ("disturbance_time", "output_step_time"):
        clean[name] = clean[name].fillna(duration / 2)
    if (clean[["disturbance_time", "output_step_time"]] < 0).any().any():
        raise ValueError("disturbance_time and output_step_time must be >= 0 s.")
    return clean


def _build(model, clean):
    """Controller over the cases and the plant terms (nominal weights)."""
    w1, w2 = model.theta_input_weights()
    a1, a2, b1, b2 = (float(v) for v in model.coefficients["theta"])
    ge = clean["gain_error"].to_numpy(float)
    pe = clean["pole_error"].to_numpy(float)
    # the same arithmetic as perturbed_model() followed by control.channel_terms()
    m_a1, m_a2 = a1 + pe, a2 - pe
    m_gain = (b1 * (1.0 + ge)) * w1 + (b2 * (1.0 + ge)) * w2
    u_min, u_max = ctl.command_limits_u((w1, w2))
    controller = ctl.LoopController(
        clean["kp"].to_numpy(float), clean["ki"].to_numpy(float),
        clean["scheme"].to_numpy(), clean["horizon"].to_numpy(),
        a1=m_a1, a2=m_a2, gain=m_gain, delay=clean["predictor_delay"].to_numpy(),
        u_min=u_min, u_max=u_max, n_cases=len(clean))
    return controller, (a1, a2, b1, b2), (w1, w2)


def simulate_cases(model, cases, duration=paper.STEP_DURATION_S,
                   setpoint=paper.STEP_SETPOINT_RAD, trajectories=False, quantise=False):
    """Closed-loop set-point steps of many cases at once, with their metrics.

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); the controller's model of each case is
        :func:`perturbed_model` of it.
    cases : pandas.DataFrame
        One row per case, columns :data:`CASE_COLUMNS` (+ optional
        :data:`OPTIONAL_COLUMNS`); see the module docstring.
    duration : float
        Run length [s]; ``round(duration / dt)`` samples.
    setpoint : float
        Heading set-point [rad] from sample 0 on.
    trajectories : bool
        Also return the trajectories.
    quantise : bool
        Round the wheel commands to integers within the command limits, as
        :class:`paperlib.control.ModelPlant` with ``quantise=True`` (and the
        robot's transmitter) does; default off (a linear loop).

    Returns
    -------
    pandas.DataFrame
        The cases followed by ``stable`` (the unsaturated linear closed loop
        has every pole strictly inside the unit circle:
        :func:`paperlib.control.characteristic_polynomial` and
        :func:`paperlib.rootlocus.schur_stable`), ``settled`` (finite 5 %
        settling time), and the step metrics of the plant's actual heading
        (``theta_true``, without the measurement noise;
        :func:`paperlib.control.step_metrics_batch`, on the samples before a
        case's disturbance or output step), ``iae_total`` [rad s] over the
        whole run; when some case has a disturbance, also ``peak_deviation``,
        ``recovery_time`` and ``iae_disturbance``
        (:func:`paperlib.control.disturbance_metrics`; NaN for undisturbed cases).
    dict, optional
        When ``trajectories``: ``t`` ``(n,)`` and ``theta`` (measured),
        ``theta_true``, ``theta_fed``, ``u`` arrays ``(n, N)``.
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    clean = validate_cases(cases, duration)
    n_cases = len(clean)
    dt = model.dt
    n = ctl._steps(duration, dt)
    t = np.arange(n) * dt
    controller, (a1, a2, b1, b2), (w1, w2) = _build(model, clean)
    delay = clean["true_delay"].to_numpy()
    inputs = ctl.InputHistory(int(delay.max()), n_cases)
    noise_std = clean["noise_std"].to_numpy(float)
    seeds = clean["seed"].to_numpy()
    noisy = np.flatnonzero(noise_std > 0)
    keys = ctl.noise_keys(seeds[noisy])
    noisy_std = noise_std[noisy]
    pair = (None, None)
    all_noisy = noisy.size == n_cases
    disturbance = clean["disturbance"].to_numpy(float)
    k_dist = np.ceil(clean["disturbance_time"].to_numpy(float) / dt - 1e-9).astype(int)
    jump = clean["output_step"].to_numpy(float)
    k_jump = np.ceil(clean["output_step_time"].to_numpy(float) / dt - 1e-9).astype(int)
    any_dist, any_jump = bool(disturbance.any()), bool(jump.any())
    theta = np.zeros(n_cases)
    theta_prev = np.zeros(n_cases)
    actual = np.empty((n, n_cases))
    if trajectories:
        measured = np.empty((n, n_cases))
        fed_rec = np.empty((n, n_cases))
        u_rec = np.empty((n, n_cases))
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n):
            meas = theta if all_noisy else theta.copy()
            if noisy.size:
                if k % 2 == 0:
                    pair = ctl.noise_pair(keys, k // 2)
                if all_noisy:
                    meas = theta + noisy_std * pair[k % 2]
                else:
                    meas[noisy] = theta[noisy] + noisy_std * pair[k % 2]
            actual[k] = theta
            u, fed = controller.update(setpoint, meas)
            if trajectories:
                measured[k], fed_rec[k], u_rec[k] = meas, fed, u
            if k == n - 1:
                break
            inputs.push(u)
            u_delayed = inputs.lag(delay)
            u1d, u2d = w1 * u_delayed, w2 * u_delayed
            if quantise:
                u1d = np.clip(np.rint(u1d), paper.COMMAND_MIN, paper.COMMAND_MAX)
                u2d = np.clip(np.rint(u2d), paper.COMMAND_MIN, paper.COMMAND_MAX)
            if any_dist:
                torque = np.where(k >= k_dist, disturbance, 0.0)
                u1d, u2d = u1d + w1 * torque, u2d + w2 * torque
            new = ctl.theta_line_step(a1, a2, b1, b2, theta, theta_prev, u1d, u2d)
            if any_jump:
                step = np.where(k + 1 == k_jump, jump, 0.0)
                theta, theta_prev = new + step, theta + step
            else:
                theta, theta_prev = new, theta
    plant_gain = b1 * w1 + b2 * w2
    poly = ctl.characteristic_polynomial(controller, a1, a2, plant_gain, delay)
    has_dist, has_jump = disturbance != 0, jump != 0
    start = np.where(has_dist, clean["disturbance_time"], np.inf)
    start = np.minimum(start, np.where(has_jump, clean["output_step_time"], np.inf))
    metrics = ctl.step_metrics_batch(t, actual, setpoint, end=start)
    result = clean.copy()
    result["stable"] = schur_stable(poly)
    result["settled"] = np.isfinite(metrics["settling_time"].to_numpy())
    result = pd.concat([result, metrics], axis=1)
    with np.errstate(invalid="ignore", over="ignore"):
        total = np.abs(setpoint - actual).sum(axis=0) * dt
    result["iae_total"] = np.where(np.isfinite(total), total, np.inf)
    if any_dist or any_jump:
        disturbed = np.isfinite(start)
        dm = ctl.disturbance_metrics(t, actual, setpoint, np.where(disturbed, start, t[0]))
        for name, column in (("peak_deviation", "peak_deviation"),
                             ("recovery_time", "recovery_time"), ("iae", "iae_disturbance")):
            result[column] = np.where(disturbed, dm[name].to_numpy(), np.nan)
    if trajectories:
        return result, {"t": t, "theta": measured, "theta_true": actual, "theta_fed": fed_rec,
                        "u": u_rec}
    return result


def case_closed_loop(model, case, duration=paper.STEP_DURATION_S,
                     setpoint=paper.STEP_SETPOINT_RAD, quantise=False):
    """One case through :func:`paperlib.control.closed_loop` (the reference for a batch).

    Parameters
    ----------
    model : RobotModel
        The plant.
    case : mapping or pandas.Series
        One row of a ``cases`` table.
    duration, setpoint : float
        As in :func:`simulate_cases` [s], [rad].
    quantise : bool
        Quantised commands (:class:`paperlib.control.ModelPlant`).

    Returns
    -------
    pandas.DataFrame
        The :func:`~paperlib.control.closed_loop` trajectories.
    """
    row = validate_cases(pd.DataFrame([dict(case)]), duration).iloc[0]
    plant = ctl.ModelPlant(model, delay=int(row["true_delay"]), noise_std=row["noise_std"],
                           seed=int(row["seed"]), quantise=quantise)
    controller_model = perturbed_model(model, row["gain_error"], row["pole_error"],
                                       int(row["predictor_delay"]))
    horizon = int(row["horizon"]) if row["scheme"] != "none" else None
    return ctl.closed_loop(
        plant, row["kp"], row["ki"], row["scheme"], horizon, model=controller_model,
        weights=model.theta_input_weights(), setpoint=setpoint, duration=duration,
        disturbance=row["disturbance"], disturbance_time=row["disturbance_time"],
        output_step=row["output_step"], output_step_time=row["output_step_time"])


def random_cases(n, seed=0, model=PAPER_MODEL, schemes=ctl.SCHEMES, delay_spread=2,
                 kp_range=(0.005, 0.2), ki_range=(0.0, 0.004), gain_error=0.2,
                 pole_error=0.1, noise_std=0.02):
    """Random cases for sweeps, benchmarks and tests.

    Parameters
    ----------
    n : int
        Number of cases.
    seed : int
        Seed of the draw (the cases' noise seeds are ``0..n-1``).
    model : RobotModel
        Nominal delay from here.
    schemes : sequence of str
        Drawn uniformly.
    delay_spread : int
        True delay uniform in ``delay +- delay_spread``; the predictor's delay
        is the true one or one sample off; horizon its full ``Dm - 1``.
    kp_range, ki_range : tuple of float
        Uniform ranges of the PI gains.
    gain_error, pole_error : float
        Half-widths of the uniform model errors.
    noise_std : float
        Largest measurement noise [rad] (uniform from 0).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`CASE_COLUMNS`.
    """
    rng = np.random.default_rng(seed)
    true_delay = model.delay + rng.integers(-delay_spread, delay_spread + 1, n)
    true_delay = np.maximum(true_delay, 1)
    predictor_delay = np.maximum(true_delay + rng.integers(-1, 2, n), 1)
    return pd.DataFrame({
        "true_delay": true_delay,
        "predictor_delay": predictor_delay,
        "horizon": predictor_delay - 1,
        "kp": rng.uniform(*kp_range, n),
        "ki": rng.uniform(*ki_range, n),
        "gain_error": rng.uniform(-gain_error, gain_error, n),
        "pole_error": rng.uniform(-pole_error, pole_error, n),
        "noise_std": rng.uniform(0.0, noise_std, n),
        "seed": np.arange(n),
        "scheme": rng.choice(np.asarray(schemes, dtype=object), n),
    })


def loop_critical_gain(model, scheme="none", horizon=None):
    """Largest proportional gain [u per rad] of the nominal loop, from the root locus.

    With a perfect model, the predictor and the Smith predictor leave the
    delay ``D - horizon`` in the loop, so this is
    :func:`~paperlib.rootlocus.critical_gain` of the theta channel with that
    delay (``D`` for ``"none"``).
    """
    if scheme not in ctl.SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(ctl.SCHEMES)}.")
    h = 0 if scheme == "none" else (model.delay - 1 if horizon is None else int(horizon))
    remaining = max(model.delay - h, 1)
    return critical_gain(model.with_changes(delay=remaining).theta_tf(single_input=True))


def tune_pi(model, scheme="none", horizon=None, kp_grid=None, ki_grid=None,
            max_overshoot=25.0, max_settling=None, noise_std=0.0, n_seeds=1, quantise=False,
            duration=paper.STEP_DURATION_S, setpoint=paper.STEP_SETPOINT_RAD, true_delay=None):
    """Grid search of the PI gains by one rule: least IAE with overshoot <= ``max_overshoot``.

    Every grid point is run as ``n_seeds`` cases of :func:`simulate_cases` on
    the model (perfect model, true delay = the model's unless ``true_delay``,
    optional measurement noise and quantised commands). A point is
    admissible if its linear loop is stable and, for every seed, the actual
    heading settles (5 %) within ``max_settling`` with an overshoot of at most
    ``max_overshoot``; the admissible point of least mean IAE wins.

    Parameters
    ----------
    model : RobotModel
        Plant and controller model.
    scheme : str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).
    kp_grid : array_like, optional
        Proportional gains [u per rad]; default 60 values from 2 % to 100 %
        of :func:`loop_critical_gain` of the scheme, so every loop is searched
        over the same fraction of its own stability range.
    ki_grid : array_like, optional
        Integral gains per sample; default 0 and 30 values geometrically
        spaced from ``1e-4`` to ``0.3`` times that critical gain.
    max_overshoot : float
        Largest admissible overshoot [%].
    max_settling : float, optional
        Latest admissible 5 % settling time [s]; default half the duration
        (a response still drifting in the band's edge at the end does not count).
    noise_std : float
        Measurement noise on theta [rad] (the robot's camera: 0.02).
    n_seeds : int
        Noise realisations per grid point (seeds ``0..n_seeds-1``).
    quantise : bool
        Quantise the commands as the transmitter does.
    duration, setpoint : float
        The step of the search [s], [rad].
    true_delay : int, optional
        The plant's delay if it differs from the model's.

    Returns
    -------
    best : pandas.Series
        ``kp, ki`` of the chosen point with its mean metrics and ``critical_gain``.
    grid : pandas.DataFrame
        One row per grid point: ``kp, ki, stable``, mean ``iae``, mean
        ``rise_time`` and ``settling_time``, worst ``overshoot`` and
        ``worst_settling``, ``settled`` (every seed) and ``admissible``.
    """
    if not (np.isfinite(max_overshoot) and max_overshoot >= 0):
        raise ValueError(f"max_overshoot must be >= 0 %, got {max_overshoot!r}.")
    if int(n_seeds) != n_seeds or n_seeds < 1:
        raise ValueError(f"n_seeds must be a whole number >= 1, got {n_seeds!r}.")
    k_c = loop_critical_gain(model, scheme, horizon)
    kp_grid = k_c * np.linspace(0.02, 1.0, 60) if kp_grid is None else np.asarray(kp_grid)
    ki_grid = (np.r_[0.0, k_c * np.geomspace(1e-4, 0.3, 30)] if ki_grid is None
               else np.asarray(ki_grid))
    if kp_grid.size == 0 or ki_grid.size == 0:
        raise ValueError("kp_grid and ki_grid must not be empty.")
    pairs = np.array(list(itertools.product(kp_grid, ki_grid, range(int(n_seeds)))))
    d = model.delay
    h = 0 if scheme == "none" else (d - 1 if horizon is None else int(horizon))
    cases = pd.DataFrame({
        "true_delay": d if true_delay is None else int(true_delay), "predictor_delay": d,
        "horizon": h, "kp": pairs[:, 0], "ki": pairs[:, 1], "gain_error": 0.0,
        "pole_error": 0.0, "noise_std": float(noise_std), "seed": pairs[:, 2].astype(int),
        "scheme": scheme})
    runs = simulate_cases(model, cases, duration=duration, setpoint=setpoint, quantise=quantise)
    grid = runs.groupby(["kp", "ki"], sort=False).agg(
        stable=("stable", "all"), settled=("settled", "all"), iae=("iae", "mean"),
        rise_time=("rise_time", "mean"), settling_time=("settling_time", "mean"),
        overshoot=("overshoot", "max"), worst_settling=("settling_time", "max")).reset_index()
    max_settling = duration / 2 if max_settling is None else float(max_settling)
    grid["admissible"] = (grid["stable"] & (grid["worst_settling"] <= max_settling)
                          & (grid["overshoot"] <= max_overshoot))
    if not grid["admissible"].any():
        raise ValueError(f"no grid point has overshoot <= {max_overshoot} % and settles "
                         f"within {max_settling} s; widen kp_grid/ki_grid or relax the limits.")
    best = grid.loc[grid.loc[grid["admissible"], "iae"].idxmin()].copy()
    best["critical_gain"] = k_c
    grid.attrs.update(scheme=scheme, critical_gain=k_c, max_overshoot=max_overshoot,
                      noise_std=float(noise_std), n_seeds=int(n_seeds), quantise=bool(quantise))
    return best, grid


# ------------------------------------------------------------------ estimator bias
def simulate_coloured(model, u1, u2, noise_level, noise_ma=(0.8, 0.3), seed=0):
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
        Noise-to-forcing ratio (>= 0).
    noise_ma : tuple of float
        ``(c1, c2)`` of the moving-average colouring.
    seed : int

    Returns
    -------
    pandas.DataFrame
        The data schema ``t, u1, u2, x, y, theta``.
    """
    from scipy import signal

    u1 = np.asarray(u1, dtype=float)
    u2 = np.asarray(u2, dtype=float)
    if not (np.isfinite(noise_level) and noise_level >= 0):
        raise ValueError(f"noise_level must be >= 0, got {noise_level!r}.")
    n, d = len(u1), model.delay
    rng = np.random.default_rng(seed)
    u1d = np.r_[np.zeros(d), u1][:n]
    u2d = np.r_[np.zeros(d), u2][:n]
    ma = np.r_[1.0, np.asarray(noise_ma, dtype=float)]
    out = {}
    for c in ("theta", "x", "y"):
        a1, a2, b1, b2 = model.coefficients[c]
        forcing = b1 * u1d + b2 * u2d
        if c != "theta":
            theta_prev = np.r_[0.0, out["theta"][:-1]]
            forcing = forcing * (np.cos(theta_prev) if c == "x" else np.sin(theta_prev))
        scale = noise_level * np.std(b1 * u1d + b2 * u2d)
        v = scale * signal.lfilter(ma, [1.0], rng.standard_normal(n))
        out[c] = signal.lfilter([1.0], [1.0, -a1, -a2], forcing + v)
    return pd.DataFrame({"t": np.arange(n) * model.dt, "u1": u1, "u2": u2,
                         "x": out["x"], "y": out["y"], "theta": out["theta"]})


def estimator_bias(model=PAPER_MODEL, noise_levels=(0.0, 0.5, 1.0), seeds=range(10),
                   n_samples=1500, amplitude=10.0, hold=2, noise_ma=(0.8, 0.3),
                   iterations=10, noise_order=2):
    """Monte Carlo of least squares against extended least squares under coloured noise.

    For every noise level and seed: two independent PRBS (``paperlib.signals.prbs``,
    seeds ``2 seed`` and ``2 seed + 1``), data from :func:`simulate_coloured`,
    then :func:`paperlib.identify.fit_ls` and :func:`paperlib.identify.fit_els`
    with the model's delay. A loop over the runs: each is a separate
    estimation.

    Parameters
    ----------
    model : RobotModel
        The true model (default eq. 5).
    noise_levels : sequence of float
        Noise-to-forcing ratios (see :func:`simulate_coloured`).
    seeds : iterable of int
        Monte Carlo seeds.
    n_samples : int
        Samples per record.
    amplitude : float
        PRBS level [command units].
    hold : int
        PRBS bit length [samples].
    noise_ma : tuple of float
        Moving-average colouring of the noise.
    iterations, noise_order : int
        Passed to ``fit_els``.

    Returns
    -------
    pandas.DataFrame
        Long table: ``noise_level, seed, method`` (``"ls"``, ``"els"``),
        ``line`` (x, y, theta), ``coefficient`` (a1, a2, b1, b2), ``true``,
        ``estimate``, ``error`` (estimate - true) and ``relative_error``.
    """
    from .identify import fit_els, fit_ls

    truth = model.coefficients
    rows = []
    for level in noise_levels:
        for seed in seeds:
            u1 = prbs(n_samples, amplitude, hold=hold, seed=2 * seed)
            u2 = prbs(n_samples, amplitude, hold=hold, seed=2 * seed + 1)
            data = simulate_coloured(model, u1, u2, level, noise_ma, seed)
            fits = {"ls": fit_ls(data, delay=model.delay),
                    "els": fit_els(data, delay=model.delay, iterations=iterations,
                                   noise_order=noise_order)}
            for method, fit in fits.items():
                est = fit.coefficients.loc[truth.index, truth.columns]
                for line in truth.columns:
                    for name in truth.index:
                        true, value = float(truth.loc[name, line]), float(est.loc[name, line])
                        rows.append((float(level), int(seed), method, line, name, true, value))
    table = pd.DataFrame(rows, columns=["noise_level", "seed", "method", "line", "coefficient",
                                        "true", "estimate"])
    table["error"] = table["estimate"] - table["true"]
    table["relative_error"] = table["error"] / table["true"].abs()
    return table


def bias_summary(table):
    """Mean and spread of the coefficient errors of :func:`estimator_bias`.

    Returns
    -------
    pandas.DataFrame
        Index ``noise_level, method, line, coefficient``; columns ``bias``
        (mean error), ``std`` and ``t`` (bias over its standard error).
    """
    g = table.groupby(["noise_level", "method", "line", "coefficient"])["error"]
    out = pd.DataFrame({"bias": g.mean(), "std": g.std(ddof=1), "runs": g.size()})
    out["t"] = out["bias"] / (out["std"] / np.sqrt(out["runs"]))
    return out
