"""The studies of section 3.1 that take minutes, stored in ``data/studies/``.

:data:`STUDIES` says with which arguments each table is made:
``python -m paperlib.studies`` regenerates them (``--only
NAME ...`` some of them), ``python -m paperlib.studies --check``
verifies the files and recomputes the first seed (or variant) of each, and
:func:`load_studies` reads them back after checking their checksums.
:func:`stored_or_run` gives the stored table when asked for its stored
arguments and runs the study otherwise (a notebook's parameters may differ).
"""

import argparse
import hashlib
import json
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__, paper
from ..datasets import paths
from ..datasets.records import PRBS_SAMPLES, load
from .identification import open_closed_loop_study
from .monte_carlo import camera_records, estimator_monte_carlo
from .robot_effects import LAG_VARIANTS, amplitude_study, input_lag_study, walls_study
from .sampling_time import sampling_time_records

__all__ = ["STUDIES", "check_studies", "load_studies", "main", "run_study", "stored_or_run",
           "write_studies"]


#: Arguments of the stored studies (``data/studies/``); ``monte_carlo`` is validated on the
#: shipped ``validation_trajectory``.
STUDIES = {
    "monte_carlo": {"seeds": list(range(30)), "methods": ["ls", "els", "pem"],
                    "horizon": paper.PREDICTION_HORIZON},
    "amplitude": {"amplitudes": [3.0, 10.0, 30.0], "seeds": list(range(10)),
                  "methods": ["ls", "els", "pem"], "n": 1200,
                  "noise_free_methods": ["ls", "els", "pem", "oe"]},
    "walls": {"seeds": list(range(20)), "methods": ["els", "pem"], "n": PRBS_SAMPLES},
    "open_closed_loop": {"seeds": list(range(20)), "n": 1000},
    "input_lag": {"n": 1200},
    "sampling_time": {"seeds": list(range(1, 12)), "dt_fast": 0.003},
}
_SIDECAR = "studies.json"
_MODULE = "paperlib.studies.stored"


def _folder(folder):
    return Path(paths.DATA / "studies" if folder is None else folder)


def run_study(name: str, **changes) -> dict[str, pd.DataFrame]:
    """Run one stored study with its arguments of :data:`STUDIES` (``changes`` override them).

    Parameters
    ----------
    name : str
        A key of :data:`STUDIES`; an unknown name raises ValueError.
    **changes
        Arguments of the study function that replace the stored ones (e.g. ``seeds``).

    Returns
    -------
    dict of str to pandas.DataFrame
        The tables the study stores: ``monte_carlo_coefficients`` and
        ``monte_carlo_derived`` for ``"monte_carlo"``, else one table named
        like the study.
    """
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; choose from {list(STUDIES)}.")
    args = {**STUDIES[name], **changes}
    if name == "monte_carlo":
        seeds = args.pop("seeds")
        mc = estimator_monte_carlo(camera_records(seeds), validation=load("validation_trajectory"),
                                   **args)
        return {"monte_carlo_coefficients": mc.coefficients, "monte_carlo_derived": mc.derived}
    if name == "amplitude":
        return {name: amplitude_study(**args)}
    if name == "walls":
        return {name: walls_study(**args)}
    if name == "open_closed_loop":
        return {name: open_closed_loop_study(**args)}
    if name == "sampling_time":
        return {name: sampling_time_records(**args)}
    return {name: input_lag_study(**args).reset_index()}


def _csv_bytes(table):
    # pandas writes the shortest repr of each float, which reads back exactly
    return table.to_csv(index=False, lineterminator="\n").encode("utf-8")


def write_studies(names: Iterable[str] | None = None,
                  folder: str | os.PathLike | None = None) -> Path:
    """Run the stored studies and write their tables and ``studies.json`` (arguments, sha256).

    Parameters
    ----------
    names : iterable of str, optional
        Studies to (re)write (default: all of :data:`STUDIES`); the others'
        entries in the sidecar are kept.
    folder : path-like, optional
        Default ``data/studies/``.

    Returns
    -------
    pathlib.Path
        The sidecar.
    """
    names = list(STUDIES) if names is None else list(names)
    folder = _folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sidecar = folder / _SIDECAR
    meta = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    for name in names:
        for table_name, table in run_study(name).items():
            csv = _csv_bytes(table)
            (folder / f"{table_name}.csv").write_bytes(csv)
            meta[table_name] = {"study": name, "function": f"{_MODULE}.run_study({name!r})",
                                "arguments": STUDIES[name], "rows": len(table),
                                "sha256": hashlib.sha256(csv).hexdigest(),
                                "paperlib_version": __version__, "numpy_version": np.__version__}
    sidecar.write_text(json.dumps(dict(sorted(meta.items())), indent=1) + "\n")
    return sidecar


def load_studies(folder: str | os.PathLike | None = None) -> dict[str, pd.DataFrame]:
    """Read the stored study tables after checking each against its sha256.

    Parameters
    ----------
    folder : path-like, optional
        Default ``data/studies/`` of the package.

    Returns
    -------
    dict of str to pandas.DataFrame
        ``monte_carlo_coefficients``, ``monte_carlo_derived``, ``amplitude``,
        ``walls``, ``open_closed_loop``, ``input_lag`` (index ``variant``),
        ``sampling_time``;
        each table's sidecar entry is in its ``attrs["metadata"]``.
    """
    folder = _folder(folder)
    sidecar = folder / _SIDECAR
    if not sidecar.is_file():
        raise FileNotFoundError(f"{sidecar} is missing; regenerate the tables with "
                                "`python -m paperlib.studies`.")
    out = {}
    for table_name, meta in json.loads(sidecar.read_text()).items():
        path = folder / f"{table_name}.csv"
        data = path.read_bytes() if path.is_file() else b""
        if hashlib.sha256(data).hexdigest() != meta["sha256"]:
            raise ValueError(f"{path.name} is missing or does not match its sha256 in "
                             f"{_SIDECAR}; regenerate it with "
                             "`python -m paperlib.studies`.")
        table = pd.read_csv(path)
        if table_name == "input_lag":
            table = table.set_index("variant")
        table.attrs["metadata"] = meta
        out[table_name] = table
    return out


def check_studies(folder: str | os.PathLike | None = None) -> list[str]:
    """Verify the stored tables: checksums, and the first seed (or variant) recomputed.

    Parameters
    ----------
    folder : path-like, optional
        Default ``data/studies/`` of the package.

    Returns
    -------
    list of str
        The problems found (empty: the stored tables are what the code gives).
    """
    try:
        stored = load_studies(folder)
    except (OSError, ValueError) as error:
        return [str(error)]
    problems = []
    for name, args in STUDIES.items():
        if "seeds" in args:
            first = {"seeds": args["seeds"][:1]}
        else:
            first = {"variants": dict(list(LAG_VARIANTS.items())[:1])}
        for table_name, fresh in run_study(name, **first).items():
            table = stored[table_name]
            table = table.reset_index() if table_name == "input_lag" else table
            fresh = fresh.reset_index(drop=True)
            if "seed" in fresh:
                table = table[table["seed"].isin(fresh["seed"].unique())]
            table = table.head(len(fresh)).reset_index(drop=True)
            # The iterative fits (PEM) stop on their minimum to rounding (the gradient test
            # of fit_pem, then Gauss-Newton steps): records changed by one rounding (4e-16
            # relative noise on x, y, theta) move every column by < 1e-11 relative, so
            # 1e-9 leaves room for another BLAS build. Not the noise-free output-error fits
            # of the amplitude study: their cost (the error of simulating an integrating
            # output) is flat to rounding over ~1e-7 of the x line's a1, which that change
            # of the records moves by up to 9e-8 (and a BLAS build by 1.5e-7): 1e-6 there.
            loose = (fresh["method"].to_numpy() == "noise-free-oe" if "method" in fresh
                     else np.zeros(len(fresh), dtype=bool))
            rtol = np.where(loose, 1e-6, 1e-9)
            for column in fresh.columns:
                a, b = fresh[column].to_numpy(), table[column].to_numpy()
                same = (bool(np.isclose(a.astype(float), b.astype(float), rtol=rtol,
                                        atol=1e-9).all())
                        if np.issubdtype(a.dtype, np.number) else bool((a == b).all()))
                if not same:
                    problems.append(f"{table_name}.csv: column {column!r} differs from a fresh "
                                    "run of its first seed; regenerate the studies.")
    return problems


def stored_or_run(name: str, folder: str | os.PathLike | None = None,
                  **arguments) -> pd.DataFrame:
    """One stored table if ``arguments`` are its stored ones, else a fresh run of the study.

    Parameters
    ----------
    name : str
        A study of :data:`STUDIES` that stores one table (not ``"monte_carlo"``).
    folder : path-like, optional
        Default ``data/studies/``.
    **arguments
        Arguments of the study; the ones not given take their stored values.

    Returns
    -------
    pandas.DataFrame
        ``attrs["stored"]`` is True when it was read from the file.
    """
    if name not in STUDIES or name == "monte_carlo":
        raise ValueError(f"stored_or_run takes a one-table study from "
                         f"{[s for s in STUDIES if s != 'monte_carlo']}, got {name!r}.")
    wanted = {**STUDIES[name], **arguments}
    as_stored = json.loads(json.dumps(wanted)) == json.loads(json.dumps(STUDIES[name]))
    table = load_studies(folder)[name] if as_stored else run_study(name, **arguments)[name]
    table.attrs["stored"] = as_stored
    return table


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: regenerate ``data/studies/`` (default), some studies, or ``--check``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (``--check``, ``--only NAME ...``, ``--out FOLDER``); default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 1 when ``--check`` found problems.
    """
    parser = argparse.ArgumentParser(prog="python -m paperlib.studies",
                                     description="Regenerate or check the stored study tables.")
    parser.add_argument("--check", action="store_true",
                        help="verify checksums and recompute the first seed of each study")
    parser.add_argument("--only", nargs="*", default=None, choices=list(STUDIES),
                        help="studies to regenerate (default: all)")
    parser.add_argument("--out", default=None, help="folder (default: data/studies/)")
    args = parser.parse_args(argv)
    if args.check:
        problems = check_studies(args.out)
        for problem in problems:
            print(problem)
        print("studies OK" if not problems else f"{len(problems)} problem(s)")
        return 1 if problems else 0
    sidecar = write_studies(args.only, args.out)
    print(f"wrote {sidecar.parent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
