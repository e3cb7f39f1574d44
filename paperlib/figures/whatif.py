"""Figures of notebook 11 (what if...?): stability maps, delay mismatch, limits, estimator bias.

The static sweeps and the interactive panel draw with the same functions:
:func:`plot_response_and_locus` is what :func:`interactive_panel` redraws on every
change of a slider, and it computes with :mod:`paperlib.studies.whatif`, as the
sweeps do.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.ticker import NullLocator

from .. import paper
from .common import SCHEME_STYLE

if TYPE_CHECKING:
    from collections.abc import Mapping

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..model import RobotModel
    from .picture_box import PictureBox

__all__ = ["PANEL_ID", "interactive_panel", "plot_delay_mismatch", "plot_estimator_bias",
           "plot_response_and_locus", "plot_stability_limits_vs_delay", "plot_stability_map"]



def _log_scale(ax: Axes, x: bool = False, y: bool = True) -> None:
    """Logarithmic scale on the chosen axes of ``ax``, labelled by decade, without minor ticks.

    The minor ticks of a log axis (eight per decade, each a tick object, labelled
    when the range is short) take about half the drawing time of these figures;
    the decades are enough to read them.
    """
    if x:
        ax.set_xscale("log")
        ax.xaxis.set_minor_locator(NullLocator())
    if y:
        ax.set_yscale("log")
        ax.yaxis.set_minor_locator(NullLocator())


def plot_stability_map(table: pd.DataFrame,
                       markers: Mapping[str, tuple[str, float, float]] | None = None,
                       critical: Mapping[str, float] | None = None) -> Figure:
    """Where the PI loop is stable in the (Kp, Ki) plane, and how well it follows a step.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`paperlib.studies.whatif.stability_map` on a grid of ``kp`` x ``ki`` values
        (both positive: the axes are logarithmic).
    markers : mapping, optional
        ``{label: (scheme, kp, ki)}`` points to mark (e.g. the tuned gains);
        a point with ``ki`` below the grid (such as 0) is drawn as a
        triangle on the lower edge.
    critical : mapping, optional
        ``{scheme: kp}`` [u per rad]: a vertical line at the root-locus limit
        (the boundary as ``Ki -> 0``).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per scheme: IAE [rad s] of the stable points in colour,
        unstable points blank, and the boundary (spectral radius 1) in black.
    """
    schemes = list(dict.fromkeys(table["scheme"]))
    fig, axes = plt.subplots(1, len(schemes), figsize=(4.0 * len(schemes) + 1.0, 3.6),
                             sharex=True, sharey=True, squeeze=False)
    stable_iae = table.loc[table["stable"] & np.isfinite(table["iae"]), "iae"]
    norm = LogNorm(vmin=stable_iae.min(), vmax=min(stable_iae.max(), 100 * stable_iae.min()))
    mesh = None
    for ax, scheme in zip(axes[0], schemes, strict=True):
        part = table[table["scheme"] == scheme]
        iae = part.pivot_table(index="ki", columns="kp", values="iae", aggfunc="first")
        radius = part.pivot_table(index="ki", columns="kp", values="spectral_radius",
                                  aggfunc="first")
        ok = part.pivot_table(index="ki", columns="kp", values="stable", aggfunc="first")
        kp, ki = iae.columns.to_numpy(float), iae.index.to_numpy(float)
        shown = np.where(ok.to_numpy(bool) & np.isfinite(iae.to_numpy(float)),
                         iae.to_numpy(float), np.nan)
        mesh = ax.pcolormesh(kp, ki, shown, norm=norm, cmap="viridis_r", shading="nearest")
        ax.contour(kp, ki, radius.to_numpy(float), levels=[1.0], colors="k", linewidths=1.2)
        if critical and scheme in critical:
            ax.axvline(critical[scheme], color="k", ls=":", lw=1)
        shown_markers = [(label, kp_m, ki_m) for label, (s, kp_m, ki_m)
                         in (markers or {}).items() if s == scheme]
        for i, (label, kp_m, ki_m) in enumerate(shown_markers):
            below = ki_m < ki.min()                 # Ki = 0 lies below a log axis
            ax.plot(kp_m, ki.min() if below else ki_m, "v" if below else "*",
                    color=f"C{3 + i}", mec="w", ms=11,
                    label=f"{label}" + (", Ki = 0 (at the edge)" if below else ""))
        if shown_markers:
            ax.legend(loc="upper left", fontsize=7)
        _log_scale(ax, x=True, y=True)
        ax.set_title(SCHEME_STYLE[scheme]["short"] if scheme in SCHEME_STYLE else scheme)
        ax.set_xlabel(r"$K_p$ [u/rad]")
        ax.grid(False)
    axes[0, 0].set_ylabel(r"$K_i$ [u/rad per sample]")
    fig.colorbar(mesh, ax=axes[0].tolist(),
                 label="IAE of a 1 rad step [rad s] (blank: unstable)").minorticks_off()
    return fig


def plot_delay_mismatch(table: pd.DataFrame) -> Figure:
    """IAE of a set-point step against the error in the delay the controller assumes.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`paperlib.studies.whatif.delay_mismatch`.

    Returns
    -------
    matplotlib.figure.Figure
        IAE [rad s] (log axis) against ``D - Dm`` [samples]; one colour per
        controller, one line style per model gain error; open circles mark
        loops that are linearly unstable (their IAE is that of a
        saturated oscillation).
    """
    fig, ax = plt.subplots(figsize=(8.5, 3.6))
    styles = ["-", "--", ":", "-."]
    errors = sorted(table["gain_error"].unique())
    for i, label in enumerate(dict.fromkeys(table["controller"])):
        for j, error in enumerate(errors):
            part = table[(table["controller"] == label)
                         & (table["gain_error"] == error)].sort_values("mismatch")
            name = label if len(errors) == 1 else f"{label}, gain error {error:+.0%}"
            ax.plot(part["mismatch"], part["iae"], styles[j % 4], marker=".", color=f"C{i}",
                    label=name)
            bad = part[~part["stable"]]
            ax.plot(bad["mismatch"], bad["iae"], "o", mfc="none", color=f"C{i}", ms=8)
    ax.plot([], [], "o", mfc="none", color="0.3", label="linearly unstable")
    _log_scale(ax)
    ax.set_xlabel(r"delay mismatch $D - D_m$ [samples] (true minus assumed)")
    ax.set_ylabel("IAE [rad s]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig


def plot_stability_limits_vs_delay(table: pd.DataFrame,
                                   paper_with_delay: float = paper.CRITICAL_GAIN_WITH_DELAY,
                                   paper_no_delay: float = paper.CRITICAL_GAIN_NO_DELAY,
                                   paper_delay: int = paper.DELAY,
                                   assumed_delay: int | None = None) -> Figure:
    """The stability limit of the loop against the delay, in both conventions.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`paperlib.orientation.stability.critical_gain_table`.
    paper_with_delay, paper_no_delay : float
        The paper's limits read off Figs. 6 and 7 (monic locus gain).
    paper_delay : int
        The paper's delay [samples] (where Fig. 6's value is drawn).
    assumed_delay : int, optional
        The delay the fixed predictor's model assumes (the model's delay of
        ``table``) [samples], for its label; None: the delay of ``table`` at
        which that predictor's limit equals the right-delay one.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the monic locus gain K of Figs. 6-7 against d, for the
        difference equation (``z^-(d-2)``) and the paper's eq. (6)
        (``z^-(d-1)``), with the paper's two values. Right: the largest Kp
        [u per rad] of the PI loop alone, with a predictor that knows the
        delay, and with one that keeps assuming the model's delay.
    """
    fig, (ax_k, ax_p) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    d = table["delay"]
    ax_k.plot(d, table["locus_gain"], "o-", ms=3, label=r"difference equation, $z^{-(d-2)}$")
    ax_k.plot(d, table["locus_gain_paper"], "s--", ms=3,
              label=r"paper's eq. (6), $z^{-(d-1)}$")
    ax_k.plot([paper_delay], [paper_with_delay], "r*", ms=10, label="paper, Fig. 6")
    ax_k.plot([1], [paper_no_delay], "rX", ms=8, label="paper, Fig. 7 (no dead time)")
    _log_scale(ax_k)
    ax_k.set_xlabel("delay d [samples]")
    ax_k.set_ylabel("critical gain K of the monic locus")
    ax_k.set_title("root locus of eq. (6): K / ((z-1)(z-0.564))")
    ax_k.legend(loc="upper right")
    ax_p.plot(d, table["kp_plain"], "o-", ms=3, color=SCHEME_STYLE["none"]["color"],
              label=SCHEME_STYLE["none"]["short"])
    ax_p.plot(d, table["kp_predictor"], "-", color=SCHEME_STYLE["predictor"]["color"],
              label="PI + predictor, right delay")
    if assumed_delay is None:
        right = d[np.isclose(table["kp_predictor_fixed"], table["kp_predictor"])]
        assumed_delay = int(right.iloc[0]) if len(right) else None
    assumed = "the model's delay" if assumed_delay is None else f"d = {assumed_delay}"
    ax_p.plot(d, table["kp_predictor_fixed"], "s--", ms=3, color="C1",
              label=f"PI + predictor assuming {assumed}")
    _log_scale(ax_p)
    ax_p.set_xlabel("true delay D [samples]")
    ax_p.set_ylabel(r"largest stable $K_p$ [u/rad]")
    ax_p.set_title(r"our loop ($z^{-(D-2)}$), channel gain 2")
    ax_p.legend(loc="lower left")
    fig.tight_layout()
    return fig


def plot_estimator_bias(summary: pd.DataFrame, coefficient: str = "a1") -> Figure:
    """Bias of least squares and extended least squares against the noise level.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`paperlib.studies.monte_carlo.bias_summary` of the Monte Carlo of
        :func:`~paperlib.studies.monte_carlo.coloured_records`.
    coefficient : str
        The coefficient shown on every line (``a1`` carries the bias).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per line (x, y, theta): mean error of the estimate with
        +- 2 standard errors, LS and ELS.
    """
    s = summary.reset_index()
    s = s[s["coefficient"] == coefficient]
    lines = list(dict.fromkeys(s["line"]))
    fig, axes = plt.subplots(1, len(lines), figsize=(3.2 * len(lines), 3.2), sharey=True,
                             squeeze=False)
    names = {"ls": "least squares", "els": "extended LS"}
    for ax, line in zip(axes[0], lines, strict=True):
        for i, method in enumerate(("ls", "els")):
            part = s[(s["line"] == line) & (s["method"] == method)].sort_values("noise_level")
            se = part["std"] / np.sqrt(part["runs"])
            shift = (i - 0.5) * 0.02 * max(part["noise_level"].max(), 1e-12)
            ax.errorbar(part["noise_level"] + shift, part["bias"], yerr=2 * se, marker="o",
                        ms=4, capsize=3, label=names[method])
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_title(f"{coefficient} of the {line} line")
        ax.set_xlabel("noise level (noise / input forcing)")
    axes[0, 0].set_ylabel("bias of the estimate (mean error)")
    axes[0, 0].legend(loc="upper left")
    fig.tight_layout()
    return fig


def _response_title(row: Mapping[str, Any]) -> str:
    verdict = "stable" if row["stable"] else "UNSTABLE"
    return f"{verdict}: IAE {row['iae']:.3f} rad s, overshoot {row['overshoot']:.0f} %"


def _fed_label(predictor: bool) -> str:
    return "fed to the PI" + (" (prediction)" if predictor else "")


def _locus_title(k_c: float) -> str:
    limit = f"{k_c:.4f}" if np.isfinite(k_c) else "> 10"
    return rf"poles for $K_p$ = 0..1.5 $K_{{p,c}}$; $K_{{p,c}}$ = {limit}"


def _locus_points(poles: np.ndarray, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The traced poles (the columns not identically 0) as one array, and each one's Kp."""
    z = poles[:, np.abs(poles).max(axis=0) > 0]
    return z.ravel(), np.repeat(gains, z.shape[1])


def plot_response_and_locus(result: Mapping[str, Any], t_max: float = 5.0) -> Figure:
    """A set-point step of one loop and its closed-loop poles as Kp sweeps up to beyond the limit.

    Parameters
    ----------
    result : dict
        :func:`paperlib.studies.whatif.loop_response_and_poles`.
    t_max : float
        End of the time axis [s].

    Returns
    -------
    matplotlib.figure.Figure
        Left: the heading (true, and what the PI is fed) for a 1 rad step,
        with IAE and overshoot; right: the poles for ``Kp`` from 0 to 1.5
        times the critical gain (colour = ``Kp``), the poles at ``kp`` as red
        crosses and the unit circle. With the PI alone and ``ki = 0`` this is
        the root locus of eq. (6) in the loop's convention (``z^-(D-2)``).
    """
    row, k_c, gains = result["metrics"], result["critical_kp"], result["gains"]
    poles, now, predictor = result["poles"], result["poles_now"], result["predictor"]
    traj = result
    fig, (ax_t, ax_z) = plt.subplots(1, 2, figsize=(9.0, 3.6),
                                     gridspec_kw={"width_ratios": [1.5, 1.0]})
    t = traj["t"]
    with np.errstate(invalid="ignore"):
        ax_t.plot(t, np.clip(traj["theta_true"], -5, 5), label=r"heading $\theta$")
        ax_t.plot(t, np.clip(traj["theta_fed"], -5, 5), ":",
                  label=_fed_label(predictor))
    ax_t.axhline(paper.STEP_SETPOINT_RAD, color="k", ls="--", lw=0.8)
    ax_t.set_xlim(0.0, t_max)
    ax_t.set_ylim(-0.3, 1.8)
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel(r"$\theta$ [rad]")
    ax_t.set_title(_response_title(row))
    ax_t.legend(loc="upper right", frameon=True, framealpha=0.9)
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 361))
    ax_z.plot(circle.real, circle.imag, "k", lw=0.8)
    z, colour = _locus_points(poles, gains)
    dots = ax_z.scatter(z.real, z.imag, c=colour, s=2, cmap="viridis")
    ax_z.plot(now.real, now.imag, "rx", ms=7, mew=1.5)
    ax_z.set_xlim(-1.4, 1.4)
    ax_z.set_ylim(-1.4, 1.4)
    ax_z.set_aspect("equal")
    ax_z.set_xlabel("Re z")
    ax_z.set_ylabel("Im z")
    ax_z.set_title(_locus_title(k_c))
    fig.colorbar(dots, ax=ax_z, label=r"$K_p$ [u/rad]", shrink=0.8)
    fig.tight_layout()
    return fig


#: The widget ids of the panel (``model_id``, the comm id ipywidgets lets a widget
#: choose): fixed, so that running the notebook stores the same output every time (a
#: random id would change the file at each run, and JupyterLab's autosave would write
#: it). Opening a new panel closes the previous one's widgets first, so an id is never
#: used by two live widgets; one panel is live at a time.
PANEL_ID = "paperlib-whatif-panel"
_live_panel: list = []

#: Resolution of the panel's live figure [dots per inch] (9 x 3.6 in: 720 x 288 pixels).
PANEL_DPI = 80


class _PanelFigure:
    """A figure of :func:`plot_response_and_locus` whose lines are replaced in place.

    Drawing the figure anew (axes, ticks, legend, colour bar, layout) takes longer
    than the simulation. Here the parts that never change (axes, ticks, labels, unit
    circle) are drawn once and kept as a bitmap; an update copies it back and draws
    on it only what changed (the lines, the poles, the titles, the legend and the
    colour bar), as matplotlib's blitting does for animations.
    """

    def __init__(self, result: Mapping[str, Any], dpi: float):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.fig = plot_response_and_locus(result)
        plt.close(self.fig)                   # not pyplot's: drawn here only, never shown
        self.fig.set_dpi(dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax_t, ax_z, colour_bar = self.fig.axes[:3]
        self.ax_t, self.ax_z = ax_t, ax_z
        self.true, self.fed = ax_t.get_lines()[:2]
        legend = ax_t.get_legend()
        self.legend_fed = legend.get_texts()[1]
        self.dots = ax_z.collections[0]
        self.now = [ln for ln in ax_z.get_lines() if ln.get_marker() == "x"][0]
        self.moving = [self.true, self.fed, legend, ax_t.title, self.dots, self.now,
                       ax_z.title, colour_bar]
        for artist in self.moving:
            artist.set_animated(True)
        self.canvas.draw()                    # all but the moving parts
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def update(self, result: Mapping[str, Any]) -> None:
        """Show ``result`` (:func:`paperlib.studies.whatif.loop_response_and_poles`)."""
        with np.errstate(invalid="ignore"):
            self.true.set_data(result["t"], np.clip(result["theta_true"], -5, 5))
            self.fed.set_data(result["t"], np.clip(result["theta_fed"], -5, 5))
        self.legend_fed.set_text(_fed_label(result["predictor"]))
        self.ax_t.set_title(_response_title(result["metrics"]))
        z, colour = _locus_points(result["poles"], result["gains"])
        self.dots.set_offsets(np.column_stack([z.real, z.imag]))
        self.dots.set_array(colour)
        self.dots.set_clim(float(result["gains"][0]), float(result["gains"][-1]))
        self.now.set_data(result["poles_now"].real, result["poles_now"].imag)
        self.ax_z.set_title(_locus_title(result["critical_kp"]))

    def png(self) -> bytes:
        """The figure as PNG (fast zlib level: the image goes over a local socket)."""
        import io

        from PIL import Image

        self.canvas.restore_region(self.background)
        for artist in self.moving:
            self.fig.draw_artist(artist)
        pixels = np.asarray(self.canvas.buffer_rgba())[..., :3]
        buffer = io.BytesIO()
        Image.fromarray(pixels).save(buffer, format="png", compress_level=1)
        return buffer.getvalue()


def interactive_panel(model: RobotModel, kp: float = 0.015, ki: float = 0.0,
                      predictor: bool = False, gain_error: float = 0.0) -> PictureBox:
    """Sliders for the delays, gains, predictor and model error over one loop.

    Shows :func:`plot_response_and_locus` and updates it on every change: the
    lines of one figure are replaced in place and the figure sent as a PNG
    (an ``ipywidgets.Image``), and the loops already computed are kept (the
    last 256 settings), so a change redraws in about a tenth of a second.

    Needs ipywidgets (and a live kernel to react). The controls: the
    plant's delay, the delay the predictor assumes, the horizon (0 to the
    assumed delay: a longer one predicts no further), Kp, Ki, predictor on/off
    and the model's gain error (the assumed delay, horizon and gain error act
    on the predictor only, and are greyed out without it). The sliders
    redraw when released; the delays can also be typed into their readouts.

    The widgets have fixed ids (:data:`PANEL_ID`): a new panel closes the
    widgets of the previous one, so only the last panel made is live.

    Parameters
    ----------
    model : RobotModel
        The plant.
    kp, ki : float
        Initial gains [u per rad], [u per rad per sample].
    predictor : bool
        Initially with the predictor.
    gain_error : float
        Initial gain error of the predictor's model.

    Returns
    -------
    paperlib.figures.picture_box.PictureBox
        The controls above the figure (an ``ipywidgets.VBox``). Its display
        data also hold a static picture of the panel at the initial settings,
        which a page without a live kernel shows instead of the sliders.
    """
    from functools import lru_cache

    import ipywidgets as w

    from ..prediction import default_horizon
    from .picture_box import RUN_TO_MOVE, PictureBox

    while _live_panel:                        # free the fixed ids of the previous panel
        _live_panel.pop().close()

    def make(kind, name, *args, **kwargs):
        widget = kind(*args, model_id=f"{PANEL_ID}-{name}", **kwargs)
        _live_panel.append(widget)
        return widget

    d = model.delay
    style = {"description_width": "initial"}
    # 1..3D on a 480 px slider: about 16 px a sample, so a drag can stop on each one
    wide = {"style": style, "continuous_update": False, "layout": w.Layout(width="480px")}
    narrow = {"style": style, "continuous_update": False, "layout": w.Layout(width="360px")}
    controls = {
        "true_delay": make(w.IntSlider, "true_delay", d, 1, 3 * d,
                           description="plant delay D", **wide),
        "assumed_delay": make(w.IntSlider, "assumed_delay", d, 1, 3 * d,
                              description="assumed delay Dm", **wide),
        "horizon": make(w.IntSlider, "horizon", default_horizon(d), 0, d,
                        description="horizon", **narrow),
        "kp": make(w.FloatLogSlider, "kp", kp, base=10, min=-3, max=0.5, step=0.02,
                   readout_format=".4f", description="Kp [u/rad]", **narrow),
        "ki": make(w.FloatSlider, "ki", ki, min=0.0, max=0.02, step=0.0001,
                   readout_format=".4f", description="Ki [u/rad/sample]", **narrow),
        "predictor": make(w.Checkbox, "predictor", predictor, description="predictor"),
        "gain_error": make(w.FloatSlider, "gain_error", gain_error, min=-0.5, max=0.5,
                           step=0.05, description="model gain error", **narrow),
    }

    from ..studies import whatif as wi  # on first use: it imports scipy.signal (seconds)

    def settings():
        return {name: c.value for name, c in controls.items()}

    @lru_cache(maxsize=256)
    def compute(items):
        return wi.loop_response_and_poles(model, **dict(items))

    def result():
        return compute(tuple(sorted(settings().items())))

    def only_with_predictor(*_):
        for name in ("assumed_delay", "horizon", "gain_error"):
            controls[name].disabled = not controls["predictor"].value

    def horizon_to_delay(change):
        controls["horizon"].max = change["new"]        # clips the value to it

    figure = _PanelFigure(result(), PANEL_DPI)
    image = make(w.Image, "figure", value=figure.png(), format="png",
                 layout=w.Layout(width=f"{9.0 * PANEL_DPI:.0f}px"))

    def redraw(*_):
        figure.update(result())
        image.value = figure.png()

    only_with_predictor()
    controls["predictor"].observe(only_with_predictor, names="value")
    controls["assumed_delay"].observe(horizon_to_delay, names="value")
    with_horizon = w.HBox([controls["horizon"], controls["predictor"]])
    _live_panel.append(with_horizon)
    for c in controls.values():
        c.observe(redraw, names="value")
    rows = [w.HBox([controls["true_delay"]]), w.HBox([controls["assumed_delay"]]),
            with_horizon, w.HBox([controls["kp"], controls["ki"]]),
            w.HBox([controls["gain_error"]])]
    _live_panel.extend(rows[:2] + rows[3:])

    def picture():
        """The figure at the sliders' current settings, which its title lists.

        Returns
        -------
        matplotlib.figure.Figure
            :func:`plot_response_and_locus` of the current settings, with a suptitle.
        """
        now = settings()
        fig = plot_response_and_locus(result())
        shown = (f"D = {now['true_delay']}, Dm = {now['assumed_delay']}, "
                 f"horizon {now['horizon']}, Kp = {now['kp']:.4f}, "
                 f"Ki = {now['ki']:.4f}, predictor {'on' if now['predictor'] else 'off'}"
                 f", gain error {now['gain_error']:+.2f}")
        fig.suptitle(f"{RUN_TO_MOVE}\n(at {shown})", fontsize=9)
        fig.subplots_adjust(top=0.78)
        return fig

    panel = make(PictureBox, "box", [*rows, image], picture)
    return panel
