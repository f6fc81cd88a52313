"""``omnid simulate`` end to end through ``main``: CSV layout, physics of the result, errors."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from omnid.cli import main
from omnid.config import load_config
from omnid.trace import TRACE_COLUMNS, read_trace

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One 3 s run of the paper robot with the default command (2, 0, 0)."""
    out = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "--preset", "paper", "--duration", "3", "--out", str(out)]) == 0
    return out


def test_trace_has_the_exact_columns_and_1ms_rows(paper_run: Path) -> None:
    header = (paper_run / "trace.csv").read_text().splitlines()[0]
    assert header.split(",") == list(TRACE_COLUMNS)
    data = read_trace(paper_run / "trace.csv")
    assert data["t_s"].size == 3001
    assert data["t_s"][0] == 0.0
    np.testing.assert_allclose(np.diff(data["t_s"]), 1e-3, atol=1e-9)


def test_robot_reaches_the_command_and_motors_follow_the_inverse_kinematics(
    paper_run: Path,
) -> None:
    from omnid.physics import body_to_motor_radps

    data = read_trace(paper_run / "trace.csv")
    assert data["vx_mps"][0] == 0.0
    assert data["vx_mps"][-1] == pytest.approx(2.0, rel=0.01)
    assert abs(data["vy_mps"][-1]) < 0.02
    assert abs(data["omega_radps"][-1]) < 0.02
    params = load_config(preset=None).robot_params()
    expected = body_to_motor_radps(params, 2.0, 0.0, 0.0)
    final = [data[f"motor{i}_radps"][-1] for i in (1, 2, 3)]
    np.testing.assert_allclose(final, expected, atol=0.01 * np.abs(expected).max())


def test_figure_is_a_png(paper_run: Path) -> None:
    assert (paper_run / "figure.png").read_bytes()[:8] == PNG_MAGIC


def test_rotation_command_and_coarser_sampling(tmp_path: Path) -> None:
    args = ["simulate", "--preset", "none", "--command", "0,0,1.5", "--duration", "2"]
    assert main([*args, "--sample-period", "0.005", "--no-figure", "--out", str(tmp_path)]) == 0
    data = read_trace(tmp_path / "trace.csv")
    assert data["t_s"].size == 401
    np.testing.assert_allclose(np.diff(data["t_s"]), 5e-3, atol=1e-9)
    assert data["omega_radps"][-1] == pytest.approx(1.5, rel=0.01)
    assert np.abs(data["vx_mps"]).max() < 0.05
    assert not (tmp_path / "figure.png").exists()


@pytest.mark.parametrize(
    ("flags", "written"),
    [
        (["--no-figure"], {"trace.csv", "trace.mcap"}),
        (["--no-mcap"], {"trace.csv", "figure.png"}),
        (["--no-figure", "--no-mcap"], {"trace.csv"}),
    ],
)
def test_no_figure_and_no_mcap_skip_just_their_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: list[str], written: set[str]
) -> None:
    pytest.importorskip("foxglove")
    argv = ["simulate", "--preset", "none", "--duration", "0.05", "--out", str(tmp_path), *flags]
    assert main(argv) == 0
    assert {p.name for p in tmp_path.iterdir()} == written
    assert capsys.readouterr().out.count("wrote ") == len(written)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--command", "2,0"], "expected VX,VY,OMEGA"),
        (["--command", "a,b,c"], "must be numbers"),
        (["--sample-period", "0.0025"], "whole multiple of the controller period 0.001 s"),
        (["--duration", "-1"], "--duration -1"),
        (["--set", "friction.mu_max=-1"], "--set: friction.mu_max = -1.0"),
        (["--set", "frction.mu_max=1"], "did you mean [friction]?"),
    ],
)
def test_bad_options_exit_2_with_a_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    argv = ["simulate", "--preset", "none", "--duration", "0.01", "--out", str(tmp_path), *extra]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_without_matplotlib_the_csv_is_still_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    argv = ["simulate", "--preset", "none", "--duration", "0.05", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert (tmp_path / "trace.csv").exists()
    assert not (tmp_path / "figure.png").exists()
    err = capsys.readouterr().err
    assert "pip install 'omnid[plot]'" in err
    assert f"omnid plot {tmp_path / 'trace.csv'}" in err


def test_unwritable_output_is_a_runtime_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    argv = ["simulate", "--preset", "none", "--duration", "0.01", "--out", str(blocker / "sub")]
    assert main(argv) == 1
    assert capsys.readouterr().err.startswith("omnid simulate: error: ")
