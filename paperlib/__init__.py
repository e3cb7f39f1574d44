"""paperlib: reproduce Pereira, Campos and Aguirre, *Improved control of visually
observed robotic agents based on autoregressive model prediction*.

The folders follow the paper's story:

- ``paper`` (the paper's numbers), ``model`` (eq. 4 and eq. 5), ``signals`` (PRBS,
  steps, counter-based noise): the few modules at the top;
- ``robot`` (section 2: the simulated robot and its fleet twin);
- ``identify`` (section 3: delay, sampling time, LS/ELS/IV/PEM, validation,
  structure selection);
- ``prediction`` (section 5: the recursive d-step predictor, the Kalman filter);
- ``orientation`` (sections 4-6: the PI loop with and without compensation, its
  plants, cases, runners, metrics, stability, root loci and tuning);
- ``position`` (beyond the paper: the go-to-goal law, its runs, the animations' motion);
- ``studies`` (experiments on the simulated robot and sweeps of the linear model, by
  paper section);
- ``figures`` (one function per figure) and ``datasets`` (the schema, the shipped
  records, paths and the paper-vs-ours summary).
"""

from __future__ import annotations

__version__ = "0.1.0"

from typing import TYPE_CHECKING  # noqa: E402

import numpy as np  # noqa: E402

from . import paper  # noqa: E402
from .model import PAPER_MODEL, RobotModel  # noqa: E402

if TYPE_CHECKING:
    from types import ModuleType

__all__ = ["PAPER_MODEL", "RobotModel", "paper", "setup", "versions"]

#: Submodules reachable as attributes after ``import paperlib as pl`` (imported on first use).
SUBMODULES = ("datasets", "figures", "identify", "model", "orientation", "paper",
              "position", "prediction", "robot", "signals", "studies")


def __getattr__(name: str) -> ModuleType:
    if name in SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'paperlib' has no attribute {name!r}")

#: Seed every notebook starts from unless its parameters cell says otherwise.
DEFAULT_SEED = 0


def setup(dpi: float = 100) -> int:
    """One call at the top of every notebook: figure style and print options.

    In a Jupyter kernel it selects the inline backend, whatever
    ``MPLBACKEND`` says, so a notebook stores the same outputs (figures
    shown in the page) however it is run; it sets the style of
    :mod:`paperlib.figures`, prints numpy arrays and pandas tables rounded to 4 decimals (so stored
    outputs compare exactly under nbval) and returns the default seed.

    Parameters
    ----------
    dpi : float
        Resolution of the figures shown in the notebook [dots per inch].

    Returns
    -------
    int
        :data:`DEFAULT_SEED`.
    """
    import pandas as pd

    from .figures import set_style

    _inline_figures()
    set_style(dpi=dpi)
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    pd.set_option("display.precision", 4)
    pd.set_option("display.width", 100)
    return DEFAULT_SEED


def _inline_figures() -> None:
    """Show figures inline when running inside a Jupyter kernel (no-op elsewhere)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is not None and getattr(shell, "kernel", None) is not None:
        shell.run_line_magic("matplotlib", "inline")


def versions() -> dict[str, str]:
    """Versions of Python and of the libraries the results depend on, as a dict.

    Returns
    -------
    dict of str to str
        ``name -> version`` for python, paperlib, numpy, scipy, control, pandas and
        matplotlib.
    """
    import platform
    from importlib.metadata import version

    names = ["numpy", "scipy", "control", "pandas", "matplotlib"]
    return {"python": platform.python_version(), "paperlib": __version__,
            **{n: version(n) for n in names}}
