"""Style and saving shared by all figures."""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING

import matplotlib as mpl

from ..datasets.paths import figures_dir

if TYPE_CHECKING:
    from pathlib import Path

    from matplotlib.figure import Figure

__all__ = ["AXIS_LABELS", "FigureFile", "SAVE_DPI", "SCHEME_STYLE", "save", "scheme_style",
           "set_style"]

#: Axis label of each output of the data schema, with its unit.
AXIS_LABELS = {"x": "x [px]", "y": "y [px]", "theta": r"$\theta$ [rad]"}
#: Resolution of the PNG files written to figures/.
SAVE_DPI = 120

#: How every figure draws each compensation scheme (:mod:`paperlib.orientation.schemes`):
#: ``marker`` and ``color`` (the paper's Fig. 10: triangles without compensation, circles
#: with the predictor of eq. 5; squares for the Smith predictor), ``legend`` (the heading
#: loop's legend text) and ``short`` (a panel title). The position figures label a scheme
#: by what the controller is fed, :data:`paperlib.orientation.schemes.SCHEME_LABELS`.
SCHEME_STYLE: dict[str, dict[str, str]] = {
    "none": {"marker": "^", "color": "C0", "legend": "PI, no compensation",
             "short": "PI alone"},
    "predictor": {"marker": "o", "color": "C3", "legend": "PI + predictor (eq. 5)",
                  "short": "PI + predictor"},
    "smith": {"marker": "s", "color": "C2", "legend": "PI + Smith predictor",
              "short": "PI + Smith"},
    "observer": {"marker": "D", "color": "C1", "legend": "PI + observer predictor",
                 "short": "PI + observer"},
    "adaptive": {"marker": "v", "color": "C4", "legend": "PI + adaptive predictor",
                 "short": "PI + adaptive"},
}


def scheme_style(scheme: str) -> dict[str, str]:
    """The style of one scheme in :data:`SCHEME_STYLE`, with a clear error for an unknown one.

    Parameters
    ----------
    scheme : str
        ``"none"``, ``"predictor"``, ``"smith"`` or ``"observer"``.

    Returns
    -------
    dict
        ``marker``, ``color``, ``legend`` and ``short``.
    """
    if scheme not in SCHEME_STYLE:
        raise ValueError(f"unknown scheme {scheme!r}; use one of {list(SCHEME_STYLE)}.")
    return SCHEME_STYLE[scheme]


def set_style(dpi: float = 100) -> None:
    """Set one plain, readable style for every figure (``dpi`` for display).

    Parameters
    ----------
    dpi : float
        Resolution of the figures on screen [dots per inch].
    """
    mpl.rcParams.update({
        "figure.dpi": dpi,
        "figure.figsize": (7.0, 4.0),
        "axes.grid": True,
        "grid.alpha": 0.3,
        "axes.spines.top": False,
        "axes.spines.right": False,
        "font.size": 9,
        "legend.fontsize": 8,
        "legend.frameon": False,
        "savefig.bbox": "tight",
    })


class FigureFile(str):
    """The file name :func:`save` returns: a ``str`` that a notebook does not echo.

    A cell ending in ``figures.save(fig, "name")`` shows the figure, not a stray
    ``'name.png'`` under it; the value is still the plain file name.
    """

    def _ipython_display_(self) -> None:
        """Display nothing: the figure itself is already on the page."""


def save(fig: Figure, name: str) -> str:
    """Write ``fig`` to ``figures/<name>.png`` and return the path as a string
    relative to the figures folder (so notebook outputs hold no machine path).

    In a notebook, the page shows the file just written and the figure is
    closed, so it is drawn once, not a second time by the inline backend at
    the end of the cell: the figure in the notebook is the file in figures/.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to write (at :data:`SAVE_DPI` dots per inch).
    name : str
        File name without the ``.png`` extension.

    Returns
    -------
    str
        ``"<name>.png"`` (a :class:`FigureFile`, which a notebook does not echo).
    """
    path = figures_dir() / f"{name}.png"
    fig.savefig(path, dpi=SAVE_DPI)
    _show_in_notebook(fig, path)
    return FigureFile(path.name)


def _show_in_notebook(fig: Figure, path: Path) -> None:
    """Display the PNG at ``path`` at the figure's screen size and close ``fig`` (kernel only)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is None or getattr(shell, "kernel", None) is None:
        return
    import matplotlib.pyplot as plt
    from IPython.display import Image, display

    data = path.read_bytes()
    width = struct.unpack(">I", data[16:20])[0]      # the PNG header's IHDR width [px]
    display(Image(data=data, format="png",
                  width=round(width * mpl.rcParams["figure.dpi"] / SAVE_DPI)))
    plt.close(fig)
