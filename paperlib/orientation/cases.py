"""Cases of the batched orientation loops: one table row per closed loop.

:func:`make_cases` builds a table and owns the defaults (a perfect model,
no noise, the plant's delay) and the horizon rule (:func:`scheme_horizon`:
``Dm - 1`` for a compensated loop, 0 for the PI alone);
:func:`validate_cases` checks one; :func:`controller_for_cases` turns one into
the :class:`paperlib.orientation.controller.LoopController` that
:func:`paperlib.orientation.runners.simulate_cases` and :mod:`paperlib.orientation.stability` use.

Conventions of a case (columns of ``cases``):

``true_delay``
    the plant's delay ``D`` [samples].
``predictor_delay``, ``horizon``
    the controller model's delay ``Dm`` and the steps it compensates (see
    :mod:`paperlib.orientation.controller`); ``horizon`` is ignored when ``scheme`` is ``"none"``.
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
    (:func:`paperlib.signals.gaussian_noise`).
``scheme``
    ``"none"``, ``"predictor"`` or ``"smith"``.

Optional columns: ``disturbance`` [u units, input side, see
:class:`paperlib.orientation.plants.ModelPlant`] from ``disturbance_time`` [s] on, and
``output_step`` [rad] at ``output_step_time`` [s] (both times default to half
the duration). The input weights ``(w1, w2)`` are the plant model's, so the
plant's channel gain is ``theta_gain()`` (2 for eq. 5) and the command limits
of the anti-windup are those of :func:`paperlib.orientation.controller.command_limits_u`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from .. import paper
from ..model import PAPER_MODEL, RobotModel
from ..prediction import default_horizon
from ..robot import DEFAULT_PARAMS
from .controller import LoopController, command_limits_u, scheme_horizon
from .schemes import SCHEMES

__all__ = ["CASE_COLUMNS", "OPTIONAL_COLUMNS", "cases_for_gains", "controller_for_cases",
           "make_cases", "perturbed_model", "perturbed_theta", "random_cases",
           "validate_cases"]

#: Columns every ``cases`` table must have.
CASE_COLUMNS = ("true_delay", "predictor_delay", "horizon", "kp", "ki", "gain_error",
                "pole_error", "noise_std", "seed", "scheme")


#: Optional columns and their defaults (NaN times mean half the duration).
OPTIONAL_COLUMNS = {"disturbance": 0.0, "disturbance_time": np.nan,
                    "output_step": 0.0, "output_step_time": np.nan}


def perturbed_theta(a1: float, a2: float, b1: float, b2: float,
                    gain_error: float | np.ndarray = 0.0, pole_error: float | np.ndarray = 0.0
                    ) -> tuple:
    """The theta line ``(a1, a2, b1, b2)`` of a controller's model with a case's errors.

    Parameters
    ----------
    a1, a2, b1, b2 : float
        The plant's theta line (eq. 4; ``b`` in rad per command unit per sample).
    gain_error : float or numpy.ndarray
        Relative error of both input coefficients (0.1: 10 % too large), per case.
    pole_error : float or numpy.ndarray
        Added to ``a1`` and subtracted from ``a2`` (moves the velocity pole, keeps
        ``a1 + a2``), per case.

    Returns
    -------
    tuple
        ``(a1 + pole_error, a2 - pole_error, b1 (1 + gain_error), b2 (1 + gain_error))``,
        floats or arrays like the errors.
    """
    return a1 + pole_error, a2 - pole_error, b1 * (1.0 + gain_error), b2 * (1.0 + gain_error)


def perturbed_model(model: RobotModel, gain_error: float = 0.0, pole_error: float = 0.0,
                    delay: int | None = None) -> RobotModel:
    """The controller's model of a case: ``model`` with the errors of
    :mod:`~paperlib.studies.whatif`.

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
    coefficients["theta"] = perturbed_theta(*coefficients["theta"], gain_error, pole_error)
    return model.with_changes(coefficients=coefficients,
                              delay=model.delay if delay is None else int(delay))




def make_cases(model: RobotModel = PAPER_MODEL, **columns: Any) -> pd.DataFrame:
    """A ``cases`` table: the given columns broadcast, every other column at its default.

    The one place that knows the defaults of a case: the plant's and the
    predictor's delay are ``model.delay``, ``ki = 0``, a perfect model
    (``gain_error = pole_error = 0``), no noise, ``seed = 0``, ``scheme =
    "none"``, and the horizon follows :func:`scheme_horizon` (``Dm - 1``
    for a compensated loop, 0 for the PI alone) where it is not given or NaN.

    Parameters
    ----------
    model : RobotModel
        Supplies the default delays.
    **columns
        Any of :data:`CASE_COLUMNS` (``kp`` is required), the optional
        columns or further labels: scalars or equal-length sequences.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`CASE_COLUMNS` in order, then the others as given.
    """
    if "kp" not in columns:
        raise ValueError("make_cases needs kp [u per rad] (a scalar or one per case).")
    lengths = {len(np.atleast_1d(v)) for v in columns.values() if np.ndim(v) > 0}
    if len(lengths) > 1:
        raise ValueError(f"the columns of make_cases must be scalars or of one length, got "
                         f"lengths {sorted(lengths)}.")
    n = lengths.pop() if lengths else 1
    d = model.delay
    defaults = dict(true_delay=d, predictor_delay=d, ki=0.0, gain_error=0.0, pole_error=0.0,
                    noise_std=0.0, seed=0, scheme="none")
    table = pd.DataFrame({name: _column(value, n) for name, value in columns.items()})
    for name, value in defaults.items():
        if name not in table.columns:
            table[name] = _column(value, n)
    given = table["horizon"].to_numpy(dtype=float) if "horizon" in table.columns else None
    table["horizon"] = scheme_horizon(table["scheme"].to_numpy(),
                                      table["predictor_delay"].to_numpy(), given)
    return table[[*CASE_COLUMNS, *[c for c in table.columns if c not in CASE_COLUMNS]]]


def _column(value, n):
    if isinstance(value, str) or np.ndim(value) == 0:
        return [value] * n
    return np.asarray(value, dtype=object if isinstance(np.asarray(value).flat[0], str)
                      else None)


def cases_for_gains(gains: pd.DataFrame, seeds: Iterable[int] = (0,), noise_std: float = 0.0,
                    true_delay: int | None = None, model: RobotModel = PAPER_MODEL,
                    **extra: Any) -> pd.DataFrame:
    """Cases for tuned loops (:func:`paperlib.orientation.simulate_cases`): every loop x every seed.

    Parameters
    ----------
    gains : pandas.DataFrame
        One row per loop, indexed by scheme (or with a ``scheme`` column):
        ``kp`` [u per rad], ``ki`` [u per rad per sample] and optionally
        ``horizon`` [samples] (default ``model.delay - 1`` for a compensated
        loop, 0 for ``"none"``), e.g. the ``best`` rows
        of :func:`~paperlib.orientation.tune_pi_simc`.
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
    seeds = np.atleast_1d(seeds).astype(int)
    horizon = table["horizon"] if "horizon" in table.columns else np.nan
    loops = pd.DataFrame({"scheme": table["scheme"].to_numpy(dtype=object),
                          "kp": table["kp"].to_numpy(dtype=float),
                          "ki": table["ki"].to_numpy(dtype=float),
                          "horizon": np.broadcast_to(np.asarray(horizon, dtype=float),
                                                     (len(table),))})
    rows = loops.loc[np.repeat(np.arange(len(loops)), seeds.size)]
    return make_cases(model, true_delay=model.delay if true_delay is None else int(true_delay),
                      horizon=rows["horizon"].to_numpy(), kp=rows["kp"].to_numpy(),
                      ki=rows["ki"].to_numpy(), noise_std=float(noise_std),
                      seed=np.tile(seeds, len(loops)), scheme=rows["scheme"].to_numpy(),
                      **extra)


def random_cases(n: int, seed: int = 0, model: RobotModel = PAPER_MODEL,
                 schemes: Sequence[str] = SCHEMES, delay_spread: int = 2,
                 kp_range: tuple[float, float] = (0.005, 0.2),
                 ki_range: tuple[float, float] = (0.0, 0.004), gain_error: float = 0.2,
                 pole_error: float = 0.1,
                 noise_std: float = DEFAULT_PARAMS.heading_noise_rad) -> pd.DataFrame:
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
        "horizon": default_horizon(predictor_delay),
        "kp": rng.uniform(*kp_range, n),
        "ki": rng.uniform(*ki_range, n),
        "gain_error": rng.uniform(-gain_error, gain_error, n),
        "pole_error": rng.uniform(-pole_error, pole_error, n),
        "noise_std": rng.uniform(0.0, noise_std, n),
        "seed": np.arange(n),
        "scheme": rng.choice(np.asarray(schemes, dtype=object), n),
    })


def validate_cases(cases: pd.DataFrame, duration: float = paper.STEP_DURATION_S) -> pd.DataFrame:
    """Check a ``cases`` table and return a clean copy with the optional columns filled.

    Parameters
    ----------
    cases : pandas.DataFrame
        One row per case, columns :data:`CASE_COLUMNS`; the optional columns
        ``disturbance`` [u], ``disturbance_time`` [s], ``output_step`` [rad] and
        ``output_step_time`` [s] may be left out.
    duration : float
        Length of the step run [s]; missing (NaN) event times default to ``duration / 2``.

    Returns
    -------
    pandas.DataFrame
        A copy with a fresh ``RangeIndex``, the optional columns added (zero
        amplitudes), ``true_delay``, ``predictor_delay``, ``horizon`` and ``seed`` as
        int and ``scheme`` as str.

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
                         f"{list(CASE_COLUMNS)} (see paperlib.orientation.cases.make_cases).")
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
    unknown = sorted(set(schemes) - set(SCHEMES))
    if unknown:
        raise ValueError(f"unknown scheme(s) {unknown}; use one of {list(SCHEMES)}.")
    clean["scheme"] = schemes
    for name in ("true_delay", "predictor_delay", "horizon", "seed"):
        clean[name] = clean[name].astype(int)
    for name in ("disturbance_time", "output_step_time"):
        clean[name] = clean[name].fillna(duration / 2)
    if (clean[["disturbance_time", "output_step_time"]] < 0).any().any():
        raise ValueError("disturbance_time and output_step_time must be >= 0 s.")
    return clean


def controller_for_cases(model: RobotModel, clean: pd.DataFrame
                         ) -> tuple[LoopController, tuple, tuple[float, float]]:
    """The controller of every case and the plant's terms (nominal weights).

    Parameters
    ----------
    model : RobotModel
        The plant; each case's controller model is :func:`perturbed_model` of it.
    clean : pandas.DataFrame
        Cases checked by :func:`validate_cases`.

    Returns
    -------
    controller : paperlib.orientation.controller.LoopController
    plant_terms : tuple of float
        ``(a1, a2, b1, b2)`` of the plant's theta line.
    weights : tuple of float
        ``(w1, w2)`` [command units per u].
    """
    w1, w2 = model.theta_input_weights()
    a1, a2, b1, b2 = (float(v) for v in model.coefficients["theta"])
    ge = clean["gain_error"].to_numpy(float)
    pe = clean["pole_error"].to_numpy(float)
    # perturbed_model() for every case at once, then prediction.channel_terms()'s gain
    m_a1, m_a2, m_b1, m_b2 = perturbed_theta(a1, a2, b1, b2, ge, pe)
    m_gain = m_b1 * w1 + m_b2 * w2
    u_min, u_max = command_limits_u((w1, w2))
    controller = LoopController(
        clean["kp"].to_numpy(float), clean["ki"].to_numpy(float),
        clean["scheme"].to_numpy(), clean["horizon"].to_numpy(),
        a1=m_a1, a2=m_a2, gain=m_gain, delay=clean["predictor_delay"].to_numpy(),
        u_min=u_min, u_max=u_max, n_cases=len(clean))
    return controller, (a1, a2, b1, b2), (w1, w2)

