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
