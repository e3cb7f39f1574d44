"""Where the repository keeps its data and writes its figures (one place knows)."""

import os
from pathlib import Path

__all__ = ["DATA", "ROOT", "figures_dir"]

#: The repository root (paperlib is installed in editable mode from it).
ROOT = Path(__file__).resolve().parent.parent
#: Shipped datasets.
DATA = ROOT / "data"


def figures_dir():
    """Folder the figures and the summary are written to: ``figures/``.

    Set the environment variable ``PAPERLIB_FIGURES`` to write elsewhere.
    The folder is created when missing.
    """
    path = Path(os.environ.get("PAPERLIB_FIGURES", ROOT / "figures"))
    path.mkdir(parents=True, exist_ok=True)
    return path
