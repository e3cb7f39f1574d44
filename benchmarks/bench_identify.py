"""Speed and accuracy of paperlib.identify.fit_els and fit_pem against numpy, SysIdentPy and SIPPY.

For N = 1e4, 1e5, 1e6 samples of eq. (5) driven by two PRBS (hold 2,
amplitude 10) with a little measurement noise (0.3 px, 0.01 rad, seeded),
it prints:

* the time of ``fit_els`` (10 iterations, noise order 2, all three lines),
  best of a few runs;
* the time of one ``numpy.linalg.lstsq`` of the theta regressors (N x 4),
  and the ratio;
* the time of SysIdentPy's extended least squares on the theta line
  (``BaseEstimator.unbiased_estimator`` with ``LeastSquares``, 10
  iterations) with the structure fixed to the same four regressors plus
  e[k-1], e[k-2], the speed-up per line, and the largest difference between
  the two sets of theta coefficients;
* the recovery error of ``fit_els`` on noiseless data of the same size.

Then, for the prediction-error method:

* the time of ``fit_pem`` (ARMAX, noise order 2, three lines) on the shipped
  3,600-sample PRBS record and on 10^5 samples of eq. (5) seen through the
  camera (0.35 px noise then whole pixels, 0.02 rad);
* on the theta line of three such records (3,600 samples, seeds 0-2), SIPPY's
  ARMAX (``sippy_unipi.system_identification``, orders na = 2, nb = 1 per
  input, nc = 2, delay 8) in its iterative mode (``ILLS``) and its
  optimisation mode (``OPT``, CasADi/IPOPT), beside ``fit_pem``: time and the
  error of theta a1 against eq. (5); the speed-up is per line (``fit_pem``
  fits all three lines, SIPPY the theta line alone).

Run: ``.venv/bin/python benchmarks/bench_identify.py``. SysIdentPy and SIPPY
are optional (``benchmarks/requirements.txt``); without them their columns
are skipped.
"""

import time

import numpy as np

from paperlib.datasets import load
from paperlib.identify import fit_els, fit_pem, line_regressors
from paperlib.model import PAPER_MODEL
from paperlib.signals import prbs

SIZES = (10_000, 100_000, 1_000_000)
ITERATIONS = 10
NOISE_ORDER = 2


def make_data(n, seed=0, noise=True):
    u1 = prbs(n, 10.0, hold=2, seed=2 * seed + 1)
    u2 = prbs(n, 10.0, hold=2, seed=2 * seed + 2)
    data = PAPER_MODEL.simulate(u1, u2)
    if noise:
        rng = np.random.default_rng(seed)
        for column, sigma in (("x", 0.3), ("y", 0.3), ("theta", 0.01)):
            data[column] += sigma * rng.standard_normal(n)
    return data


def best_time(function, repeats):
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def sysidentpy_els():
    """SysIdentPy's ELS on a fixed regressor matrix, or None if it is not installed."""
    try:
        from sysidentpy.basis_function import Polynomial
        from sysidentpy.parameter_estimation import LeastSquares
    except ImportError:
        return None

    class NoiseLags(Polynomial):
        """Degree-1 noise regressors e[k-1..k-q] without SysIdentPy's constant column.

        SysIdentPy builds the lagged residuals as [1, e[k-1], ..., e[k-q]];
        eq. (4) with an MA noise model has no constant, so it is dropped to
        keep the two structures identical.
        """

        def fit(self, data, max_lag=1, ylag=1, xlag=1, model_type="NARMAX",
                predefined_regressors=None):
            return super().fit(data, max_lag, ylag, xlag, model_type,
                               predefined_regressors)[:, 1:]

    def run(phi, target):
        y = target[:, None]
        estimator = LeastSquares()
        theta = estimator.optimize(phi, y)                      # iteration 0: LS
        return estimator.unbiased_estimator(
            phi, y, theta, elag=NOISE_ORDER, max_lag=NOISE_ORDER, estimator=estimator,
            basis_function=NoiseLags(degree=1), uiter=ITERATIONS).ravel()

    return run


def main():
    import warnings

    sysid = sysidentpy_els()
    print(f"fit_els: {ITERATIONS} ELS iterations after LS, noise order {NOISE_ORDER}, "
          "three lines (x, y, theta); times are the best of a few runs [s].")
    if sysid is None:
        print("sysidentpy not installed: its column is skipped "
              "(.venv/bin/pip install --no-deps -r benchmarks/requirements.txt).")
    else:
        print("SysIdentPy: unbiased_estimator (ELS) with LeastSquares on the theta line, "
              f"regressors fixed to theta[k-1], theta[k-2], u1[k-8], u2[k-8] + e[k-1], "
              f"e[k-2], {ITERATIONS} iterations after LS (its constant noise term removed).")
    header = (f"{'N':>9} | {'fit_els 3 lines':>15} | {'per line':>8} | {'lstsq theta':>11} | "
              f"{'ratio':>6} | {'SysIdentPy theta':>16} | {'speed-up/line':>13} | "
              f"{'max|d theta coef|':>17} | {'noiseless err':>13}")
    print(header)
    print("-" * len(header))
    for n in SIZES:
        repeats = 5
        data = make_data(n)
        t_els, model = best_time(lambda d=data: fit_els(d, 8, ITERATIONS, NOISE_ORDER), repeats)
        phi, target, _ = line_regressors(data, "theta", 8)
        t_lstsq, _ = best_time(lambda p=phi, y=target: np.linalg.lstsq(p, y, rcond=None),
                               repeats)
        clean = make_data(n, noise=False)
        recovered = fit_els(clean, 8, ITERATIONS, NOISE_ORDER).coefficients
        error = np.abs((recovered - PAPER_MODEL.coefficients).to_numpy()).max()
        per_line = t_els / 3
        sysid_cols = f"{'-':>16} | {'-':>13} | {'-':>17}"
        if sysid is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t_sys, coef = best_time(lambda p=phi, y=target: sysid(p, y),
                                        1 if n >= 1_000_000 else 3)
            diff = np.abs(coef - model.coefficients["theta"].to_numpy()).max()
            sysid_cols = f"{t_sys:16.3f} | {t_sys / per_line:12.1f}x | {diff:17.2e}"
        print(f"{n:9d} | {t_els:15.3f} | {per_line:8.3f} | {t_lstsq:11.3f} | "
              f"{t_els / t_lstsq:6.2f} | {sysid_cols} | {error:13.2e}")
    print("ratio: fit_els (3 lines x 11 solves) / one lstsq of the N x 4 theta regressors. "
          "speed-up/line: SysIdentPy theta time / (fit_els time / 3). "
          "noiseless err: max |coefficient - eq. (5)| of fit_els on noiseless data.")


def camera_data(n, seed):
    """Eq. (5) through the camera: 0.35 px noise then whole pixels on x, y; 0.02 rad on theta."""
    u1 = prbs(n, 10.0, hold=3, seed=2 * seed + 1)
    u2 = prbs(n, 10.0, hold=3, seed=2 * seed + 2)
    data = PAPER_MODEL.simulate(u1, u2, initial={"x": 240.0, "y": 180.0, "theta": 0.0})
    rng = np.random.default_rng(100 + seed)
    data["x"] = np.round(data["x"] + 0.35 * rng.standard_normal(n))
    data["y"] = np.round(data["y"] + 0.35 * rng.standard_normal(n))
    data["theta"] += 0.02 * rng.standard_normal(n)
    return data


def sippy_armax():
    """SIPPY's ARMAX on the theta line, ``run(data, mode) -> a1``, or None if not installed."""
    try:
        from sippy_unipi import system_identification
    except ImportError:
        return None

    def run(data, mode):
        u = data[["u1", "u2"]].to_numpy().T
        # SIPPY's B = b z^-(1 + delay): its delay 7 is our d = 8; its A = 1 + a1 z^-1 + a2 z^-2
        model = system_identification(data["theta"].to_numpy(), u, "ARMAX",
                                      ARMAX_orders=[[2], [[1, 1]], [2], [[7, 7]]],
                                      ARMAX_mod=mode, tsample=PAPER_MODEL.dt,
                                      max_iterations=200)
        return -model.DENOMINATOR[0][0][1]

    return run


def main_pem():
    import contextlib
    import io
    import warnings

    shipped = load("prbs_identification")
    t_ship, _ = best_time(lambda: fit_pem(shipped), 5)
    big = camera_data(100_000, 0)
    t_big, _ = best_time(lambda: fit_pem(big), 2)
    print()
    print("fit_pem (ARMAX, noise order 2, three lines), best of a few runs:")
    print(f"  shipped PRBS record, {len(shipped)} samples: {t_ship:.3f} s (target < 0.5 s)")
    print(f"  eq. (5) through the camera, {len(big)} samples: {t_big:.3f} s (target < 5 s)")
    sippy = sippy_armax()
    if sippy is None:
        print("sippy-unipi not installed: the SIPPY comparison is skipped "
              "(.venv/bin/pip install --no-deps -r benchmarks/requirements.txt).")
        return
    true_a1 = PAPER_MODEL.coefficients.loc["a1", "theta"]
    header = (f"{'seed':>4} | {'fit_pem 3 lines':>15} | {'|a1 err|':>9} | {'SIPPY ILLS':>10} | "
              f"{'|a1 err|':>9} | {'SIPPY OPT':>9} | {'|a1 err|':>9}")
    print("theta line of eq. (5) through the camera, 3600 samples: time [s] and |theta a1 - 1.564|")
    print(header)
    print("-" * len(header))
    ratios = []
    for seed in range(3):
        data = camera_data(3600, seed)
        t_pem, model = best_time(lambda d=data: fit_pem(d), 3)
        row = [t_pem, abs(model.coefficients.loc["a1", "theta"] - true_a1)]
        for mode in ("ILLS", "OPT"):
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
                warnings.simplefilter("ignore")
                t_sip, a1 = best_time(lambda d=data, m=mode: sippy(d, m), 1)
            row += [t_sip, abs(a1 - true_a1)]
        per_line = row[0] / 3
        ratios.append((row[2] / per_line, row[4] / per_line))
        print(f"{seed:4d} | {row[0]:15.3f} | {row[1]:9.2e} | {row[2]:10.3f} | {row[3]:9.2e} | "
              f"{row[4]:9.3f} | {row[5]:9.2e}")
    ratios = np.array(ratios)
    print(f"speed-up per line (SIPPY theta time / (fit_pem time / 3)): ILLS "
          f"{ratios[:, 0].min():.0f}-{ratios[:, 0].max():.0f}x, OPT "
          f"{ratios[:, 1].min():.0f}-{ratios[:, 1].max():.0f}x (target >= 10x)")


if __name__ == "__main__":
    main()
    main_pem()
