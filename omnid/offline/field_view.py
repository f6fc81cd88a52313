"""The field view: the robot's outline and its wheel force arrows at a few instants of a trace.

Drawn on matplotlib axes with equal scales (a metre is as long on both axes), in the field
frame: the path, and at each instant the body (a disc of the wheel-contact radius), a heading
tick, the three wheels at their polar angles and per wheel an arrow along its drive direction
whose length is its traction force (one scale for the whole figure, given in the legend).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from omnid.physics.params import WheelParams

BODY_COLOUR = "tab:blue"
FORCE_COLOUR = "tab:red"
#: longest force arrow, as a multiple of the body radius
_ARROW_BODY_RADII = 2.0


def instant_indices(t_s: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` samples evenly spread in time, first and last included.

    >>> instant_indices(np.linspace(0.0, 1.0, 11), 3).tolist()
    [0, 5, 10]
    """
    if len(t_s) == 0:
        return np.array([], dtype=int)
    wanted = np.linspace(t_s[0], t_s[-1], max(count, 1))
    return np.unique(np.clip(np.searchsorted(t_s, wanted), 0, len(t_s) - 1))


def _spread(
    data: Mapping[str, np.ndarray], evenly: np.ndarray, forces: np.ndarray, radius_m: float
) -> np.ndarray:
    """The instant of the largest total force first, then the even ones not overlapping it."""
    if not len(forces):
        return evenly
    kept = [int(np.nanargmax(np.abs(forces).sum(axis=1)))]
    for k in evenly:
        gaps = [
            np.hypot(data["x_m"][k] - data["x_m"][j], data["y_m"][k] - data["y_m"][j]) for j in kept
        ]
        if min(gaps) > 2.0 * radius_m or k == evenly[0]:
            kept.append(int(k))
    return np.unique(kept)


def draw_robots(
    ax: Any, data: Mapping[str, np.ndarray], wheels: WheelParams | None = None, count: int = 6
) -> None:
    """Robot outlines and wheel force arrows on ``ax``: at ``count`` instants of ``data``
    evenly spread in time, and at the instant of the largest total traction force."""
    from matplotlib.patches import Circle

    wheels = wheels or WheelParams()
    r = wheels.distance_m
    angles = np.asarray(wheels.angles_rad)
    forces = np.stack([data[f"force{i}_n"] for i in (1, 2, 3)], axis=-1)
    picks = _spread(data, instant_indices(data["t_s"], count), forces, r)
    peak = float(np.nanmax(np.abs(forces[picks]))) if picks.size else 0.0
    scale = _ARROW_BODY_RADII * r / peak if peak > 0 else 0.0
    for n, k in enumerate(picks):
        x, y, h = (float(data[c][k]) for c in ("x_m", "y_m", "heading_rad"))
        ax.add_patch(
            Circle((x, y), r, facecolor=BODY_COLOUR, edgecolor="navy", alpha=0.35, lw=1.0, zorder=3)
        )
        ax.plot([x, x + r * np.cos(h)], [y, y + r * np.sin(h)], color="navy", lw=1.5, zorder=4)
        world = angles + h
        wx, wy = x + r * np.cos(world), y + r * np.sin(world)
        ax.plot(wx, wy, "s", color="k", ms=3, zorder=5)
        dx, dy = -np.sin(world), np.cos(world)  # drive directions e_theta in the field
        f = forces[k] * scale
        label = f"traction force ({_ARROW_BODY_RADII * r:.2g} m = {peak:.3g} N)" if n == 0 else None
        ax.quiver(
            wx,
            wy,
            f * dx,
            f * dy,
            minlength=0.0,  # a wheel without force gets no arrow, not a dot
            angles="xy",
            scale_units="xy",
            scale=1.0,
            color=FORCE_COLOUR,
            width=0.004,
            zorder=6,
            label=label,
        )
        # the arrow tips and the time label count for the axis limits (quiver does not)
        ax.update_datalim(np.column_stack([wx + f * dx, wy + f * dy]))
        ax.update_datalim([(x - 1.6 * r, y - 1.6 * r), (x + 1.2 * r, y + 1.2 * r)])
        ax.annotate(f"{data['t_s'][k]:.2g} s", (x, y - 1.3 * r), ha="center", va="top", fontsize=7)


def draw_field_view(
    ax: Any, data: Mapping[str, np.ndarray], wheels: WheelParams | None = None, count: int = 6
) -> None:
    """Path plus :func:`draw_robots`, equal scales, labelled axes."""
    ax.plot(data["x_m"], data["y_m"], color="tab:purple", lw=1.2, label="path", zorder=2)
    draw_robots(ax, data, wheels, count)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def field_view(
    data: Mapping[str, np.ndarray],
    title: str = "",
    wheels: WheelParams | None = None,
    count: int = 6,
) -> Any:
    """A matplotlib Figure with the field view alone (its axes are ``fig.axes[0]``)."""
    from omnid.offline.figure import PLOT_HINT, PlotUnavailable

    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotUnavailable(f"matplotlib is not installed: {PLOT_HINT}") from None
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    ax = fig.subplots()
    draw_field_view(ax, data, wheels, count)
    ax.set_title(title or "field view", fontsize=10)
    return fig


def field_view_figure(
    data: Mapping[str, np.ndarray],
    path: Path,
    title: str = "",
    wheels: WheelParams | None = None,
    count: int = 6,
) -> Path:
    """Write :func:`field_view` to ``path`` (PNG)."""
    field_view(data, title, wheels, count).savefig(path, dpi=110)
    return path
