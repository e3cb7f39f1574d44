"""Speed and accuracy of paperlib.identify.fit_els against numpy lstsq and SysIdentPy.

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

Run: ``.venv/bin/python benchmarks/bench_identify.py``. SysIdentPy is
optional (``benchmarks/requirements.txt``); without it that column is skipped.
"""

import time

import numpy as np

from paperlib.identify import fit_els, line_regressors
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


if __name__ == "__main__":
    main()
