"""Tests of paperlib.signals: PRBS and step."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from paperlib import signals
from paperlib.signals import prbs, step


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 3000), amplitude=st.floats(0.5, 60), hold=st.integers(1, 10),
       seed=st.integers(0, 2**31))
def test_prbs_values_and_hold(n, amplitude, hold, seed):
    u = prbs(n, amplitude, hold=hold, seed=seed)
    assert u.shape == (n,) and u.dtype == float
    assert set(np.unique(u)) <= {-amplitude, amplitude}
    blocks = np.pad(u, (0, -n % hold), constant_values=np.nan).reshape(-1, hold)
    for block in blocks:
        values = block[~np.isnan(block)]
        assert (values == values[0]).all()
    np.testing.assert_array_equal(u, prbs(n, amplitude, hold=hold, seed=seed))


def test_prbs_seeds_differ():
    assert not np.array_equal(prbs(500, 1, seed=1), prbs(500, 1, seed=2))


def test_prbs_hold_one_is_near_white_with_near_zero_mean():
    n = 4095
    u = prbs(n, 10.0, hold=1, seed=3)
    assert abs(u.mean()) < 0.05 * 10
    v = u - u.mean()
    r = np.correlate(v, v, mode="full")[n - 1:] / (v @ v)
    assert np.max(np.abs(r[1:50])) < 4 / np.sqrt(n)
    both = 2 ** 12 - 1                                # a whole period of the 12-bit register
    assert abs(prbs(both, 1.0, seed=5).sum()) == 1.0


def test_prbs_hold_moves_power_to_low_frequencies():
    u = prbs(4000, 1.0, hold=5, seed=0)
    v = u - u.mean()
    r1 = (v[1:] @ v[:-1]) / (v @ v)
    assert r1 > 0.6                                   # 4/5 for a hold of 5


def test_prbs_bad_arguments():
    with pytest.raises(ValueError, match="positive number of samples"):
        prbs(0, 1.0)
    with pytest.raises(ValueError, match="hold must be a whole number"):
        prbs(10, 1.0, hold=0)
    with pytest.raises(ValueError, match="hold must be"):
        prbs(10, 1.0, hold=1.5)


def test_step():
    u = step(10, 3.0, start=4)
    np.testing.assert_array_equal(u, [0, 0, 0, 0, 3, 3, 3, 3, 3, 3])
    np.testing.assert_array_equal(step(3, -1.0), [-1, -1, -1])
    with pytest.raises(ValueError, match="start must lie in 0..9"):
        step(10, 1.0, start=10)
    with pytest.raises(ValueError, match="positive number of samples"):
        step(0, 1.0)


def test_input_spectrum_tells_a_prbs_from_a_step():
    dt = 0.027
    held = signals.input_spectrum(signals.prbs(4096, 10.0, hold=3, seed=0), dt, max_lag=20)
    step = signals.input_spectrum(signals.step(4096, 10.0, start=2048), dt, max_lag=20)
    assert held.autocorrelation[0] == step.autocorrelation[0] == 1.0
    # a bit held h samples: the autocorrelation falls linearly to about 0 at lag h
    np.testing.assert_allclose(held.autocorrelation[1:3], [2 / 3, 1 / 3], atol=0.05)
    assert np.abs(held.autocorrelation[3:]).max() < 0.05
    assert step.autocorrelation.min() > 0.9            # a step stays correlated with itself
    np.testing.assert_allclose(held.lag[[0, -1]], [0.0, 20 * dt])
    assert held.power_db.max() == 0.0 and (held.frequency > 0).all()


def test_input_spectrum_refuses_what_it_cannot_analyse():
    with pytest.raises(ValueError, match="constant"):
        signals.input_spectrum(np.ones(100), 0.027)
    with pytest.raises(ValueError, match="at least"):
        signals.input_spectrum(np.arange(10.0), 0.027)
    with pytest.raises(ValueError, match="dt"):
        signals.input_spectrum(np.arange(100.0), 0.0)
