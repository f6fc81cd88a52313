"""Figures of a trace (the paper's Fig. 5 plus the path) and of a sweep; matplotlib is optional."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from omnid.errors import OperationError
from omnid.offline.metrics import RISE_FRACTION

PLOT_HINT = "install the plot extra (pip install 'omnid[plot]') for figures"
_WHEEL_COLOURS = ("tab:blue", "tab:orange", "tab:green")


class PlotUnavailable(OperationError, RuntimeError):
    """matplotlib is not installed."""


def _figure(
    width_in: float, height_in: float, layout: Literal["constrained"] | None = "constrained"
) -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotUnavailable(f"matplotlib is not installed: {PLOT_HINT}") from None
    return Figure(figsize=(width_in, height_in), layout=layout)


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
    if all(f"force{i}_n" in data for i in (1, 2, 3)):
        from omnid.offline.field_view import draw_robots

        draw_robots(ax, data, count=4)
        ax.autoscale_view()
    # one metre is as long on both axes, so the curve's angles are the real ones
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(
        "(e) path in the field, robot and wheel forces (equal scales)", loc="left", fontsize=10
    )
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
    draw_trace(data, title, command).savefig(path, dpi=110)
    return path


def draw_trace(
    data: Mapping[str, np.ndarray],
    title: str = "",
    command: tuple[float, float, float] | None = None,
) -> Any:
    """The matplotlib Figure of :func:`trace_figure`; the path panel is ``fig.axes[4]``."""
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
    return fig


def sweep_title(params: Sequence[str], columns: Mapping[str, np.ndarray]) -> str:
    """``sweep of KEY (START .. STOP, COUNT values) x ...``: what varied, from the CSV alone."""
    parts = []
    for key in params:
        values = np.unique(columns[key])
        parts.append(f"{key} ({values[0]:g} .. {values[-1]:g}, {values.size} values)")
    return "sweep of " + " x ".join(parts)


def missing_label(metric: str) -> str:
    """Legend text for the variants where ``metric`` has no value (NaN)."""
    if metric == "rise_time_s":
        return f"no rise time (never reached {RISE_FRACTION:.0%})"
    return "no value"


#: a one-key sweep's points are marked up to this many; beyond it the line alone is drawn
MARKED_POINTS = 200
#: two keys whose values form a grid of at most this many cells per variant are a heat map;
#: other pairs (sampled variants) are a scatter plot
GRID_CELLS_PER_VARIANT = 4


def sweep_figure(
    params: Sequence[str],
    columns: Mapping[str, np.ndarray],
    metrics: Sequence[str],
    path: Path,
    title: str = "",
) -> Path:
    """Metrics against one varied parameter (lines) or two (heat maps), written to ``path``.

    ``title`` (e.g. the command line) heads the figure, above what varied; variants without
    a value of a metric are marked and explained in that panel's legend. Its cost hardly
    grows with the sweep: a heat map is one mesh and the unset cells a rectangle per run of
    them in a row, whatever the grid's size.
    """
    draw_sweep(params, columns, metrics, title).savefig(path, dpi=110)
    return path


def draw_sweep(
    params: Sequence[str],
    columns: Mapping[str, np.ndarray],
    metrics: Sequence[str],
    title: str = "",
) -> Any:
    """The matplotlib Figure of :func:`sweep_figure`, one panel per metric in ``metrics``.

    Laid out by fixed margins (a layout engine would measure every panel's text at every
    save: most of the figure's time).
    """
    if len(params) not in (1, 2):
        raise ValueError("a sweep figure needs one or two varied parameters")
    shown = list(metrics)[:9]
    fig = _figure(13.0, 10.0, layout=None)
    fig.subplots_adjust(left=0.05, right=0.955, bottom=0.06, top=0.91, wspace=0.34, hspace=0.36)
    axes = fig.subplots(3, 3).ravel()
    for ax, name in zip(axes, shown, strict=False):
        if len(params) == 1:
            _line(ax, columns, params[0], name)
        elif _is_grid(columns, params):
            _heatmap(fig, ax, columns, params, name)
        else:
            _scatter(fig, ax, columns, params, name)
        ax.set_title(name, loc="left", fontsize=10)
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    heading = sweep_title(params, columns)
    fig.suptitle(f"{title}\n{heading}" if title else heading, fontsize=11)
    return fig


def _line(ax: Any, columns: Mapping[str, np.ndarray], param: str, name: str) -> None:
    x = columns[param]
    order = np.argsort(x)
    style = "o-" if x.size <= MARKED_POINTS else "-"
    ax.plot(x[order], columns[name][order], style, ms=3, lw=1.2)
    missing = np.isnan(columns[name])
    if np.any(missing):
        # x in data units, y in axes units: a row of crosses along the bottom edge
        ax.plot(
            x[missing],
            np.full(int(missing.sum()), 0.04),
            "x",
            color="tab:red",
            ms=6,
            transform=ax.get_xaxis_transform(),
            label=missing_label(name),
        )
        _legend_above(ax)
    ax.set_xlabel(param)
    ax.grid(True, alpha=0.3)


def _is_grid(columns: Mapping[str, np.ndarray], params: Sequence[str]) -> bool:
    """Whether the two keys' values form a grid (few empty cells), not scattered samples."""
    xs, ys = np.unique(columns[params[0]]), np.unique(columns[params[1]])
    return xs.size * ys.size <= GRID_CELLS_PER_VARIANT * columns[params[0]].size


def _heatmap(
    fig: Any, ax: Any, columns: Mapping[str, np.ndarray], params: Sequence[str], name: str
) -> None:
    xs, ys = np.unique(columns[params[0]]), np.unique(columns[params[1]])
    grid = np.full((ys.size, xs.size), np.nan)
    ix = np.searchsorted(xs, columns[params[0]])
    iy = np.searchsorted(ys, columns[params[1]])
    grid[iy, ix] = columns[name]
    present = np.zeros(grid.shape, dtype=bool)
    present[iy, ix] = True
    ex, ey = _edges(xs), _edges(ys)
    shown = np.ma.masked_invalid(grid)
    if _evenly_spaced(ex) and _evenly_spaced(ey):  # one image, far cheaper than a mesh
        extent = (ex[0], ex[-1], ey[0], ey[-1])
        mesh = ax.imshow(
            shown, extent=extent, origin="lower", aspect="auto", interpolation="nearest"
        )
    else:
        mesh = ax.pcolormesh(ex, ey, shown, shading="flat")
    fig.colorbar(mesh, ax=ax, fraction=0.08, pad=0.03).ax.tick_params(labelsize=8)
    runs = _row_runs(present & np.isnan(grid))
    if runs:
        from matplotlib.patches import Rectangle

        label = missing_label(name)
        for row, first, last in runs:
            # add_artist, not add_patch: inside the image, they need not widen the data limits
            ax.add_artist(
                Rectangle(
                    (ex[first], ey[row]),
                    ex[last + 1] - ex[first],
                    ey[row + 1] - ey[row],
                    facecolor="0.85",
                    edgecolor="0.45",
                    hatch="//",
                    lw=0.0,
                    label=label,
                )
            )
            label = "_nolegend_"
        _legend_above(ax)
    ax.set_xlabel(params[0])
    ax.set_ylabel(params[1])


def _row_runs(cells: np.ndarray) -> list[tuple[int, int, int]]:
    """(row, first column, last column) of each run of true cells along a row.

    >>> _row_runs(np.array([[True, True, False, True], [False, False, False, False]]))
    [(0, 0, 1), (0, 3, 3)]
    """
    padded = np.zeros((cells.shape[0], cells.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = cells
    steps = np.diff(padded, axis=1)
    starts, ends = np.argwhere(steps == 1), np.argwhere(steps == -1)
    return [(int(r), int(a), int(b) - 1) for (r, a), (_, b) in zip(starts, ends, strict=True)]


def _scatter(
    fig: Any, ax: Any, columns: Mapping[str, np.ndarray], params: Sequence[str], name: str
) -> None:
    """Sampled variants: one dot per variant coloured by the metric, crosses where unset."""
    x, y, value = columns[params[0]], columns[params[1]], columns[name]
    missing = np.isnan(value)
    dots = ax.scatter(x[~missing], y[~missing], c=value[~missing], s=8, lw=0, rasterized=True)
    fig.colorbar(dots, ax=ax, fraction=0.08, pad=0.03).ax.tick_params(labelsize=8)
    if np.any(missing):
        ax.plot(x[missing], y[missing], "x", color="tab:red", ms=4, label=missing_label(name))
        _legend_above(ax)
    ax.set_xlabel(params[0])
    ax.set_ylabel(params[1])


def _legend_above(ax: Any) -> None:
    """The legend right-aligned above the panel (the title is left-aligned), off the data."""
    ax.legend(
        loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False, borderaxespad=0.1
    )


def _evenly_spaced(edges: np.ndarray) -> bool:
    """Whether the cells between ``edges`` have one width (to a part in a million)."""
    widths = np.diff(edges)
    return bool(np.allclose(widths, widths[0], rtol=1e-6, atol=0.0))


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (unit width when there is a single centre)."""
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])
