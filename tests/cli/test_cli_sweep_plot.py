"""``omnid sweep`` (one batch, grid shape, metrics equal to single runs) and ``omnid plot``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from omnid.cli import main
from omnid.offline.metrics import METRIC_COLUMNS, BodyCommand, trace_metrics
from omnid.offline.sweep_csv import read_sweep_csv
from omnid.trace import columns_to_rows, read_trace

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
BASE = ["--preset", "none", "--duration", "2.5"]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep")
    argv = ["sweep", *BASE, "--set", "friction.mu_max=0.2:0.4:3", "--set", "robot.mass_kg=15:19:2"]
    assert main([*argv, "--out", str(out)]) == 0
    return out


def test_grid_shape_and_columns(sweep_dir: Path) -> None:
    keys, cols = read_sweep_csv(sweep_dir / "sweep.csv")
    assert keys == ["friction.mu_max", "robot.mass_kg"]
    header = (sweep_dir / "sweep.csv").read_text().splitlines()[0].split(",")
    assert header == ["variant", *keys, *METRIC_COLUMNS]
    assert cols["variant"].tolist() == [0, 1, 2, 3, 4, 5]
    assert cols["friction.mu_max"].tolist() == pytest.approx([0.2, 0.2, 0.3, 0.3, 0.4, 0.4])
    assert cols["robot.mass_kg"].tolist() == [15, 19, 15, 19, 15, 19]
    assert (sweep_dir / "sweep.png").read_bytes()[:8] == PNG_MAGIC


def test_metrics_follow_the_physics(sweep_dir: Path) -> None:
    _, cols = read_sweep_csv(sweep_dir / "sweep.csv")
    np.testing.assert_allclose(cols["final_vx_mps"], 2.0, rtol=0.01)
    rise = cols["rise_time_s"].reshape(3, 2)  # [mu, mass]
    assert np.all(np.diff(rise, axis=0) < 0), "more grip must accelerate faster"
    assert np.all(rise[:, 1] > rise[:, 0]), "a heavier robot with the same loads is slower"
    assert np.all(cols["energy_drawn_j"] > 0)
    assert np.all(cols["peak_slip_mps"] > 0.05)


def test_a_batch_row_equals_the_single_robot_run(sweep_dir: Path, tmp_path: Path) -> None:
    argv = ["simulate", *BASE, "--set", "friction.mu_max=0.3", "--set", "robot.mass_kg=19"]
    assert main([*argv, "--no-figure", "--out", str(tmp_path)]) == 0
    single = trace_metrics(
        columns_to_rows(read_trace(tmp_path / "trace.csv")), BodyCommand(2.0, 0.0, 0.0)
    )
    _, cols = read_sweep_csv(sweep_dir / "sweep.csv")
    for name in METRIC_COLUMNS:  # the CSV rounds to 9 significant digits
        assert cols[name][3] == pytest.approx(single[name], rel=1e-6, abs=1e-6), name


def test_three_axes_write_no_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["sweep", "--preset", "none", "--duration", "0.05", "--out", str(tmp_path)]
    axes = ["friction.mu_max=0.2:0.3:2", "robot.mass_kg=15:17:2", "controller.kp=0.05:0.1:2"]
    assert main(argv + [x for a in axes for x in ("--set", a)]) == 0
    keys, cols = read_sweep_csv(tmp_path / "sweep.csv")
    assert len(keys) == 3 and cols["variant"].size == 8
    assert not (tmp_path / "sweep.png").exists()
    assert "one or two keys" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["robot.mass_kg=20"], "at least one --set section.key=START:STOP:COUNT"),
        (["friction.mu_mx=0.1:0.2:2"], "did you mean friction.mu_max?"),
        (["daemon.time_scale=1:2:2"], "only physics keys can vary"),
        (["friction.mu_max=-0.1:0.2:2"], "sweep: friction.mu_max = -0.1: a finite number > 0"),
        (["friction.mu_max=0.1:0.2:0"], "COUNT must be >= 1"),
        (["controller.rate_hz=500:1000:2"], "cannot vary in a batch"),
        (["encoder.lines_per_rev=100:150:4"], "whole-number"),
    ],
)
def test_sweep_errors_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], sets: list[str], message: str
) -> None:
    argv = ["sweep", "--preset", "none", "--duration", "0.01", "--out", str(tmp_path)]
    assert main(argv + [x for s in sets for x in ("--set", s)]) == 2
    assert message in capsys.readouterr().err


def test_plot_redraws_a_trace_and_a_sweep(sweep_dir: Path, tmp_path: Path) -> None:
    argv = ["simulate", "--preset", "none", "--duration", "0.2", "--no-figure", "--out"]
    assert main([*argv, str(tmp_path)]) == 0
    assert main(["plot", str(tmp_path / "trace.csv")]) == 0
    assert (tmp_path / "trace.png").read_bytes()[:8] == PNG_MAGIC
    out = tmp_path / "s.png"
    assert main(["plot", str(sweep_dir / "sweep.csv"), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_plot_rejects_what_is_not_a_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,x_m\n0,0\n")
    assert main(["plot", str(bad)]) == 2
    assert "not an omnid trace; missing columns: y_m" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.csv")]) == 2
    assert "cannot read" in capsys.readouterr().err
