"""Figures of a trace (the paper's Fig. 5 plus the path) and of a sweep; matplotlib is optional."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from omnid.errors import OperationError

PLOT_HINT = "install the plot extra (pip install 'omnid[plot]') for figures"
_WHEEL_COLOURS = ("tab:blue", "tab:orange", "tab:green")


class PlotUnavailable(OperationError, RuntimeError):
    """matplotlib is not installed."""


def _figure(width_in: float, height_in: float) -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotUnavailable(f"matplotlib is not installed: {PLOT_HINT}") from None
    return Figure(figsize=(width_in, height_in), layout="constrained")


def _per_wheel(ax: Any, t: np.ndarray, data: Mapping[str, np.ndarray], pattern: str) -> None:
    for i, colour in zip((1, 2, 3), _WHEEL_COLOURS, strict=True):
        ax.plot(t, data[pattern.format(i=i)], color=colour, label=f"wheel {i}", lw=1.2)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)


def _path(ax: Any, data: Mapping[str, np.ndarray]) -> None:
    x, y = data["x_m"], data["y_m"]
    ax.plot(x, y, color="tab:purple", lw=1.5)
    ax.plot(x[:1], y[:1], "o", color="k", ms=4, label="start")
    ax.plot(x[-1:], y[-1:], "s", color="k", ms=4, label="end")
    span_x, span_y = float(np.ptp(x)), float(np.ptp(y))
    title = "(e) path in the field"
    if span_y > 0 and span_x > 5 * span_y:
        title += f" (y scale x{span_x / span_y:.0f})"
    elif span_x > 0 and span_y > 5 * span_x:
        title += f" (x scale x{span_y / span_x:.0f})"
    ax.set_title(title, loc="left", fontsize=10)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)


def trace_figure(
    data: Mapping[str, np.ndarray],
    path: Path,
    title: str = "",
    command: tuple[float, float, float] | None = None,
) -> Path:
    """Write the six-panel figure of a trace (columns as in omnid.trace) to ``path``.

    ``command`` (vx, vy, omega), when known, is drawn dashed in the body-velocity panel.
    """
    fig = _figure(12.0, 10.0)
    axes = fig.subplots(3, 2)
    t = data["t_s"]
    panels = (
        (axes[0, 0], "slip{i}_mps", "(a) slip velocity [m/s]"),
        (axes[0, 1], "force{i}_n", "(b) traction force [N]"),
        (axes[1, 1], "wheel{i}_radps", "(d) wheel speed [rad/s]"),
        (axes[2, 1], "current{i}_a", "(f) motor current [A]"),
    )
    for ax, pattern, label in panels:
        _per_wheel(ax, t, data, pattern)
        ax.set_title(label, loc="left", fontsize=10)
    ax = axes[1, 0]
    ax.plot(t, data["vx_mps"], label="vx [m/s]", color="tab:red", lw=1.2)
    ax.plot(t, data["vy_mps"], label="vy [m/s]", color="tab:cyan", lw=1.2)
    ax.plot(t, data["omega_radps"], label="omega [rad/s]", color="tab:gray", lw=1.2)
    ax.axhline(0.0, color="0.6", lw=0.6)
    if command is not None:
        for value, colour in zip(command, ("tab:red", "tab:cyan", "tab:gray"), strict=True):
            if value != 0.0:
                ax.axhline(value, color=colour, lw=0.8, ls="--")
    ax.set_title("(c) body velocity, robot frame", loc="left", fontsize=10)
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    _path(axes[2, 0], data)
    for ax in (axes[1, 0], axes[1, 1], axes[2, 1]):
        ax.set_xlabel("t [s]")
    for ax in (axes[0, 0], axes[0, 1]):
        ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return path


def sweep_figure(
    params: Sequence[str], columns: Mapping[str, np.ndarray], metrics: Sequence[str], path: Path
) -> Path:
    """Metrics against one varied parameter (lines) or two (heat maps), written to ``path``."""
    if len(params) not in (1, 2):
        raise ValueError("a sweep figure needs one or two varied parameters")
    shown = list(metrics)[:9]
    fig = _figure(13.0, 10.0)
    axes = fig.subplots(3, 3).ravel()
    for ax, name in zip(axes, shown, strict=False):
        if len(params) == 1:
            x = columns[params[0]]
            order = np.argsort(x)
            ax.plot(x[order], columns[name][order], "o-", ms=3, lw=1.2)
            ax.set_xlabel(params[0])
            ax.grid(True, alpha=0.3)
        else:
            _heatmap(fig, ax, columns, params, name)
        ax.set_title(name, loc="left", fontsize=10)
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    fig.savefig(path, dpi=110)
    return path


def _heatmap(
    fig: Any, ax: Any, columns: Mapping[str, np.ndarray], params: Sequence[str], name: str
) -> None:
    xs, ys = np.unique(columns[params[0]]), np.unique(columns[params[1]])
    grid = np.full((ys.size, xs.size), np.nan)
    ix = np.searchsorted(xs, columns[params[0]])
    iy = np.searchsorted(ys, columns[params[1]])
    grid[iy, ix] = columns[name]
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), shading="flat")
    fig.colorbar(mesh, ax=ax)
    ax.set_xlabel(params[0])
    ax.set_ylabel(params[1])


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (unit width when there is a single centre)."""
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])
