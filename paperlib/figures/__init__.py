"""Every figure of the repository, one function each; notebooks and
``make reproduce`` draw the same thing by calling them.

Each ``figN(...)`` returns a :class:`matplotlib.figure.Figure`; :func:`save`
writes it to ``figures/`` as PNG. Submodules group the figures by paper
section; everything public is re-exported here.
"""

from .common import save, set_style
from .records import field_view, record_panels
from .system import manoeuvre

__all__ = ["field_view", "manoeuvre", "record_panels", "save", "set_style"]
