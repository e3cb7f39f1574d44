"""Figures and animations of notebook 12 (paperlib.figures.position, .animation)."""

import matplotlib
import numpy as np
from PIL import Image

from paperlib.figures import (
    animate_heading_step,
    animate_path,
    plot_heading_step_filmstrip,
    plot_path_filmstrip,
    plot_paths,
)

matplotlib.use("Agg")
ROBOT_PX = (39.0, 32.0)


def _poses(n=24, turn=1.0):
    t = np.arange(n) * 0.027
    true = np.column_stack([np.full(n, 240.0), np.full(n, 180.0), np.linspace(0, turn, n)])
    ghost = true.copy()
    ghost[-3:] = np.nan                       # no prediction at the end of a record
    return dict(t=t, true=true, measured=true - [0, 0, 0.1], ghost=ghost, setpoint=turn)


def test_heading_gif_has_one_frame_per_step_and_moves(tmp_path):
    motion = {"none": _poses(), "predictor": _poses(turn=0.5)}
    path = tmp_path / "h.gif"
    frames = animate_heading_step(motion, path, ROBOT_PX, every=4)
    with Image.open(path) as im:
        assert im.n_frames == frames == 6
        im.seek(0)
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert (first != last).any(), "the robot must move between the first and last frame"
    strip = plot_heading_step_filmstrip(motion, ROBOT_PX, times=(0.0, 0.3))
    assert len(strip.axes) == 4


def test_path_gif_and_filmstrip(tmp_path):
    n = 30
    x = np.linspace(70, 300, n)
    poses = np.column_stack([x, np.full(n, 80.0), np.zeros(n)])
    panel = dict(scheme="predictor", t=np.arange(n) * 0.027, true=poses, measured=poses - [5, 0, 0],
                 ghost=poses + [5, 0, 0])
    path = tmp_path / "p.gif"
    frames = animate_path({"a": panel}, [[300.0, 80.0]], (70, 80, 0), path, (480, 360), ROBOT_PX,
                      every=10)
    with Image.open(path) as im:
        assert im.n_frames == frames == 3
    assert path.stat().st_size < 3e6
    fig = plot_path_filmstrip({"a": panel, "b": panel}, [[300.0, 80.0]], (70, 80, 0), (480, 360),
                         ROBOT_PX, times=(0.0, 0.5))
    assert len(fig.axes) == 4
    fig = plot_paths({"d": {"predictor": poses}}, [[300.0, 80.0]], (70, 80, 0), (480, 360),
                     ROBOT_PX)
    ax = fig.axes[0]
    assert ax.get_ylim()[0] > ax.get_ylim()[1]          # image coordinates, y down
