"""The trace CSV: exact column order, round trip, and clear errors for files that are not traces."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from omnid.trace import (
    TRACE_COLUMNS,
    TraceFormatError,
    TraceWriter,
    columns_to_rows,
    read_trace,
    sample_rows,
)


def test_columns_are_exactly_the_documented_list() -> None:
    wheel = [
        f"{q}{i}_{u}"
        for i in (1, 2, 3)
        for q, u in (
            ("slip", "mps"),
            ("force", "n"),
            ("wheel", "radps"),
            ("motor", "radps"),
            ("current", "a"),
            ("voltage", "v"),
        )
    ]
    body = ["t_s", "x_m", "y_m", "heading_rad", "vx_mps", "vy_mps", "omega_radps"]
    assert list(TRACE_COLUMNS) == body + wheel
    assert TRACE_COLUMNS[7:13] == (
        "slip1_mps",
        "force1_n",
        "wheel1_radps",
        "motor1_radps",
        "current1_a",
        "voltage1_v",
    )


def _fake_robots(n: int) -> SimpleNamespace:
    def body(k: float) -> np.ndarray:
        return np.arange(n) + k

    def wheels(k: float) -> np.ndarray:
        return np.arange(n * 3, dtype=float).reshape(n, 3) + k

    return SimpleNamespace(
        t_s=0.25,
        x_m=body(0.1),
        y_m=body(0.2),
        heading_rad=body(0.3),
        vx_mps=body(0.4),
        vy_mps=body(0.5),
        omega_radps=body(0.6),
        slip_mps=wheels(100),
        force_n=wheels(200),
        wheel_radps=wheels(300),
        motor_radps=wheels(400),
        current_a=wheels(500),
        voltage_v=wheels(600),
    )


def test_sample_rows_puts_each_wheel_quantity_in_its_column() -> None:
    rows = sample_rows(_fake_robots(2))
    assert rows.shape == (2, 25)
    col = {name: k for k, name in enumerate(TRACE_COLUMNS)}
    assert rows[1, col["t_s"]] == 0.25
    assert rows[1, col["vx_mps"]] == 1.4
    # robot 1, wheel 3 is element [1, 2] = 5 of the (2, 3) arrays
    assert rows[1, col["force3_n"]] == 205.0
    assert rows[0, col["slip2_mps"]] == 101.0
    assert rows[1, col["voltage1_v"]] == 603.0


def test_write_then_read_round_trips(tmp_path: Path) -> None:
    rows = np.random.default_rng(1).normal(size=(4, 25))
    path = tmp_path / "t.csv"
    with TraceWriter(path) as w:
        w.write(rows[:2])
        w.write(rows[2])
        w.write(rows[3])
    assert w.rows_written == 4
    assert path.read_text().splitlines()[0] == ",".join(TRACE_COLUMNS)
    back = columns_to_rows(read_trace(path))
    np.testing.assert_allclose(back, rows, rtol=1e-8)
    with TraceWriter(tmp_path / "u.csv") as bad, pytest.raises(ValueError, match="25 columns"):
        bad.write(np.zeros((1, 3)))


def test_not_a_trace(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(
        TraceFormatError, match=r"bad\.csv: not an omnid trace; missing columns: t_s"
    ):
        read_trace(bad)
    empty = tmp_path / "empty.csv"
    empty.write_text(",".join(TRACE_COLUMNS) + "\n")
    with pytest.raises(TraceFormatError, match="no data rows"):
        read_trace(empty)
    garbled = tmp_path / "garbled.csv"
    garbled.write_text(",".join(TRACE_COLUMNS) + "\n" + ",".join(["x"] * 25) + "\n")
    with pytest.raises(TraceFormatError, match="bad data line"):
        read_trace(garbled)
    with pytest.raises(TraceFormatError, match="cannot read"):
        read_trace(tmp_path / "missing.csv")
