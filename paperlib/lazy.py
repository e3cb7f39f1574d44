"""The slow libraries, imported on first use, in one place.

``import paperlib`` and every notebook's setup cell take a fraction of a second
because scipy.signal, scipy.stats, scipy.optimize and python-control are not
imported until a function needs one (each costs one to three seconds).
A module calls, say, ``lazy.scipy_signal().lfilter(...)`` where it needs it;
``tests/test_lazy_imports.py`` checks that importing the package loads none of them.
"""

from importlib import import_module
from types import ModuleType

__all__ = ["python_control", "scipy_linalg", "scipy_optimize", "scipy_signal", "scipy_stats"]


def scipy_signal() -> ModuleType:
    """:mod:`scipy.signal` (filters, spectra, ``max_len_seq``).

    Returns
    -------
    types.ModuleType
        The imported :mod:`scipy.signal` module (cached by Python after the first call).
    """
    return import_module("scipy.signal")


def scipy_stats() -> ModuleType:
    """:mod:`scipy.stats` (the chi-squared law of the Ljung-Box test).

    Returns
    -------
    types.ModuleType
        The imported :mod:`scipy.stats` module (cached by Python after the first call).
    """
    return import_module("scipy.stats")


def scipy_optimize() -> ModuleType:
    """:mod:`scipy.optimize` (``least_squares`` of PEM, ``brentq``).

    Returns
    -------
    types.ModuleType
        The imported :mod:`scipy.optimize` module (cached by Python after the first call).
    """
    return import_module("scipy.optimize")


def scipy_linalg() -> ModuleType:
    """:mod:`scipy.linalg` (Riccati and Lyapunov equations).

    Returns
    -------
    types.ModuleType
        The imported :mod:`scipy.linalg` module (cached by Python after the first call).
    """
    return import_module("scipy.linalg")


def python_control() -> ModuleType:
    """The python-control package, :mod:`control` (transfer functions, root loci).

    Returns
    -------
    types.ModuleType
        The imported :mod:`control` module (cached by Python after the first call).
    """
    return import_module("control")
