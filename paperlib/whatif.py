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


def cases_for_gains(gains, seeds=(0,), noise_std=0.0, true_delay=None, model=PAPER_MODEL,
                    **extra):
    """The cases of :func:`simulate_cases` for tuned loops: every loop of ``gains`` x every seed.

    Parameters
    ----------
    gains : pandas.DataFrame
        One row per loop, indexed by scheme (or with a ``scheme`` column):
        ``kp`` [u per rad], ``ki`` [u per rad per sample] and optionally
        ``horizon`` [samples] (default ``model.delay - 1`` for a compensated
        loop, 0 for ``"none"``), e.g. the ``best`` rows of :func:`tune_pi_simc`.
    seeds : sequence of int
        Measurement-noise seeds.
    noise_std : float
        Measurement noise on theta [rad].
    true_delay : int, optional
        The plant's delay [samples]; default the model's (a perfect model).
    model : RobotModel
        Gives the predictor's delay.
    **extra
        Further columns, the same for every case (``disturbance=...``, or a label).

    Returns
    -------
    pandas.DataFrame
        One row per loop and seed, loops outermost.
    """
    table = gains.reset_index() if "scheme" not in gains.columns else gains
    if table.empty or not {"scheme", "kp", "ki"} <= set(table.columns):
        raise ValueError("gains must have one row per loop with a scheme (index or column), "
                         "kp and ki; e.g. the best rows of tune_pi_simc.")
    d = model.delay
    rows = []
    for loop in table.itertuples(index=False):
        horizon = 0 if loop.scheme == "none" else int(getattr(loop, "horizon", d - 1))
        rows += [dict(true_delay=d if true_delay is None else int(true_delay),
                      predictor_delay=d, horizon=horizon, kp=float(loop.kp), ki=float(loop.ki),
                      gain_error=0.0, pole_error=0.0, noise_std=float(noise_std), seed=int(k),
                      scheme=loop.scheme, **extra) for k in np.atleast_1d(seeds)]
    return pd.DataFrame(rows)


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


def _score_grid(model, cases, duration, setpoint, quantise, max_settling, max_overshoot,
                none_message):
    """Run the grid cases of a tuning rule and pick its best point.

    The best point has the least mean IAE among the stable points whose every
    seed settles (5 %) by ``max_settling`` [s] with overshoot <= ``max_overshoot``
    [%]. Shared by :func:`tune_pi` and :func:`tune_pi_simc`.
    """
    runs = simulate_cases(model, cases, duration=duration, setpoint=setpoint, quantise=quantise)
    grid = runs.groupby(["kp", "ki"], sort=False).agg(
        stable=("stable", "all"), settled=("settled", "all"), iae=("iae", "mean"),
        rise_time=("rise_time", "mean"), settling_time=("settling_time", "mean"),
        overshoot=("overshoot", "max"), worst_settling=("settling_time", "max")).reset_index()
    grid["admissible"] = (grid["stable"] & (grid["worst_settling"] <= max_settling)
                          & (grid["overshoot"] <= max_overshoot))
    if not grid["admissible"].any():
        raise ValueError(none_message.format(max_overshoot=max_overshoot,
                                             max_settling=max_settling))
    return grid.loc[grid.loc[grid["admissible"], "iae"].idxmin()].copy(), grid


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
    max_settling = duration / 2 if max_settling is None else float(max_settling)
    best, grid = _score_grid(model, cases, duration, setpoint, quantise, max_settling,
                             max_overshoot, "no grid point has overshoot <= {max_overshoot} % and "
                             "settles within {max_settling} s; widen kp_grid/ki_grid or relax "
                             "the limits.")
    best["critical_gain"] = k_c
    grid.attrs.update(scheme=scheme, critical_gain=k_c, max_overshoot=max_overshoot,
                      noise_std=float(noise_std), n_seeds=int(n_seeds), quantise=bool(quantise))
    return best, grid


# ------------------------------------------------- one tuning rule for every loop (notebook 08)
#: Integral time of the SIMC PI for an integrating plant, in closed-loop times ``tau_c + theta``.
SIMC_INTEGRAL_FACTOR = 4.0


def simc_integral_gain(kp, gain, factor=SIMC_INTEGRAL_FACTOR):
    """Integral gain of the SIMC PI for an integrating plant, given its proportional gain.

    Skogestad's SIMC rule for ``k' e^{-theta s} / s`` sets ``Kp = 1 / (k' (tau_c + theta))``
    and ``Ti = 4 (tau_c + theta)``, so ``Ti = factor / (k' Kp)`` whatever the
    delay and the closed-loop time ``tau_c``. With the discrete integrator
    ``k' = gain / T`` and ``Ki = Kp T / Ti`` this is ``Ki = gain Kp^2 / factor``
    (per sample): one relation between the two gains, valid for a loop with
    or without delay compensation.

    Parameters
    ----------
    kp : array_like
        Proportional gain [u per rad].
    gain : float
        Channel gain of the plant, ``RobotModel.theta_gain()`` [rad per u per sample
        of the integrator; 2 for eq. 5].
    factor : float
        ``Ti`` in units of ``1 / (k' Kp)`` (SIMC: 4).

    Returns
    -------
    numpy.ndarray or float
        ``Ki`` [u per rad per sample].
    """
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor must be a positive number (SIMC uses 4), got {factor!r}.")
    if not (np.isfinite(gain) and gain > 0):
        raise ValueError(f"gain must be the plant's positive channel gain, got {gain!r}.")
    return gain * np.asarray(kp, dtype=float) ** 2 / factor


def tune_pi_simc(model, scheme="none", horizon=None, kp_grid=None,
                 factor=SIMC_INTEGRAL_FACTOR, max_overshoot=25.0, max_settling=None,
                 noise_std=0.0, seeds=(0,), quantise=False, duration=paper.STEP_DURATION_S,
                 setpoint=paper.STEP_SETPOINT_RAD):
    """Least-IAE search of ``Kp`` for a PI whose integral time follows the SIMC rule.

    The same admissibility as :func:`tune_pi` (stable linear loop; for every
    seed, overshoot <= ``max_overshoot`` and 5 % settling within
    ``max_settling``; the least mean IAE wins), but along the line
    ``Ki = simc_integral_gain(Kp)`` instead of a free ``Ki``: on this
    integrating plant a free ``Ki`` always comes out 0 by IAE, which leaves a
    P loop with no answer to quantisation or to a constant load.

    Parameters
    ----------
    model : RobotModel
        Plant and controller model (a perfect model).
    scheme : str
        ``"none"``, ``"predictor"`` or ``"smith"``.
    horizon : int, optional
        Steps compensated (default ``Dm - 1``).
    kp_grid : array_like, optional
        Proportional gains [u per rad]; default 60 values geometrically spaced
        from 0.2 % to 100 % of :func:`loop_critical_gain` of the scheme.
    factor : float
        SIMC integral-time factor (:func:`simc_integral_gain`).
    max_overshoot : float
        Largest admissible overshoot [%].
    max_settling : float, optional
        Latest admissible 5 % settling time [s]; default half the duration.
    noise_std : float
        Measurement noise on theta [rad].
    seeds : sequence of int
        Noise seeds of the model runs (choose them apart from any evaluation seeds).
    quantise : bool
        Integer commands within the limits, as the transmitter sends them.
    duration, setpoint : float
        The step of the search [s], [rad].

    Returns
    -------
    best : pandas.Series
        ``scheme, horizon, kp, ki`` of the chosen point, its mean metrics on the
        model and ``critical_gain``.
    grid : pandas.DataFrame
        One row per ``Kp``: ``kp, ki, stable``, mean ``iae``, ``rise_time``,
        ``settling_time``, worst ``overshoot`` and ``worst_settling``,
        ``settled`` and ``admissible``.
    """
    if not (np.isfinite(max_overshoot) and max_overshoot >= 0):
        raise ValueError(f"max_overshoot must be >= 0 %, got {max_overshoot!r}.")
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    if not seeds:
        raise ValueError("seeds is empty; give at least one noise seed, e.g. seeds=(0,).")
    k_c = loop_critical_gain(model, scheme, horizon)
    kp_grid = (k_c * np.geomspace(0.002, 1.0, 60) if kp_grid is None
               else np.atleast_1d(np.asarray(kp_grid, dtype=float)))
    if kp_grid.size == 0 or not (np.isfinite(kp_grid).all() and (kp_grid > 0).all()):
        raise ValueError("kp_grid must hold positive, finite gains [u per rad].")
    d = model.delay
    h = 0 if scheme == "none" else (d - 1 if horizon is None else int(horizon))
    kp = np.repeat(kp_grid, len(seeds))
    cases = pd.DataFrame({
        "true_delay": d, "predictor_delay": d, "horizon": h, "kp": kp,
        "ki": simc_integral_gain(kp, model.theta_gain(), factor), "gain_error": 0.0,
        "pole_error": 0.0, "noise_std": float(noise_std),
        "seed": np.tile(seeds, kp_grid.size), "scheme": scheme})
    max_settling = duration / 2 if max_settling is None else float(max_settling)
    best, grid = _score_grid(model, cases, duration, setpoint, quantise, max_settling,
                             max_overshoot, "no Kp of the grid has overshoot <= {max_overshoot} % "
                             "and settles within {max_settling} s for every seed; widen kp_grid, "
                             "relax the limits or lower the noise.")
    best["critical_gain"] = k_c
    best = pd.concat([pd.Series({"scheme": scheme, "horizon": h}, dtype=object), best])
    grid.attrs.update(scheme=scheme, horizon=h, critical_gain=k_c, factor=float(factor),
                      max_overshoot=max_overshoot, max_settling=max_settling,
                      noise_std=float(noise_std), seeds=seeds, quantise=bool(quantise))
    return best, grid


def robot_trials(gains, seeds, params=None, setpoint=paper.STEP_SETPOINT_RAD,
                 duration=paper.STEP_DURATION_S, model=PAPER_MODEL, disturbance=0.0,
                 disturbance_time=None):
    """Set-point steps of several loops on the VirtualRobot, each over several camera seeds.

    A loop over loops and seeds: each run is a physical simulation stepped
    sample by sample (:func:`paperlib.control.closed_loop` on a fresh
    :class:`paperlib.robot.VirtualRobot`), which has no batch form.

    Parameters
    ----------
    gains : pandas.DataFrame
        One row per loop: ``scheme``, ``kp`` [u per rad], ``ki`` [u per rad per
        sample], optional ``horizon`` (ignored for ``"none"``) and ``label``
        (default the scheme), e.g. the ``best`` rows of :func:`tune_pi_simc`.
    seeds : sequence of int
        Camera-noise seeds of the robot.
    params : paperlib.robot.RobotParams, optional
        The robot (default ``DEFAULT_PARAMS``).
    setpoint, duration : float
        Heading step [rad] and run length [s].
    model : RobotModel
        The controller's model (eq. 5 by default).
    disturbance : float
        Torque step on the robot [N m] from ``disturbance_time`` [s] on.
    disturbance_time : float, optional
        Default half the duration.

    Returns
    -------
    metrics : pandas.DataFrame
        One row per loop and seed: ``label, scheme, seed, kp, ki, horizon`` and
        the :func:`paperlib.control.step_metrics` of the robot's actual heading
        (``theta_true``; up to the disturbance when there is one).
    runs : dict
        ``{(label, seed): closed_loop DataFrame}``.
    """
    from .robot import VirtualRobot

    if not isinstance(gains, pd.DataFrame) or not {"scheme", "kp", "ki"} <= set(gains.columns):
        raise ValueError("gains must be a DataFrame with columns scheme, kp, ki (and optionally "
                         "horizon, label), e.g. pd.DataFrame([best_none, best_predictor]).")
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    if not seeds:
        raise ValueError("seeds is empty; give at least one camera seed.")
    rows, runs = [], {}
    for _, g in gains.iterrows():
        scheme = str(g["scheme"])
        label = str(g["label"]) if "label" in g and pd.notna(g["label"]) else scheme
        h = g.get("horizon", None)
        h = None if scheme == "none" or h is None or pd.isna(h) else int(h)
        for seed in seeds:
            robot = VirtualRobot(params, seed=seed)
            df = ctl.closed_loop(robot, float(g["kp"]), float(g["ki"]), scheme, horizon=h,
                                 model=model, setpoint=setpoint, duration=duration,
                                 disturbance=disturbance, disturbance_time=disturbance_time,
                                 seed=seed)
            t, y = df["t"].to_numpy(), df["theta_true"].to_numpy()
            end = np.inf
            if disturbance:
                end = duration / 2 if disturbance_time is None else float(disturbance_time)
            m = ctl.step_metrics_batch(t, y[:, None], setpoint, end=end).iloc[0]
            rows.append({"label": label, "scheme": scheme, "seed": seed, "kp": float(g["kp"]),
                         "ki": float(g["ki"]), "horizon": h, **m.to_dict()})
            runs[(label, seed)] = df
    return pd.DataFrame(rows), runs


def robot_gain_sweep(kp_grid, seeds, schemes=("none", "predictor"), horizons=(None,),
                     factors=(SIMC_INTEGRAL_FACTOR,), params=None, model=PAPER_MODEL,
                     setpoint=paper.STEP_SETPOINT_RAD, duration=paper.STEP_DURATION_S):
    """Set-point steps on the VirtualRobot over a grid of PI gains and predictor horizons.

    Every combination of scheme (with each horizon for the compensated
    schemes), ``Kp`` and SIMC integral factor runs on the robot for every
    seed (:func:`robot_trials`). Choosing the best row of this table uses the
    robot's own runs, which a fair tuning rule must not; that makes it a
    bound: no rule that picks from the same grid can do better on these runs.

    Parameters
    ----------
    kp_grid : array_like
        Proportional gains [u per rad], positive.
    seeds : sequence of int
        Camera-noise seeds of the robot.
    schemes : sequence of str
        Loops to sweep (``"none"``, ``"predictor"``, ``"smith"``).
    horizons : sequence of int or None
        Steps compensated by the predictor and the Smith predictor (None:
        ``Dm - 1``); a loop without compensation runs once, with horizon 0.
    factors : sequence of float
        SIMC integral factors: ``Ki = simc_integral_gain(Kp, gain, factor)``
        (4 is SIMC; a larger factor is a weaker integral action).
    params : paperlib.robot.RobotParams, optional
        The robot (default ``DEFAULT_PARAMS``).
    model : RobotModel
        The controller's model (eq. 5 by default).
    setpoint, duration : float
        Heading step [rad] and run length [s].

    Returns
    -------
    table : pandas.DataFrame
        One row per loop: ``scheme, horizon, factor, kp, ki``; over the seeds
        the median and the worst 5 % settling time (``settling_median``,
        ``settling_max`` [s], ``inf`` when a run has not settled by the end),
        ``rise_median`` [s], ``overshoot_max`` [%], ``iae_median`` [rad s]
        and ``settled`` (every seed settled).
    trials : pandas.DataFrame
        The per-seed metrics of :func:`robot_trials`.
    """
    kp_grid = np.atleast_1d(np.asarray(kp_grid, dtype=float))
    if kp_grid.size == 0 or not (np.isfinite(kp_grid).all() and (kp_grid > 0).all()):
        raise ValueError("kp_grid must hold positive, finite gains [u per rad].")
    factors = [float(f) for f in np.atleast_1d(factors)]
    bad = sorted(set(schemes) - set(ctl.SCHEMES))
    if bad or not len(schemes):
        raise ValueError(f"schemes must be some of {list(ctl.SCHEMES)}, got {list(schemes)}.")
    if set(schemes) - {"none"} and not len(horizons):
        raise ValueError("horizons is empty; give at least one horizon (None for Dm - 1) for "
                         "the compensated schemes.")
    default_h = model.delay - 1
    loops = []
    for scheme in dict.fromkeys(schemes):
        hs = [0] if scheme == "none" else sorted({default_h if h is None else int(h)
                                                  for h in horizons})
        loops += [(scheme, h) for h in hs]
    gain = model.theta_gain()
    rows = [{"scheme": sc, "horizon": h, "factor": f, "kp": kp,
             "ki": float(simc_integral_gain(kp, gain, f))}
            for (sc, h), f, kp in itertools.product(loops, factors, kp_grid)]
    gains = pd.DataFrame(rows)
    gains["label"] = gains.index.astype(str)         # one robot_trials label per loop
    trials, _ = robot_trials(gains, seeds, params=params, setpoint=setpoint, duration=duration,
                             model=model)
    trials["horizon"] = trials["horizon"].fillna(0).astype(int)
    by = trials.groupby("label", sort=False)
    table = gains.set_index("label").assign(
        settling_median=by["settling_time"].median(), settling_max=by["settling_time"].max(),
        rise_median=by["rise_time"].median(), overshoot_max=by["overshoot"].max(),
        iae_median=by["iae"].median())
    table["settled"] = np.isfinite(table["settling_max"])
    trials = trials.merge(gains[["label", "factor"]], on="label").drop(columns="label")
    return table.reset_index(drop=True), trials


def best_settling(table):
    """The loop of each scheme that settles fastest (median) on every seed.

    Parameters
    ----------
    table : pandas.DataFrame
        The ``table`` of :func:`robot_gain_sweep`.

    Returns
    -------
    pandas.DataFrame
        One row per scheme (in the table's order), indexed by ``scheme``: the
        row with the least ``settling_median`` among those with ``settled``.

    Raises
    ------
    ValueError
        If a scheme has no row that settles on every seed.
    """
    needed = {"scheme", "settling_median", "settled"}
    if not isinstance(table, pd.DataFrame) or not needed <= set(table.columns):
        raise ValueError(f"table must be the table of robot_gain_sweep (columns {sorted(needed)}).")
    best = []
    for scheme, part in table.groupby("scheme", sort=False):
        ok = part[part["settled"]]
        if ok.empty:
            raise ValueError(f"no {scheme!r} loop of the sweep settles on every seed; widen "
                             "kp_grid towards smaller gains or lengthen the run.")
        best.append(ok.loc[ok["settling_median"].idxmin()])
    return pd.DataFrame(best).set_index("scheme")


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


# ------------------------------------------------------------ linear sweeps (notebook 09)
def loop_poles(model, cases):
    """Closed-loop poles of the unsaturated linear loop of every case.

    The roots of :func:`paperlib.control.characteristic_polynomial` (the
    polynomial behind the ``stable`` column of :func:`simulate_cases`), found
    as the eigenvalues of the companion matrices of all cases at once
    (``numpy.linalg.eigvals`` on a stack; ``numpy.roots`` would take one
    polynomial at a time).

    Parameters
    ----------
    model : RobotModel
        The plant (its theta line); the controller's model of each case is
        :func:`perturbed_model` of it.
    cases : pandas.DataFrame
        Columns :data:`CASE_COLUMNS` (noise and seed are irrelevant here).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(N, M)``, each row sorted by decreasing magnitude.
        Cases of lower order than the largest are padded with poles at 0
        (a delay adds poles at the origin, so these are genuine poles of the
        padded polynomial, and they never change the spectral radius).
    """
    if not isinstance(model, RobotModel):
        raise ValueError(f"model must be a RobotModel, got {type(model).__name__}.")
    clean = validate_cases(cases)
    controller, (a1, a2, b1, b2), (w1, w2) = _build(model, clean)
    poly = ctl.characteristic_polynomial(controller, a1, a2, b1 * w1 + b2 * w2,
                                         clean["true_delay"].to_numpy())
    # roots at 0 are split off exactly: as eigenvalues, a k-fold zero would come out
    # perturbed by eps^(1/k), which is 0.04 for the ten of a long delay; trailing
    # coefficients at rounding level (left by the deflation of 1 - z^-1) count as zero
    nonzero = np.abs(poly) > 1e-12 * np.abs(poly).max(axis=1, keepdims=True)
    orders = poly.shape[1] - 1 - np.argmax(nonzero[:, ::-1], axis=1)
    poles = np.zeros((len(clean), poly.shape[1] - 1), dtype=complex)
    for order in np.unique(orders[orders > 0]):          # a few distinct orders, not cases
        rows = np.flatnonzero(orders == order)
        companion = np.zeros((rows.size, order, order))
        companion[:, 0, :] = -poly[rows, 1:order + 1] / poly[rows, :1]
        companion[:, np.arange(1, order), np.arange(order - 1)] = 1.0
        poles[rows, :order] = np.linalg.eigvals(companion)
    poles = poles[:, :max(int(orders.max()), 0)]
    return np.take_along_axis(poles, np.argsort(-np.abs(poles), axis=1, kind="stable"), axis=1)


def spectral_radius(model, cases):
    """Largest pole magnitude of each case's linear loop (< 1: stable); see :func:`loop_poles`."""
    poles = loop_poles(model, cases)
    return np.abs(poles[:, 0]) if poles.shape[1] else np.zeros(len(poles))


def critical_kp(model, cases, kp_max=5.0, n_grid=200, tol=1e-9):
    """The proportional gain at which each case's linear loop loses stability.

    For every case (its ``kp`` column is ignored; ``ki``, the scheme, the
    delays and the model errors are kept), ``Kp`` is scanned on a geometric
    grid from ``1e-4 kp_max`` to ``kp_max``; between the first stable grid
    point and the first unstable one after it, the boundary is refined by
    bisection of the spectral radius (:func:`spectral_radius`) against 1,
    vectorised over the cases. With a perfect model and ``ki = 0`` this is
    :func:`loop_critical_gain` (the root-locus limit); with a wrong delay or
    gain in the predictor's model it is the limit no root locus of eq. (6)
    shows.

    Parameters
    ----------
    model : RobotModel
        The plant.
    cases : pandas.DataFrame
        Columns :data:`CASE_COLUMNS`.
    kp_max : float
        Largest gain searched [u per rad].
    n_grid : int
        Points of the scan (a stable interval narrower than a grid step can be missed).
    tol : float
        Relative width at which the bisection stops.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)`` [u per rad]; ``inf`` if still stable at ``kp_max``,
        NaN if no grid point is stable.
    """
    if not (np.isfinite(kp_max) and kp_max > 0):
        raise ValueError(f"kp_max must be a positive gain in u per rad, got {kp_max!r}.")
    if int(n_grid) != n_grid or n_grid < 2:
        raise ValueError(f"n_grid must be a whole number >= 2, got {n_grid!r}.")
    clean = validate_cases(cases)
    n = len(clean)
    grid = np.geomspace(1e-4 * kp_max, kp_max, int(n_grid))
    scan = clean.loc[np.repeat(np.arange(n), grid.size)].reset_index(drop=True)
    scan["kp"] = np.tile(grid, n)
    stable = (spectral_radius(model, scan) < 1.0).reshape(n, grid.size)
    any_stable = stable.any(axis=1)
    lost = ~stable & (np.arange(grid.size)[None, :] >= np.argmax(stable, axis=1)[:, None])
    # the grid point before the first unstable one that follows the first stable one
    last_stable = np.where(lost.any(axis=1), np.argmax(lost, axis=1), grid.size) - 1
    never_lost = any_stable & (last_stable == grid.size - 1)
    search = any_stable & ~never_lost
    result = np.where(never_lost, np.inf, np.nan)
    if search.any():
        rows = np.flatnonzero(search)
        lo, hi = grid[last_stable[rows]], grid[last_stable[rows] + 1]
        part = clean.loc[rows].reset_index(drop=True)
        while np.max((hi - lo) / hi) > tol:
            mid = 0.5 * (lo + hi)
            ok = spectral_radius(model, part.assign(kp=mid)) < 1.0
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        result[rows] = 0.5 * (lo + hi)
    return result


def _case_table(base, **columns):
    """Cases from a dict of defaults and broadcast columns (helper of the sweeps)."""
    table = pd.DataFrame(columns)
    for name, value in base.items():
        if name not in table.columns:
            table[name] = value
    return table[[*CASE_COLUMNS, *[c for c in table.columns if c not in CASE_COLUMNS]]]


def stability_map(model, kp_grid, ki_grid, schemes=("none", "predictor"), horizon=None,
                  true_delay=None, gain_error=0.0, pole_error=0.0,
                  duration=paper.STEP_DURATION_S):
    """Every (Kp, Ki) pair of a grid for each scheme: stability and step metrics.

    One batch of :func:`simulate_cases` (noiseless, unquantised set-point
    steps); the controller's model is the plant up to ``gain_error`` and
    ``pole_error`` and keeps the plant's delay, while the plant may have
    ``true_delay``.

    Parameters
    ----------
    model : RobotModel
        Plant and (nominal) controller model.
    kp_grid : array_like
        Proportional gains [u per rad].
    ki_grid : array_like
        Integral gains [u per rad per sample].
    schemes : sequence of str
        Schemes to map.
    horizon : int, optional
        Predictor horizon (default ``Dm - 1``).
    true_delay : int, optional
        The plant's delay [samples] (default the model's).
    gain_error, pole_error : float
        Errors of the controller's model (see the module docstring).
    duration : float
        Length of each step [s].

    Returns
    -------
    pandas.DataFrame
        The :func:`simulate_cases` table plus ``spectral_radius``; one row
        per scheme, Kp and Ki.
    """
    kp_grid = np.atleast_1d(np.asarray(kp_grid, dtype=float))
    ki_grid = np.atleast_1d(np.asarray(ki_grid, dtype=float))
    if kp_grid.size == 0 or ki_grid.size == 0 or len(schemes) == 0:
        raise ValueError("kp_grid, ki_grid and schemes must not be empty.")
    d = model.delay
    h = d - 1 if horizon is None else int(horizon)
    combos = list(itertools.product(schemes, kp_grid, ki_grid))
    scheme, kp, ki = (np.array(v) for v in zip(*combos, strict=True))
    cases = _case_table(dict(true_delay=d if true_delay is None else int(true_delay),
                                    predictor_delay=d, gain_error=gain_error,
                                    pole_error=pole_error, noise_std=0.0, seed=0),
                        scheme=scheme.astype(object), kp=kp.astype(float), ki=ki.astype(float),
                        horizon=np.where(scheme == "none", 0, h))
    result = simulate_cases(model, cases, duration=duration)
    result["spectral_radius"] = spectral_radius(model, cases)
    return result


def delay_mismatch(model, controllers, mismatches, gain_errors=(0.0,), horizon=None,
                   duration=paper.STEP_DURATION_S):
    """Set-point steps when the plant's delay differs from the one the controller assumes.

    The controller's model keeps ``model.delay`` (``Dm``); the plant has
    ``D = Dm + mismatch``. Each controller runs with its own scheme and
    gains, for every mismatch and model gain error, in one
    :func:`simulate_cases` batch (noiseless, unquantised).

    Parameters
    ----------
    model : RobotModel
        Plant and controller model.
    controllers : mapping
        ``{label: (scheme, kp, ki)}``, gains in [u per rad], [u per rad per sample].
    mismatches : array_like of int
        ``D - Dm`` [samples]; ``Dm + mismatch`` must be >= 1.
    gain_errors : sequence of float
        Errors of the model's ``b1T, b2T`` (see :func:`perturbed_model`).
    horizon : int, optional
        Predictor horizon (default ``Dm - 1``).
    duration : float
        Length of each step [s].

    Returns
    -------
    pandas.DataFrame
        The :func:`simulate_cases` table plus ``controller`` (the label),
        ``mismatch`` and ``spectral_radius``.
    """
    mismatches = np.atleast_1d(np.asarray(mismatches))
    if mismatches.size == 0 or (mismatches != np.round(mismatches)).any():
        raise ValueError("mismatches must be a non-empty list of whole numbers of samples.")
    d = model.delay
    if (d + mismatches < 1).any():
        raise ValueError(f"a mismatch below {1 - d} gives the plant a delay < 1 sample; "
                         f"use mismatches >= {1 - d}.")
    if not controllers:
        raise ValueError("controllers is empty; give {label: (scheme, kp, ki)}, e.g. with "
                         "the gains of tune_pi.")
    h = d - 1 if horizon is None else int(horizon)
    rows = [(label, s, float(kp), float(ki), int(m), float(g))
            for label, (s, kp, ki) in controllers.items() for m in mismatches for g in gain_errors]
    label, scheme, kp, ki, m, ge = (np.array(v) for v in zip(*rows, strict=True))
    cases = _case_table(dict(predictor_delay=d, pole_error=0.0, noise_std=0.0, seed=0),
                        scheme=scheme.astype(object), kp=kp, ki=ki, true_delay=d + m,
                        horizon=np.where(scheme == "none", 0, h), gain_error=ge,
                        controller=label.astype(object), mismatch=m)
    result = simulate_cases(model, cases, duration=duration)
    result["spectral_radius"] = spectral_radius(model, cases)
    return result


def critical_gain_table(model, delays):
    """Stability limits against the delay, in the paper's convention and in the loop's.

    Parameters
    ----------
    model : RobotModel
        The model whose delay is varied (its own delay is what a fixed
        predictor assumes).
    delays : array_like of int
        Delays ``d`` [samples], >= 1.

    Returns
    -------
    pandas.DataFrame
        One row per ``delay``: ``locus_gain`` (critical gain of the monic
        locus :func:`~paperlib.rootlocus.monic_theta_tf`, i.e. of
        ``z^-(d-2) / ((z - 1)(z - p))``, what the difference equation with
        ``d`` gives), ``locus_gain_paper`` (the same with the paper's one
        extra sample, ``z^-(d-1)``, as eq. (6) and Figs. 6-7), ``kp_plain``
        (the largest Kp [u per rad] of the PI loop, ``locus_gain`` divided by
        the channel gain), ``kp_predictor`` (a predictor whose model has the
        right delay and the full horizon: :func:`loop_critical_gain`) and
        ``kp_predictor_fixed`` (a predictor that keeps assuming
        ``model.delay`` while the plant has ``d``: :func:`critical_kp`).
    """
    from .analysis import critical_gain_vs_delay

    # the root-locus limits in both conventions (validates ``delays`` too)
    loop = critical_gain_vs_delay(model, np.atleast_1d(delays))
    locus_paper = critical_gain_vs_delay(model, loop["delay"], extra_delay=1)["critical_gain"]
    delays = loop["delay"].to_numpy()
    variants = [model.with_changes(delay=int(d)) for d in delays]
    fixed = pd.DataFrame({"true_delay": delays, "predictor_delay": model.delay,
                          "horizon": model.delay - 1, "kp": 0.0, "ki": 0.0, "gain_error": 0.0,
                          "pole_error": 0.0, "noise_std": 0.0, "seed": 0, "scheme": "predictor"})
    kp_max = 2.0 * loop_critical_gain(model, "predictor")
    return pd.DataFrame({
        "delay": delays,
        "locus_gain": loop["critical_gain"].to_numpy(),
        "locus_gain_paper": locus_paper.to_numpy(),
        "kp_plain": loop["controller_gain"].to_numpy(),
        "kp_predictor": [loop_critical_gain(m, "predictor") for m in variants],
        "kp_predictor_fixed": critical_kp(model, fixed, kp_max=kp_max),
    })
