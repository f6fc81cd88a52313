"""Figures: the path panel is to scale; sweep.png names its command and explains empty cells."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import omnid.cli.sweep as sweep_cli  # noqa: E402
from omnid.cli import main  # noqa: E402
from omnid.offline.figure import draw_sweep, draw_trace, sweep_figure  # noqa: E402
from omnid.offline.metrics import METRIC_COLUMNS  # noqa: E402
from omnid.offline.sweep_csv import read_sweep_csv  # noqa: E402
from omnid.trace import TRACE_COLUMNS  # noqa: E402

NO_RISE = "no rise time (never reached 90%)"


def _titled(fig: Any, prefix: str) -> Any:
    (ax,) = [a for a in fig.axes if a.get_title(loc="left").startswith(prefix)]
    return ax


def test_path_panel_has_equal_scales_on_both_axes() -> None:
    # a path 8 m long and 0.5 m wide: independent scales would stretch y about 16 times
    t = np.linspace(0.0, 4.0, 401)
    data = {name: np.zeros_like(t) for name in TRACE_COLUMNS}
    data["t_s"] = t
    data["x_m"] = 2.0 * t
    data["y_m"] = -0.5 * (t / 4.0) ** 2
    fig = draw_trace(data, "title")
    ax = _titled(fig, "(e) path")
    assert ax.get_aspect() == 1.0
    assert ax.get_adjustable() == "datalim"
    fig.draw_without_rendering()  # applies the aspect (layout) as savefig does
    origin, ex, ey = ax.transData.transform([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)])
    # one metre along x and along y cover the same number of pixels
    assert np.linalg.norm(ex - origin) == pytest.approx(np.linalg.norm(ey - origin), rel=1e-6)


def _hatched(ax: Any) -> list[Any]:
    return [p for p in ax.patches if p.get_hatch()]


def test_sweep_cells_without_a_rise_time_are_hatched_and_explained() -> None:
    mu = np.array([0.02, 0.02, 0.25, 0.25])
    mass = np.array([15.0, 19.0, 15.0, 19.0])
    columns = {name: np.linspace(1.0, 2.0, 4) for name in METRIC_COLUMNS}
    columns["rise_time_s"] = np.array([np.nan, np.nan, 0.4, 0.5])
    columns["friction.mu_max"], columns["robot.mass_kg"] = mu, mass
    fig = draw_sweep(["friction.mu_max", "robot.mass_kg"], columns, list(METRIC_COLUMNS)[:2])
    rise, overshoot = _titled(fig, "rise_time_s"), _titled(fig, "overshoot_pct")
    cells = _hatched(rise)
    assert len(cells) == 2
    # the hatched cells are the two at mu_max = 0.02 (x edges 0.02 -/+ half the spacing)
    assert sorted(round(c.get_x() + c.get_width() / 2, 9) for c in cells) == [0.02, 0.02]
    assert [t.get_text() for t in rise.get_legend().get_texts()] == [NO_RISE]
    assert _hatched(overshoot) == [] and overshoot.get_legend() is None
    assert fig.get_suptitle().startswith("sweep of friction.mu_max (0.02 .. 0.25, 2 values)")


def test_one_key_sweep_marks_variants_without_a_rise_time() -> None:
    columns = {name: np.array([1.0, 2.0, 3.0]) for name in METRIC_COLUMNS}
    columns["rise_time_s"] = np.array([np.nan, 0.5, 0.4])
    columns["friction.mu_max"] = np.array([0.02, 0.2, 0.4])
    fig = draw_sweep(["friction.mu_max"], columns, ["rise_time_s"])
    ax = _titled(fig, "rise_time_s")
    (marks,) = [line for line in ax.get_lines() if line.get_label() == NO_RISE]
    assert marks.get_xdata().tolist() == [0.02]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [NO_RISE]


def test_omnid_sweep_titles_its_figure_with_the_command_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    titles: list[str] = []

    def spy(*args: Any) -> Path:
        titles.append(args[4])
        return sweep_figure(*args)

    monkeypatch.setattr(sweep_cli, "sweep_figure", spy)
    # at 0.02 the traction limit (0.11 m/s^2) cannot reach 0.45 m/s within 1 s
    sets = ["--set", "friction.mu_max=0.02:0.25:2", "--set", "robot.mass_kg=15:19:2"]
    argv = ["sweep", "--preset", "paper", *sets, "--command", "0.5,0,0", "--duration", "1"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    expected = shlex.join(["omnid", *argv, "--sample-period", "0.001"])
    assert titles == [expected]
    keys, columns = read_sweep_csv(tmp_path / "sweep.csv")
    assert np.isnan(columns["rise_time_s"]).tolist() == [True, True, False, False]
    fig = draw_sweep(keys, columns, ["rise_time_s"], titles[0])
    assert fig.get_suptitle().splitlines()[0] == expected
    assert len(_hatched(_titled(fig, "rise_time_s"))) == 2
    assert (tmp_path / "sweep.png").stat().st_size > 10_000


def _big_grid(n: int = 100) -> tuple[list[str], dict[str, np.ndarray]]:
    """An n x n sweep (n * n variants) without a rise time where mu_max < 0.15."""
    mu, mass = np.meshgrid(np.linspace(0.1, 0.5, n), np.linspace(12.0, 22.0, n))
    columns = {"friction.mu_max": mu.ravel(), "robot.mass_kg": mass.ravel()}
    columns |= {
        name: np.sin(k + columns["friction.mu_max"]) for k, name in enumerate(METRIC_COLUMNS)
    }
    columns["rise_time_s"][columns["friction.mu_max"] < 0.15] = np.nan
    return ["friction.mu_max", "robot.mass_kg"], columns


def test_a_10000_variant_sweep_figure_has_every_panel_and_marks_exactly_the_unset_cells(
    tmp_path: Path,
) -> None:
    keys, columns = _big_grid()
    png = sweep_figure(keys, columns, list(METRIC_COLUMNS), tmp_path / "sweep.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig = draw_sweep(keys, columns, list(METRIC_COLUMNS))
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left") for ax in panels] == list(METRIC_COLUMNS)[:9]
    for ax in panels:  # one 100 x 100 image each, the variant's value in its cell
        (image,) = ax.get_images()
        assert image.get_array().shape == (100, 100)
    overshoot = _titled(fig, "overshoot_pct").get_images()[0].get_array()
    assert overshoot[37, 59] == columns["overshoot_pct"][37 * 100 + 59]
    rise = _titled(fig, "rise_time_s")
    cells = _hatched(rise)
    assert len(cells) == 100  # one run per row, not one patch per cell
    # together they cover the unset cells and nothing else: 13 of 100 columns in each row
    cell_area = (0.4 / 99) * (10.0 / 99)
    unset = int(np.isnan(columns["rise_time_s"]).sum())
    assert unset == 1300
    covered = sum(c.get_width() * c.get_height() for c in cells)
    assert covered == pytest.approx(unset * cell_area, rel=1e-9)
    step = 0.4 / 99  # each run from the grid's left edge to halfway past mu_max's 13th value
    assert {round(c.get_x(), 12) for c in cells} == {round(0.1 - step / 2, 12)}
    assert {round(c.get_x() + c.get_width(), 12) for c in cells} == {round(0.1 + 12.5 * step, 12)}
    assert [t.get_text() for t in rise.get_legend().get_texts()] == [NO_RISE]


def test_a_10000_point_one_key_sweep_draws_lines_without_markers() -> None:
    mu = np.linspace(0.1, 0.5, 10_000)
    columns = {name: np.cos(mu) for name in METRIC_COLUMNS} | {"friction.mu_max": mu}
    fig = draw_sweep(["friction.mu_max"], columns, ["rise_time_s", "overshoot_pct"])
    (curve,) = _titled(fig, "rise_time_s").get_lines()
    assert curve.get_marker() in ("None", None, "")
    assert curve.get_xdata().size == 10_000


def test_sampled_two_key_variants_are_a_scatter_not_a_grid_of_every_value_pair() -> None:
    rng = np.random.default_rng(3)
    columns = {name: rng.random(5000) for name in METRIC_COLUMNS}
    columns |= {"friction.mu_max": rng.random(5000), "robot.mass_kg": rng.random(5000)}
    columns["rise_time_s"][:10] = np.nan
    fig = draw_sweep(["friction.mu_max", "robot.mass_kg"], columns, ["rise_time_s"])
    ax = _titled(fig, "rise_time_s")
    assert ax.get_images() == []
    (dots,) = ax.collections
    assert len(dots.get_offsets()) == 4990
    (crosses,) = [line for line in ax.get_lines() if line.get_label() == NO_RISE]
    assert crosses.get_xdata().tolist() == columns["friction.mu_max"][:10].tolist()
