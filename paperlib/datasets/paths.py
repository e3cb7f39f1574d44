"""Where the data are read from and the figures written to (one place knows).

The shipped records live in the repository's top-level ``data/`` folder. A plain
(non-editable) install carries the same files inside the package, as
``paperlib/data`` (``pyproject.toml`` maps the folder into the wheel), so
:func:`paperlib.datasets.load` finds them in either kind of install.
"""

import os
from pathlib import Path

__all__ = ["DATA", "ROOT", "figures_dir"]

_PACKAGE = Path(__file__).resolve().parent.parent
_CHECKOUT = _PACKAGE.parent

#: The repository root when paperlib runs from a checkout (an editable install),
#: else ``None`` (a plain install: there is no repository around the package).
ROOT: Path | None = _CHECKOUT if (_CHECKOUT / "pyproject.toml").is_file() else None
#: The shipped datasets: ``data/`` of the checkout, else the copy inside the package.
DATA: Path = _CHECKOUT / "data" if ROOT is not None else _PACKAGE / "data"


def figures_dir() -> Path:
    """Folder the figures and the summary are written to.

    ``figures/`` of the checkout, or of the working folder in a plain install;
    set the environment variable ``PAPERLIB_FIGURES`` to write elsewhere. The
    folder is created when missing.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    default = (ROOT if ROOT is not None else Path.cwd()) / "figures"
    path = Path(os.environ.get("PAPERLIB_FIGURES", default))
    path.mkdir(parents=True, exist_ok=True)
    return path
