"""Style and saving shared by all figures."""

import struct

import matplotlib as mpl

from ..datasets.paths import figures_dir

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
    relative to the figures folder (so notebook outputs hold no machine path).

    In a notebook, the page shows the file just written and the figure is
    closed, so it is drawn once, not a second time by the inline backend at
    the end of the cell: the figure in the notebook is the file in figures/.
    """
    path = figures_dir() / f"{name}.png"
    fig.savefig(path, dpi=SAVE_DPI)
    _show_in_notebook(fig, path)
    return path.name


def _show_in_notebook(fig, path):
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
