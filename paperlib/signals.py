"""Signals: PRBS (a maximum-length sequence), steps, set-point staircases, scripted manoeuvres, the
autocorrelation and power spectrum of an input, and a counter-based Gaussian noise
generator for batches of closed loops."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import lazy

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = ["InputSpectrum", "gaussian_noise", "input_spectrum", "noise_keys", "noise_pair",
           "piecewise", "prbs", "staircase", "step"]


def prbs(n: int, amplitude: float, hold: int = 1, seed: int = 0) -> np.ndarray:
    """Pseudo-random binary sequence of ``n`` samples with values ``+-amplitude``.

    A maximum-length sequence from :func:`scipy.signal.max_len_seq`, its
    register started from a state drawn with ``seed``, each bit held for
    ``hold`` samples (``hold > 1`` moves the power to lower frequencies).

    Parameters
    ----------
    n : int
        Number of samples.
    amplitude : float
        Level of the signal [command units].
    hold : int
        Samples each bit is held (the clock period of the PRBS, in samples).
    seed : int
        Seed of the register's initial state. All seeds give the *same*
        maximum-length sequence, started at a different point: two seeds give
        circularly shifted copies of one another (their cross-correlation is 1
        at one lag and about ``-1/period`` elsewhere), not independent signals.
        Check the shift before using two of them as "independent" inputs.

    Returns
    -------
    numpy.ndarray
        Float array of length ``n``.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive number of samples, got {n!r}.")
    if int(hold) != hold or hold < 1:
        raise ValueError(f"hold must be a whole number of samples >= 1, got {hold!r}.")
    n, hold = int(n), int(hold)
    bits_needed = -(-n // hold)
    # the shortest register whose period covers the record without repeating
    nbits = max(4, int(np.ceil(np.log2(bits_needed + 1))))
    rng = np.random.default_rng(seed)
    state = rng.integers(0, 2, nbits)
    if not state.any():
        state[0] = 1          # the all-zero state is the one the register cannot leave
    signal = lazy.scipy_signal()

    bits, _ = signal.max_len_seq(nbits, state=state, length=bits_needed)
    return amplitude * (2.0 * np.repeat(bits, hold)[:n] - 1.0)


def step(n: int, amplitude: float, start: int = 0) -> np.ndarray:
    """A step: 0 before sample ``start``, ``amplitude`` from it on (``n`` samples).

    Parameters
    ----------
    n : int
        Number of samples.
    amplitude : float
        Level after the step [command units].
    start : int
        First sample at the new level, in ``0..n-1`` [samples].

    Returns
    -------
    numpy.ndarray
        Float array of length ``n``.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive number of samples, got {n!r}.")
    if not 0 <= start < n:
        raise ValueError(f"start must lie in 0..{n - 1}, got {start!r}.")
    u = np.zeros(int(n))
    u[int(start):] = amplitude
    return u



@dataclass(frozen=True)
class InputSpectrum:
    """An input with its normalised autocorrelation and power spectrum (:func:`input_spectrum`).

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s].
    u : numpy.ndarray
        The input [command units].
    lag : numpy.ndarray
        Lags of the autocorrelation [s].
    autocorrelation : numpy.ndarray
        Autocorrelation of the mean-removed input, 1 at lag 0.
    frequency : numpy.ndarray
        Frequencies of the spectrum [Hz], above 0.
    power_db : numpy.ndarray
        One-sided periodogram [dB re its largest value].
    """

    t: np.ndarray
    u: np.ndarray
    lag: np.ndarray
    autocorrelation: np.ndarray
    frequency: np.ndarray
    power_db: np.ndarray


def input_spectrum(u: ArrayLike, dt: float, max_lag: int = 40) -> InputSpectrum:
    """Normalised autocorrelation and periodogram of an input (why a PRBS excites, a step not).

    Parameters
    ----------
    u : array_like
        The input [command units], at least ``max_lag + 2`` samples, not constant.
    dt : float
        Sampling time [s].
    max_lag : int
        Largest lag of the autocorrelation [samples].

    Returns
    -------
    InputSpectrum
    """
    x = np.asarray(u, dtype=float)
    if x.ndim != 1 or len(x) < max_lag + 2 or not np.isfinite(x).all():
        raise ValueError(f"u must be a finite 1-D signal of at least max_lag + 2 = {max_lag + 2} "
                         "samples.")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive sampling time in seconds, got {dt!r}.")
    c = x - x.mean()
    if not c.any():
        raise ValueError("u is constant: its autocorrelation is undefined; pass a varying input.")
    signal = lazy.scipy_signal()

    r = signal.correlate(c, c, mode="full", method="fft")[len(c) - 1:len(c) + max_lag]
    f, p = signal.periodogram(x, fs=1 / dt, detrend="constant")
    db = 10 * np.log10(np.maximum(p[1:], 1e-300) / p[1:].max())
    return InputSpectrum(np.arange(len(x)) * dt, x, np.arange(max_lag + 1) * dt, r / r[0],
                         f[1:], db)

def piecewise(segments: Sequence[tuple[float, float, float]],
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Commands held constant over segments, for scripted manoeuvres.

    Parameters
    ----------
    segments : sequence of (duration, u1, u2)
        Duration [s] and the two commands [command units] of each segment.
    dt : float
        Sampling time [s].

    Returns
    -------
    u1, u2 : numpy.ndarray
    """
    if dt <= 0:
        raise ValueError(f"dt must be a positive sampling time in seconds, got {dt!r}.")
    counts = [int(round(duration / dt)) for duration, _, _ in segments]
    if not segments or min(counts) < 1:
        raise ValueError("every segment must last at least one sample; "
                         "give durations in seconds, each >= dt.")
    u1 = np.repeat([float(s[1]) for s in segments], counts)
    u2 = np.repeat([float(s[2]) for s in segments], counts)
    return u1, u2


def staircase(times: Sequence[float], levels: Sequence[float], n: int, dt: float,
              start: float = 0.0) -> np.ndarray:
    """A set-point that takes ``levels[i]`` from ``times[i]`` on (steps, square waves).

    Parameters
    ----------
    times : sequence of float
        Times of the steps [s], increasing.
    levels : sequence of float
        The value from each time on [the signal's units, e.g. rad].
    n : int
        Number of samples.
    dt : float
        Sampling time [s].
    start : float
        The value before the first time.

    Returns
    -------
    numpy.ndarray
        ``(n,)``: sample ``k`` (time ``k dt``) holds the level of the last time
        ``<= k dt``.

    Examples
    --------
    A square wave between 0 and 1 rad, 5 s at each level, 40 s at 27 ms:

    >>> r = staircase(range(5, 40, 5), [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0], 1481, 0.027)
    """
    times = np.asarray(times, dtype=float)
    levels = np.asarray(levels, dtype=float)
    if times.ndim != 1 or times.shape != levels.shape:
        raise ValueError(f"times and levels must be 1-D and of one length, got shapes "
                         f"{times.shape} and {levels.shape}.")
    if not (np.isfinite(times).all() and np.isfinite(levels).all() and np.isfinite(start)):
        raise ValueError("times, levels and start must be finite.")
    if (np.diff(times) <= 0).any():
        raise ValueError("times must increase.")
    if not (np.isfinite(dt) and dt > 0) or isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"need n >= 1 samples and dt > 0 s, got n={n!r}, dt={dt!r}.")
    t = np.arange(int(n)) * float(dt)
    # a step at a sample time counts from that sample (the tolerance absorbs k dt rounding)
    which = np.searchsorted(times, t + 1e-9 * float(dt), side="right")
    return np.concatenate([[float(start)], levels])[which]


# ----------------------------------------------------------------- counter-based noise
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


_MIX1 = np.uint64(0xBF58476D1CE4E5B9)


_MIX2 = np.uint64(0x94D049BB133111EB)


def _splitmix(x):
    """The splitmix64 finaliser on uint64 arrays (wraps modulo 2^64)."""
    x = x ^ (x >> np.uint64(30))
    x = x * _MIX1
    x = x ^ (x >> np.uint64(27))
    x = x * _MIX2
    return x ^ (x >> np.uint64(31))


def _check_seeds(seeds):
    seeds = np.atleast_1d(np.asarray(seeds))
    if not np.issubdtype(seeds.dtype, np.integer) or (seeds < 0).any():
        raise ValueError("seeds must be non-negative integers; use e.g. np.arange(n) as seeds.")
    return seeds


def noise_keys(seeds: ArrayLike) -> np.ndarray:
    """Per-seed keys of :func:`gaussian_noise` (computed once per batch).

    Parameters
    ----------
    seeds : int or array_like of int
        Non-negative seeds, one per case.

    Returns
    -------
    numpy.ndarray
        uint64 keys, shape of ``np.atleast_1d(seeds)``.
    """
    return _splitmix(_check_seeds(seeds).astype(np.uint64) * _GOLDEN + np.uint64(1))


def noise_pair(keys: np.ndarray, pair: int) -> tuple[np.ndarray, np.ndarray]:
    """Draws ``2 pair`` and ``2 pair + 1`` of every key: both outputs of one Box-Muller step.

    One splitmix64 output per pair; its two 32-bit halves are the two uniforms
    (the normal's tails are cut at 6.7 standard deviations).

    Parameters
    ----------
    keys : numpy.ndarray
        uint64 keys from :func:`noise_keys`.
    pair : int
        Pair index ``j = k // 2`` (>= 0).

    Returns
    -------
    z0, z1 : numpy.ndarray
        Standard normal draws ``2 pair`` and ``2 pair + 1``, shape of ``keys``.
    """
    bits = _splitmix(keys + np.array([int(pair) + 1], dtype=np.uint64) * _GOLDEN)
    scale = 2.0 ** -32
    v1 = ((bits >> np.uint64(32)).astype(float) + 0.5) * scale            # in (0, 1)
    # the angle in single precision: its cos and sin are ten times cheaper, and
    # 7 significant digits are plenty for noise
    v2 = (bits & np.uint64(0xFFFFFFFF)).astype(np.float32) * np.float32(2.0 * np.pi * scale)
    radius = np.sqrt(-2.0 * np.log(v1))
    return radius * np.cos(v2).astype(float), radius * np.sin(v2).astype(float)


def gaussian_noise(seeds: ArrayLike, k: int) -> np.ndarray:
    """Standard normal draws indexed by (seed, sample), vectorised over seeds.

    numpy's generators draw a stream per seed, so a batch with one seed per
    case would need a loop over cases; this counter-based generator (splitmix64
    of seed and pair index ``j = k // 2``, then Box-Muller: samples ``2j`` and
    ``2j + 1`` are its two outputs) gives draw ``k`` of every seed at once,
    and the same value whether one case or ten thousand are run.

    Parameters
    ----------
    seeds : int or array_like of int
        Non-negative seeds, one per case.
    k : int
        Sample index (>= 0).

    Returns
    -------
    numpy.ndarray
        Shape of ``np.atleast_1d(seeds)``, float.
    """
    if int(k) != k or k < 0:
        raise ValueError(f"k must be a sample index >= 0, got {k!r}.")
    return noise_pair(noise_keys(seeds), int(k) // 2)[int(k) % 2]

