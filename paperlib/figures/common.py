"""Style and saving shared by all figures."""

import matplotlib as mpl

from ..paths import figures_dir

__all__ = ["SAVE_DPI", "save", "set_style"]

#: Resolution of the PNG files written to figures/.
SAVE_DPI = 120


def set_style(dpi=100):
    """Set one plain, readable style for every figure (``dpi`` for display)."""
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


def save(fig, name):
    """Write ``fig`` to ``figures/<name>.png`` and return the path as a string
    relative to the figures folder (so notebook outputs hold no machine path)."""
    path = figures_dir() / f"{name}.png"
    fig.savefig(path, dpi=SAVE_DPI)
    return path.name
