"""Figures of notebook 01: the simulated robot beside the paper's model."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt

from .records import plot_field_view

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["plot_manoeuvre"]


def plot_manoeuvre(measured: pd.DataFrame, simulated: pd.DataFrame,
                   field_px: tuple[float, float], robot_px: tuple[float, float]) -> Figure:
    """A scripted manoeuvre seen by the camera, beside eq. (5) run free on the same commands.

    Parameters
    ----------
    measured : pandas.DataFrame
        The simulated robot's record (data schema: ``x``, ``y`` [px], ``theta`` [rad], ``t`` [s]).
    simulated : pandas.DataFrame
        A model's free run on the same commands (same schema).
    field_px, robot_px : tuple of float
        Field and robot footprint ``(width, height)`` [px].

    Returns
    -------
    matplotlib.figure.Figure
        Left: the field to scale; right: the heading against time.
    """
    fig, (ax_field, ax_theta) = plt.subplots(
        1, 2, figsize=(9.0, 3.4), gridspec_kw={"width_ratios": [field_px[0] / field_px[1], 1.0]})
    plot_field_view(measured, field_px=field_px, robot_px=robot_px, ax=ax_field,
               label="virtual robot (camera)")
    ax_field.plot(simulated["x"], simulated["y"], ":", color="C1", label="eq. (5), free run")
    ax_field.legend(loc="lower right")
    ax_theta.plot(measured["t"], measured["theta"], label="virtual robot (camera)")
    ax_theta.plot(simulated["t"], simulated["theta"], ":", color="C1", label="eq. (5), free run")
    ax_theta.set_xlabel("t [s]")
    ax_theta.set_ylabel(r"$\theta$ [rad]")
    ax_theta.legend(loc="best")
    fig.tight_layout()
    return fig
