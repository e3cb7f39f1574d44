"""Excitation signals: PRBS (a maximum-length sequence) and steps."""

import numpy as np
from scipy import signal


def prbs(n, amplitude, hold=1, seed=0):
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
        Seed of the register's initial state (two seeds give two different,
        equally white, sequences).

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
    bits, _ = signal.max_len_seq(nbits, state=state, length=bits_needed)
    return amplitude * (2.0 * np.repeat(bits, hold)[:n] - 1.0)


def step(n, amplitude, start=0):
    """A step: 0 before sample ``start``, ``amplitude`` from it on (``n`` samples)."""
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive number of samples, got {n!r}.")
    if not 0 <= start < n:
        raise ValueError(f"start must lie in 0..{n - 1}, got {start!r}.")
    u = np.zeros(int(n))
    u[int(start):] = amplitude
    return u


def piecewise(segments, dt):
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
