"""Speed and agreement of paperlib.identify.fit_rls against padasip's FilterRLS.

On the shipped 3,600-sample PRBS record (``prbs_identification``), it prints:

* the time of ``fit_rls`` (forgetting 1, all three lines of eq. 4 in one batched
  recursion, regressors and result tables included) and of its kernel
  ``rls_recursion`` alone (on synthetic regressors of the same shape), best of a
  few runs;
* the time of ``padasip.filters.FilterRLS`` (``mu = 1``, i.e. no forgetting) on the
  theta line alone, with the same regressors (``line_regressors``) and the same
  prior (``theta0 = 0``, ``P0 = I / eps``), and the speed-up *per line*
  (padasip's time for one line over a third of ``fit_rls``'s time for three);
* the largest difference between the two final theta estimates and between the
  two trajectories (padasip runs in the original basis, ``fit_rls`` in the
  velocity basis, so they differ by rounding only); for a weak prior
  (``P0 = 1e6 I``) too, where the early trajectory is ill conditioned in the
  original basis;
* the largest difference between the final RLS (default prior) and ``fit_ls``.

Run: ``.venv/bin/python benchmarks/bench_rls.py``. padasip is optional
(``benchmarks/requirements.txt``); without it its rows are skipped.
"""

import importlib.metadata
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_identify  # noqa: E402  (its timer, one in the benchmarks)

from paperlib.datasets import load  # noqa: E402
from paperlib.identify import fit_ls, fit_rls, line_regressors  # noqa: E402
from paperlib.identify.recursive import rls_recursion  # noqa: E402

REPEATS = 7


def best_time(function, repeats=REPEATS):
    """Best of ``repeats`` calls [s] and the last result (``bench_identify.best_time``)."""
    return bench_identify.best_time(function, repeats)


def kernel_inputs(n_lines, n):
    rng = np.random.default_rng(0)
    psi = rng.standard_normal((n, n_lines, 4))
    target = psi @ np.array([0.5, -0.2, 0.1, 0.05]) + 0.01 * rng.standard_normal((n, n_lines))
    return psi, target, np.zeros((n_lines, 4)), np.broadcast_to(1e4 * np.eye(4), (n_lines, 4, 4))


def main():
    data = load("prbs_identification")
    n = len(data)
    t_fit, fit = best_time(lambda: fit_rls(data))
    psi, target, theta0, p0 = kernel_inputs(3, n - 8)
    t_kernel, _ = best_time(lambda: rls_recursion(psi.copy(), target, theta0, p0,
                                                  track_trace=False))
    ls = fit_ls(data)
    gap = (fit.coefficients - ls.coefficients).abs().to_numpy().max()
    print(f"PRBS record: {n} samples, three lines (x, y, theta), forgetting 1")
    print(f"  fit_rls (whole fit)          {t_fit * 1e3:8.1f} ms   "
          f"({t_fit / 3 * 1e3:.1f} ms per line)")
    print(f"  rls_recursion (kernel only)  {t_kernel * 1e3:8.1f} ms")
    print(f"  max |RLS - fit_ls| (default prior, 12 coefficients): {gap:.2e}")
    try:
        import padasip
    except ImportError:
        print("  padasip not installed (pip install --no-deps -r benchmarks/requirements.txt): "
              "comparison skipped")
        return
    phi, y, _ = line_regressors(data, "theta")

    def run_padasip(eps):
        rls = padasip.filters.FilterRLS(4, mu=1.0, eps=eps, w="zeros")
        _, errors, history = rls.run(y, phi)
        return rls.w.copy(), history, errors

    t_pad, (w_pad, hist_pad, _) = best_time(lambda: run_padasip(1e-2))
    version = importlib.metadata.version("padasip")
    print(f"  padasip {version} FilterRLS, theta line only {t_pad * 1e3:8.1f} ms per line")
    print(f"  speed-up per line (padasip / (fit_rls / 3)):        {t_pad / (t_fit / 3):.1f}x")
    print(f"  speed-up per line, kernel (padasip / (kernel / 3)): {t_pad / (t_kernel / 3):.1f}x")
    for eps in (1e-2, 1e-6):
        w_pad, hist_pad, e_pad = run_padasip(eps)
        ours = fit_rls(data, initial_covariance=1.0 / eps)
        final = np.abs(ours.coefficients["theta"].to_numpy() - w_pad).max()
        # padasip's history row k is the estimate before sample k: ours of row k - 1
        traj = np.abs(ours.trajectory["theta"].to_numpy()[:-1] - hist_pad[1:]).max()
        print(f"  P0 = {1 / eps:g} I: max |theta coefficients, fit_rls - padasip| final "
              f"{final:.2e}, whole trajectory {traj:.2e}")


if __name__ == "__main__":
    main()
