"""A widget box that carries a static picture of itself, for pages where no kernel runs.

A stored notebook opened without running it, and the rendered book, cannot
show a live ipywidgets panel: without a kernel a frontend falls back to the
next representation in the output, which for a plain widget is its
``repr`` (``VBox(children=(HBox(...``). :class:`PictureBox` adds a PNG
(and a one-line text) to that output, so those pages show a picture of the
panel instead; a live kernel still shows the widget, which frontends rank
first. This is a few lines on top of ipywidgets' own display protocol
(``_repr_mimebundle_``): no library offers a widget with a static fallback.
"""

from __future__ import annotations

import base64
import io
from typing import TYPE_CHECKING, Any

import ipywidgets
import matplotlib.pyplot as plt

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from matplotlib.figure import Figure

__all__ = ["PictureBox", "RUN_TO_MOVE"]

#: The line shown with the picture.
RUN_TO_MOVE = "A static picture of the panel: run the notebook to move the sliders."


class PictureBox(ipywidgets.VBox):
    """A :class:`ipywidgets.VBox` whose display data also holds a PNG of ``picture()``.

    Parameters
    ----------
    children : sequence of ipywidgets.Widget
        The rows of the box.
    picture : callable
        Called without arguments each time the box is displayed; returns the
        :class:`matplotlib.figure.Figure` to store (it is closed afterwards).
    dpi : float
        Resolution of the stored PNG [dots per inch].
    **kwargs
        Passed to :class:`ipywidgets.VBox` (e.g. ``layout``).
    """

    def __init__(self, children: Sequence[ipywidgets.Widget], picture: Callable[[], Figure],
                 dpi: float = 72, **kwargs: Any) -> None:
        super().__init__(children, **kwargs)
        self._picture = picture
        self._dpi = dpi

    def _repr_mimebundle_(self, **kwargs: Any) -> dict[str, Any]:
        bundle = super()._repr_mimebundle_(**kwargs)
        fig = self._picture()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=self._dpi)
        plt.close(fig)
        bundle["image/png"] = base64.b64encode(buffer.getvalue()).decode("ascii")
        bundle["text/plain"] = RUN_TO_MOVE
        return bundle
