"""The field view without Foxglove: pixels of the figure on a known pose, the trace figure's
path panel, ``omnid plot --field``, and the monitor's text-drawn field."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from omnid.cli import main
from omnid.offline.field_view import field_view
from omnid.offline.figure import draw_trace
from omnid.telemetry.monitor_text import field_lines
from omnid.trace import TRACE_COLUMNS

X_M, Y_M = 1.0, 0.5


def _still_trace(force1_n: float = 10.0) -> dict[str, np.ndarray]:
    """Three samples of a robot standing at (1.0, 0.5), heading 0, wheel 1 pushing."""
    data = {name: np.zeros(3) for name in TRACE_COLUMNS}
    data["t_s"] = np.array([0.0, 0.5, 1.0])
    data["x_m"][:], data["y_m"][:] = X_M, Y_M
    data["force1_n"][:] = force1_n
    return data


def _pixels(fig) -> np.ndarray:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].astype(int)


def _at(rgb: np.ndarray, ax, x: float, y: float) -> np.ndarray:
    """The pixel colour at data point (x, y)."""
    px, py = ax.transData.transform((x, y))
    return rgb[rgb.shape[0] - int(round(py)), int(round(px))]


def test_field_view_draws_the_robot_and_its_force_arrow_where_the_pose_says() -> None:
    fig = field_view(_still_trace(), "command (0, 0, 0)")
    ax = fig.axes[0]
    rgb = _pixels(fig)
    assert ax.get_title() == "command (0, 0, 0)"
    assert rgb.std() > 10  # not a blank image
    # inside the body disc (radius 0.185 m), off the heading tick and the path: blue
    r, g, b = _at(rgb, ax, X_M - 0.08, Y_M - 0.09)
    assert b > r + 40 and b > 150, (r, g, b)
    # wheel 1 sits at 60 deg; its drive direction is 150 deg: the arrow's middle is red
    wx, wy = X_M + 0.185 * math.cos(math.pi / 3), Y_M + 0.185 * math.sin(math.pi / 3)
    mid = 0.185  # half of the longest arrow (two body radii)
    r, g, b = _at(
        rgb, ax, wx + mid * math.cos(5 * math.pi / 6), wy + mid * math.sin(5 * math.pi / 6)
    )
    assert r > 150 and g < 110 and b < 110, (r, g, b)
    # the opposite side of the body, where no arrow points: not red
    r, g, b = _at(rgb, ax, X_M + 0.3, Y_M - 0.3)
    assert not (r > 150 and g < 110), (r, g, b)
    # one metre is as long on both axes
    (x0, y0), (x1, y1) = ax.transData.transform([(0.0, 0.0), (1.0, 1.0)])
    assert x1 - x0 == pytest.approx(y1 - y0, rel=1e-6)


def test_no_force_no_arrow() -> None:
    fig = field_view(_still_trace(force1_n=0.0))
    ax = fig.axes[0]
    rgb = _pixels(fig)
    wx, wy = X_M + 0.185 * math.cos(math.pi / 3), Y_M + 0.185 * math.sin(math.pi / 3)
    r, g, b = _at(rgb, ax, wx - 0.16, wy + 0.09)
    assert not (r > 150 and g < 110 and b < 110), (r, g, b)


def test_trace_figure_path_panel_shows_the_robot() -> None:
    from matplotlib.patches import Circle

    fig = draw_trace(_still_trace(), "t")
    path_panel = fig.axes[4]
    assert path_panel.get_title(loc="left").startswith("(e) path in the field, robot")
    assert sum(isinstance(p, Circle) for p in path_panel.patches) >= 1


def test_plot_field_writes_the_field_view_of_a_trace(tmp_path: Path) -> None:
    argv = ["simulate", "--duration", "0.5", "--out", str(tmp_path), "--no-figure"]
    assert main([*argv, "--preset", "paper"]) == 0
    trace = tmp_path / "trace.csv"
    assert main(["plot", str(trace), "--field", "--title", "command (2, 0, 0)"]) == 0
    png = tmp_path / "trace.field.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_monitor_field_puts_the_robot_where_it_is_and_points_it() -> None:
    rec = {"pose": {"x_m": 2.0, "y_m": 0.0, "heading_rad": math.pi / 2}}
    lines = field_lines(rec, [(0.5, 0.0), (1.0, 0.0)], width=21, height=5)
    body = lines[2:-1]
    assert len(body) == 5 and all(len(line) == 23 for line in body)
    row = next(line for line in body if "o" in line)
    assert row.index("o") < row.index("↑")  # robot to the right of the origin, heading +y
    assert row.count(".") == 2
    rec["pose"]["y_m"] = -1.0
    lines = field_lines(rec, [], width=21, height=5)
    assert [i for i, line in enumerate(lines) if "o" in line][0] < next(
        i for i, line in enumerate(lines) if "↑" in line
    )  # below the origin on the screen
    assert field_lines({"pose": {"x_m": float("nan")}}) == ["field  (no pose)"]
