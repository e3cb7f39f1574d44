"""paperlib: reproduce Pereira, Campos and Aguirre, *Improved control of visually
observed robotic agents based on autoregressive model prediction*.

Modules: ``paper`` (the paper's numbers), ``model`` (eq. 4 and eq. 5),
``robot`` (the simulated robot), ``signals`` (PRBS, steps, counter-based noise),
``identify`` (delay, sampling time, LS/ELS/IV/PEM, validation, model selection),
``rootlocus`` (critical gains, the root loci of Figs. 6-7),
``controller`` (PI, predictor, Smith predictor), ``cases`` (tables of closed
loops), ``loops`` (closed loops on a model or the robot, batches of cases),
``plants`` (the theta plant of many cases, the one-case model plant),
``metrics``, ``stability`` (loop poles, critical gains), ``tuning``,
``experiments`` (studies on the simulated robot, by paper section),
``whatif`` (sweeps beyond the paper), ``datasets``, ``figures`` and ``summary``.
Beyond the paper: ``fleet`` (several robots stepped together), ``fleet_loops`` (many
closed loops on the simulated robot at once, one robot each), ``observer`` (online
predictors: section 5's and an observer), ``position`` (a nonlinear position law),
``path_following`` (its runs and metrics) and ``motion`` (the poses the animations draw).
"""

import numpy as np

from . import paper
from .model import PAPER_MODEL, RobotModel

__version__ = "0.1.0"
__all__ = ["PAPER_MODEL", "RobotModel", "paper", "setup", "versions"]

#: Submodules reachable as attributes after ``import paperlib as pl`` (imported on first use).
SUBMODULES = ("cases", "checks", "controller", "datasets", "experiments",
              "figures", "identify", "loops", "metrics", "model", "paths", "robot",
              "robot_params", "rootlocus",
              "signals", "stability", "summary", "tuning", "whatif",
              "fleet", "fleet_loops", "motion", "observer", "path_following", "plants",
              "position")


def __getattr__(name):
    if name in SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'paperlib' has no attribute {name!r}")

#: Seed every notebook starts from unless its parameters cell says otherwise.
DEFAULT_SEED = 0


def setup(dpi=100):
    """One call at the top of every notebook: figure style and print options.

    In a Jupyter kernel it selects the inline backend, whatever
    ``MPLBACKEND`` says, so a notebook stores the same outputs (figures
    shown in the page) however it is run; it sets the style of
    :mod:`paperlib.figures`, prints numpy arrays and pandas tables rounded to 4 decimals (so stored
    outputs compare exactly under nbval) and returns the default seed.
    """
    import pandas as pd

    from .figures import set_style

    _inline_figures()
    set_style(dpi=dpi)
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    pd.set_option("display.precision", 4)
    pd.set_option("display.width", 100)
    return DEFAULT_SEED


def _inline_figures():
    """Show figures inline when running inside a Jupyter kernel (no-op elsewhere)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is not None and getattr(shell, "kernel", None) is not None:
        shell.run_line_magic("matplotlib", "inline")


def versions():
    """Versions of Python and of the libraries the results depend on, as a dict."""
    import platform
    from importlib.metadata import version

    names = ["numpy", "scipy", "control", "pandas", "matplotlib"]
    return {"python": platform.python_version(), "paperlib": __version__,
            **{n: version(n) for n in names}}
