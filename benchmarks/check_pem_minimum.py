"""Does ``fit_pem`` stop at the minimum of its cost? A tight restart of every fit says.

For each fit of :func:`paperlib.identify.fit_pem` (ARMAX, noise order 2, and
output error) on

* ``shipped``: the shipped PRBS record (``load("prbs_identification")``);
* ``monte_carlo``: the 30 camera records of the estimator Monte Carlo
  (``paperlib.studies.camera_records(seeds=range(30))``, the arguments of
  ``STUDIES["monte_carlo"]``, fitted with the reference's delay);
* ``walls_free`` and ``walls_walled``: the 20 records of the walls study
  (``STUDIES["walls"]``: each seed's PRBS run without and with walls, then
  the camera, as in :func:`paperlib.studies.robot_effects.walls_study`);

every line is restarted from the fitted coefficients with
:func:`scipy.optimize.least_squares` (``trf``, ``xtol = ftol = gtol = 1e-15``,
the module's analytic Jacobian). The restart's residual is the prediction
error with ``C`` as it is when every root of ``C`` is strictly inside the
unit circle and ``inf`` otherwise (``trf`` then shrinks its step), so it
searches the stable noise models only and owes nothing to the fold that
root reflection puts in the cost.

Printed per set and noise model: the fits (lines), how many of them ``fit_pem``
says converged, the largest relative cost decrease of the restart (target
< 1e-6), the largest scaled gradient ``||J^T e||_inf / cost`` at the fit, the
largest Gauss-Newton decrement (the relative decrease one Gauss-Newton step
predicts, the test of ``fit_pem``) and the most polishing restarts
``fit_pem`` made. Deterministic (seeded records), rounded numbers.

Run: ``.venv/bin/python benchmarks/check_pem_minimum.py`` (about two
minutes; ``--quick`` for the shipped record only).
"""

import argparse
import sys

import numpy as np
from scipy.optimize import least_squares

from paperlib import paper
from paperlib.datasets import load
from paperlib.identify import fit_pem, line_regressors
from paperlib.identify.common import NA, prepare_fit
from paperlib.identify.pem import _ArmaxLine, _OutputErrorLine
from paperlib.model import OUTPUTS
from paperlib.studies import camera_records
from paperlib.studies.records import camera_view, noise_free_record
from paperlib.studies.stored import STUDIES

NOISE_ORDER = 2


def _stable_only(prob):
    """The residual of ``prob`` where ``C`` is strictly stable, ``inf`` elsewhere."""
    def residual(x):
        if prob.q and np.any(np.abs(np.roots(np.r_[1.0, x[prob.p:]])) >= 1.0):
            return np.full(len(prob.target), np.inf)
        return prob.residual(x)
    return residual


def check_fit(data, model, noise):
    """Per line: cost, relative decrease of a tight restart, scaled gradient, decrement."""
    q = NOISE_ORDER if noise == "armax" else 0
    clean, delay, _ = prepare_fit(data, model.delay, NA + 2 + q)
    out = []
    for line in OUTPUTS:
        phi, target, _ = line_regressors(clean, line, delay, validated=True)
        prob = (_ArmaxLine if q else _OutputErrorLine)(phi, target, q)
        c = model.noise[line].to_numpy() if q else np.zeros(0)
        x = prob.start(model.coefficients[line].to_numpy(), c)
        e, jac = prob.residual(x), prob.jacobian(x)
        cost = 0.5 * float(e @ e)
        g = jac.T @ e
        decrement = float(g @ np.linalg.lstsq(jac, e, rcond=None)[0]) / (2.0 * cost)
        sol = least_squares(_stable_only(prob), x, jac=prob.jacobian, method="trf",
                            x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
        out.append({"cost": cost, "decrease": max(cost - sol.cost, 0.0) / cost,
                    "scaled_gradient": float(np.abs(g).max()) / cost,
                    "decrement": max(decrement, 0.0),
                    "root": float(np.abs(np.roots(np.r_[1.0, c])).max()) if q else np.nan})
    return out


def records(name):
    if name == "shipped":
        yield paper.DELAY, load("prbs_identification")
    elif name == "monte_carlo":
        reference, labelled = camera_records(STUDIES["monte_carlo"]["seeds"])
        for _, data in labelled:
            yield reference.delay, data
    else:
        walls = name == "walls_walled"
        for seed in STUDIES["walls"]["seeds"]:
            record = noise_free_record(None, seed=seed, n=STUDIES["walls"]["n"], walls=walls)
            yield paper.DELAY, camera_view(record, seed)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the shipped record only")
    args = parser.parse_args(argv)
    sets = ["shipped"] if args.quick else ["shipped", "monte_carlo", "walls_free", "walls_walled"]
    header = (f"{'set':<13}{'noise':<6}{'fits':>5}{'conv':>5}{'max rel decrease':>18}"
              f"{'max |g|/cost':>14}{'max GN decr.':>14}{'max root C':>12}{'restarts':>9}")
    print(header)
    print("-" * len(header))
    for name in sets:
        fits = {"armax": [], "oe": []}
        converged = {"armax": 0, "oe": 0}
        restarts = {"armax": 0, "oe": 0}
        for delay, data in records(name):
            for noise in fits:
                model = fit_pem(data, delay=delay, noise=noise, noise_order=NOISE_ORDER)
                converged[noise] += sum(model.info["converged"].values())
                restarts[noise] = max(restarts[noise],
                                      max(model.info.get("restarts", {"-": 0}).values()))
                fits[noise] += check_fit(data, model, noise)
        for noise, rows in fits.items():
            def worst(key, rows=rows):
                return max(r[key] for r in rows)
            root = f"{worst('root'):12.4f}" if noise == "armax" else f"{'-':>12}"
            print(f"{name:<13}{noise:<6}{len(rows):>5}{converged[noise]:>5}"
                  f"{worst('decrease'):18.1e}{worst('scaled_gradient'):14.1e}"
                  f"{worst('decrement'):14.1e}{root}{restarts[noise]:>9}")
    print("fits: lines fitted (three per record); conv: lines fit_pem calls converged.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
