"""Execute every notebook in order, write figures/ and figures/summary.md.

    python scripts/reproduce.py              # run all; committed notebooks untouched
    python scripts/reproduce.py --in-place   # run all and store their outputs (make notebooks)
    python scripts/reproduce.py --only 03    # notebooks whose name starts with 03
    python scripts/reproduce.py --jobs 1     # one notebook at a time (default: two at once)

Each notebook runs in its own kernel, so two of them use the two cores of a small
machine; the per-notebook times printed are each notebook's own, the last line the
wall-clock time of the whole run.
"""

import argparse
import os
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import nbformat
from jupyter_client.kernelspec import KernelSpecManager
from nbclient import NotebookClient
from nbconvert.preprocessors import CoalesceStreamsPreprocessor

# no progress bar in a stored or compared notebook, whatever the caller's environment
os.environ["PAPERLIB_PROGRESS"] = "0"

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"


def stored_kernelspec(name="python3"):
    """The kernelspec a notebook stores: the one `make venv` installs, as JupyterLab writes it.

    JupyterLab replaces a stored kernelspec that differs from the kernel it starts
    (e.g. "Python 3" for "Python 3 (ipykernel)") and so marks an untouched notebook
    modified; storing exactly this keeps it clean.
    """
    spec = KernelSpecManager().get_kernel_spec(name)
    return {"display_name": spec.display_name, "language": spec.language, "name": name}


def execute(path, in_place):
    """Run one notebook from a fresh kernel in notebooks/; return seconds taken."""
    nb = nbformat.read(path, as_version=4)
    # record_timing=False: no execution time stamps in the cells' metadata, so re-running an
    # unchanged notebook leaves its file unchanged
    # shutdown_kernel="immediate": every output has arrived when execute() returns, so the
    # kernel is stopped at once instead of waiting half a second for it to exit (as nbval does)
    client = NotebookClient(nb, timeout=300, kernel_name="python3", record_timing=False,
                            shutdown_kernel="immediate",
                            resources={"metadata": {"path": str(NOTEBOOKS)}})
    start = time.perf_counter()
    client.execute()
    seconds = time.perf_counter() - start
    if in_place:
        # one stream output per run of prints: how the kernel happened to flush them does not
        # change the file
        nb, _ = CoalesceStreamsPreprocessor().preprocess(nb, {})
        for cell in nb.cells:
            cell.metadata.pop("execution", None)      # time stamps an earlier run may have left
        nb.metadata.pop("widgets", None)
        nb.metadata.kernelspec = stored_kernelspec()
        nbformat.write(nb, path)
    return seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--in-place", action="store_true",
                        help="store the executed notebooks (refreshes what nbval compares)")
    parser.add_argument("--only", default="", help="run only notebooks starting with this prefix")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="notebooks executed at once, each in its own kernel (default: 2, "
                             "or 1 on a one-core machine)")
    args = parser.parse_args(argv)

    sys.path.insert(0, str(ROOT))
    from paperlib.datasets import summary
    from paperlib.datasets.paths import figures_dir

    paths = sorted(NOTEBOOKS.glob(f"{args.only}*.ipynb"))
    if not paths:
        raise SystemExit(f"no notebook in {NOTEBOOKS.name}/ starts with {args.only!r}")
    if not args.only:      # a full run leaves no stale figure or record behind
        shutil.rmtree(figures_dir() / "summary", ignore_errors=True)
        for old in figures_dir().glob("*.png"):
            old.unlink()
    if args.jobs < 1:
        raise SystemExit(f"--jobs must be at least 1, got {args.jobs}")
    start = time.perf_counter()
    total = 0.0
    # Notebooks are independent (each reads data/ and writes its own figures), so they can
    # run side by side; results are printed in notebook order. The later notebooks are the
    # longer ones, so they start first (the last to finish is then a short one).
    jobs = min(args.jobs, len(paths))
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {path: pool.submit(execute, path, args.in_place) for path in reversed(paths)}
        for path in paths:
            seconds = futures[path].result()
            total += seconds
            print(f"{path.name:45s} {seconds:6.1f} s", flush=True)
    wall = time.perf_counter() - start
    print(f"{'all notebooks, one after the other':45s} {total:6.1f} s")
    print(f"{f'wall-clock, {jobs} at once':45s} {wall:6.1f} s")
    out = summary.write_markdown()
    figures = sorted(p.name for p in figures_dir().glob("*.png"))
    shown = out.relative_to(ROOT) if out.is_relative_to(ROOT) else out   # PAPERLIB_FIGURES
    print(f"wrote {len(figures)} figures and {shown} in {figures_dir().name}/")


if __name__ == "__main__":
    main()
