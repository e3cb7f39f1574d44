"""A pytest plugin for the notebooks run under nbval (``make test``: ``-p tests.nbval_order``).

The later notebooks are the longer ones; with two notebooks at a time
(``-n 2 --dist loadfile``) they are handed out first, so the run does not end
on one long notebook while the other worker is idle. (A plugin, not a
``conftest.py`` at the top: that one would be a second module named
``conftest`` beside ``tests/conftest.py``, which the unit tests import.)

It also turns the package's progress bars off in the kernels nbval starts (they inherit
this process's environment), as the Makefile does: a bar is output the stored notebooks
do not hold.
"""

import os

os.environ["PAPERLIB_PROGRESS"] = "0"


def pytest_collection_modifyitems(items):
    notebooks = [item for item in items if item.path.suffix == ".ipynb"]
    if not notebooks:
        return
    others = [item for item in items if item.path.suffix != ".ipynb"]
    # a stable sort keeps each notebook's cells in order
    notebooks.sort(key=lambda item: item.path.name, reverse=True)
    items[:] = others + notebooks
