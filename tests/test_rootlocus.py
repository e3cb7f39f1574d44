"""Critical gains of the root locus against independent computations."""

import math

import control
import numpy as np
import pytest

from paperlib import paper
from paperlib.model import PAPER_MODEL
from paperlib.orientation.rootlocus import (
    critical_poles,
    dead_time_locus,
    delay_free_locus,
    locus_branches,
    locus_gains,
    locus_map,
    monic_theta_tf,
    poles_at_gain,
)
from paperlib.orientation.stability import critical_gain, schur_stable


def brute_force_gain(sys, k_max, n=20001):
    """First gain on a fine grid with a closed-loop pole on or beyond the boundary."""
    num, den = sys.num[0][0], sys.den[0][0]
    for k in np.linspace(k_max / n, k_max, n):
        roots = np.roots(np.polyadd(den, k * num))
        measure = np.abs(roots) - 1 if sys.isdtime() else roots.real
        if measure.max() >= 0:
            return k
    return math.inf


def test_paper_gains_with_and_without_delay():
    assert abs(critical_gain(monic_theta_tf(PAPER_MODEL, extra_delay=1)) - 0.0728) < 1e-4
    no_delay = control.tf([1.0], [1.0, -1.564, 0.564], paper.DT)
    assert abs(critical_gain(no_delay) - 0.436) < 1e-4
    # the single-input theta_tf already holds K = 2: half the locus gain
    k_tf = critical_gain(PAPER_MODEL.theta_tf(extra_delay=1, single_input=True))
    assert abs(k_tf * PAPER_MODEL.theta_gain() - 0.0728) < 1e-4
    assert round(critical_gain(monic_theta_tf(PAPER_MODEL, 1)), 2) == paper.CRITICAL_GAIN_WITH_DELAY


def test_no_delay_gain_is_where_constant_term_reaches_one():
    # K / ((z - 1)(z - p)): complex pair with product p + K, on the circle at K = 1 - p
    for p in (0.2, 0.5, 0.564, 0.9):
        sys = control.tf([1.0], np.poly([1.0, p]), 1.0)
        assert critical_gain(sys) == pytest.approx(1.0 - p, rel=1e-9)


def test_third_order_continuous_routh_hurwitz():
    # K / (s (s+1) (s+2)): s^3 + 3 s^2 + 2 s + K, Routh: K < 3 * 2
    assert critical_gain(control.tf([1], [1, 3, 2, 0])) == pytest.approx(6.0, rel=1e-9)
    # K / ((s+a)(s+b)(s+c)): stable while (a+b+c)(ab+bc+ca) > abc + K
    a, b, c = 1.0, 2.0, 5.0
    expected = (a + b + c) * (a * b + b * c + c * a) - a * b * c
    sys = control.tf([1], np.poly([-a, -b, -c]))
    assert critical_gain(sys) == pytest.approx(expected, rel=1e-9)


def test_second_order_jury():
    # z^2 + a1 z + a0 + K: Jury |a0 + K| < 1 and |a1| < 1 + a0 + K
    sys = control.tf([1.0], [1.0, -0.3, -0.4], 0.1)     # poles 0.8, -0.5
    # a1 = -0.3: the |a0 + K| < 1 limit gives K = 1.4; 1 + a1 + a0 + K > 0 always for K > 0
    assert critical_gain(sys) == pytest.approx(1.4, rel=1e-9)
    # with a zero: K (z + 0.5) / ((z - 0.9)(z - 0.2))
    sys2 = control.tf([1.0, 0.5], np.poly([0.9, 0.2]), 1.0)
    # char z^2 + (K - 1.1) z + 0.18 + 0.5 K: |0.18 + 0.5 K| < 1 -> K < 1.64;
    # 1 - a1 + a0 > 0 -> 2.28 - 0.5 K > 0 -> K < 4.56
    assert critical_gain(sys2) == pytest.approx(1.64, rel=1e-9)


@pytest.mark.parametrize("num, den, dt", [
    ([1.0], np.r_[np.poly([1.0, 0.564]), np.zeros(5)], 1.0),
    ([0.5, 0.1], np.poly([0.95, 0.6 + 0.3j, 0.6 - 0.3j]).real, 1.0),
    ([1.0, 2.0], np.poly([-1.0, -3.0, -0.5, 0.0]), 0),
    ([1.0], np.r_[np.poly([1.0, 0.7]), 0.0, 0.0], 0.027),
])
def test_against_brute_force_scan(num, den, dt):
    sys = control.tf(num, den, dt)
    k = critical_gain(sys)
    k_scan = brute_force_gain(sys, 3 * k)
    assert k_scan == pytest.approx(k, rel=3 / 20001 * 3)
    poles = poles_at_gain(sys, k)
    measure = np.abs(poles) - 1 if sys.isdtime() else poles.real
    assert np.abs(measure).min() < 1e-6             # a pole sits on the boundary
    assert measure.max() < 1e-6                     # none beyond it yet


def test_exact_to_1e6_on_the_paper_locus():
    sys = monic_theta_tf(PAPER_MODEL, 1)
    k = critical_gain(sys)
    for factor, inside in ((1 - 1e-6, True), (1 + 1e-6, False)):
        radius = np.abs(poles_at_gain(sys, k * factor)).max()
        assert (radius < 1) == inside


def test_stable_for_all_gains_is_inf():
    assert critical_gain(control.tf([1], [1, 1])) == math.inf          # K / (s + 1)
    assert critical_gain(control.tf([1, 1], [1, 2, 0])) == math.inf    # (s+1) / (s (s+2))
    assert critical_poles(control.tf([1], [1, 1])).size == 0


def test_statespace_input_matches_tf():
    sys = control.tf([1], [1, 3, 2, 0])
    assert critical_gain(control.ss(sys)) == pytest.approx(6.0, rel=1e-8)


def test_invalid_input():
    with pytest.raises(ValueError, match="SISO"):
        critical_gain(PAPER_MODEL.theta_tf(single_input=False))      # 1 x 2
    with pytest.raises(ValueError, match="TransferFunction"):
        critical_gain([1, 2, 3])
    with pytest.raises(ValueError, match="TransferFunction"):
        critical_gain(control.nlsys(lambda t, x, u, p: -x, inputs=1, outputs=1, states=1))
    with pytest.raises(ValueError, match="finite"):
        poles_at_gain(control.tf([1], [1, 1]), math.inf)


def test_locus_branches_table():
    sys = monic_theta_tf(PAPER_MODEL, 1)
    table = locus_branches(sys)
    assert list(table.columns) == ["gain", "branch", "real", "imag"]
    assert table["branch"].nunique() == 9
    k = table.attrs["critical_gain"]
    at_k = table[np.isclose(table["gain"], k)]
    assert np.hypot(at_k["real"], at_k["imag"]).max() == pytest.approx(1.0, abs=1e-6)


def test_locus_map_marks_the_crossing_and_follows_the_branches():
    result = dead_time_locus(PAPER_MODEL, extra_delay=1)
    assert (result.dead_time, round(result.velocity_pole, 3)) == (7, 0.564)
    assert result.critical_gain == pytest.approx(paper.CRITICAL_GAIN_WITH_DELAY, abs=5e-3)
    assert len(result.crossing_poles) == 2                    # a complex pair on the circle
    np.testing.assert_allclose(np.abs(result.crossing_poles), 1.0, atol=1e-6)
    np.testing.assert_allclose(np.sort_complex(result.poles),
                               np.sort_complex(np.r_[np.zeros(7), 0.564, 1.0]), atol=1e-3)
    # every row is a closed-loop pole of den + K num at its gain
    sys = monic_theta_tf(PAPER_MODEL, 1)
    num, den = sys.num[0][0], sys.den[0][0]
    table = result.to_pandas()
    z = table["real"].to_numpy() + 1j * table["imag"].to_numpy()
    residual = np.abs(np.polyval(den, z) + table["gain"].to_numpy() * np.polyval(num, z))
    assert residual.max() < 1e-8
    # the gains hold the critical gain and start at 0 (the open-loop poles)
    gains = locus_gains(sys)
    assert gains[0] == 0.0 and result.critical_gain in gains
    assert table["gain"].nunique() == len(gains)


def test_delay_free_locus_is_fig7():
    result = delay_free_locus(PAPER_MODEL)
    assert result.dead_time == 0
    assert result.branches["branch"].nunique() == 2
    assert result.critical_gain == pytest.approx(1 - 0.564, abs=1e-3)
    np.testing.assert_allclose(result.crossing_poles.real, 1.564 / 2, atol=1e-3)


def test_locus_map_of_a_continuous_system_crosses_the_imaginary_axis():
    result = locus_map(control.tf([1], [1, 3, 2, 0]))            # K / (s (s+1) (s+2)): K = 6
    assert result.critical_gain == pytest.approx(6.0)
    assert not result.discrete
    np.testing.assert_allclose(np.sort(result.crossing_poles.imag), [-np.sqrt(2), np.sqrt(2)])


def test_schur_stable_against_roots():
    rng = np.random.default_rng(0)
    polys = [np.poly(rng.uniform(-1.3, 1.3, rng.integers(1, 9))) for _ in range(300)]
    width = max(len(p) for p in polys)
    padded = np.array([np.r_[p, np.zeros(width - len(p))] for p in polys])
    expected = [np.all(np.abs(np.roots(p)) < 1) for p in polys]
    assert list(schur_stable(padded)) == expected
    assert schur_stable([1.0, -1.0]) is False           # a root on the circle is not stable
    with pytest.raises(ValueError, match="leading"):
        schur_stable([0.0, 1.0, 0.5])
