"""The offline trace format, defined once: ``omnid simulate``, ``omnid record`` and ``omnid plot``.

A trace is a CSV file with a header line naming :data:`TRACE_COLUMNS` in this order and one row
per sample. Body quantities are in the robot frame (vx, vy, omega), pose in the field frame;
per-wheel columns are numbered 1..3 like the paper's wheels.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from omnid.errors import UsageError

#: Body columns: name of the column, attribute of ``Robots`` ((N,) arrays).
BODY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("x_m", "x_m"),
    ("y_m", "y_m"),
    ("heading_rad", "heading_rad"),
    ("vx_mps", "vx_mps"),
    ("vy_mps", "vy_mps"),
    ("omega_radps", "omega_radps"),
)
#: Per-wheel columns: column name pattern, attribute of ``Robots`` ((N, 3) arrays).
WHEEL_COLUMNS: tuple[tuple[str, str], ...] = (
    ("slip{i}_mps", "slip_mps"),
    ("force{i}_n", "force_n"),
    ("wheel{i}_radps", "wheel_radps"),
    ("motor{i}_radps", "motor_radps"),
    ("current{i}_a", "current_a"),
    ("voltage{i}_v", "voltage_v"),
)
#: Every column of a trace, in file order.
TRACE_COLUMNS: tuple[str, ...] = (
    ("t_s",)
    + tuple(name for name, _ in BODY_COLUMNS)
    + tuple(pattern.format(i=i) for i in (1, 2, 3) for pattern, _ in WHEEL_COLUMNS)
)
#: Column name -> index in a trace row.
COLUMN_INDEX: Mapping[str, int] = {name: k for k, name in enumerate(TRACE_COLUMNS)}
#: rows formatted at once when writing (bounds the text held at once)
_WRITE_BLOCK_ROWS = 8192


class TraceFormatError(UsageError):
    """A file is not a trace: names the file and what is wrong."""


def state_columns() -> np.ndarray:
    """The ``Robots`` state columns of trace columns 1.. (every column but ``t_s``), in order."""
    from omnid.physics import Robots

    body = [Robots.state_column(attr) for _, attr in BODY_COLUMNS]
    wheels = [Robots.state_column(attr, w) for w in range(3) for _, attr in WHEEL_COLUMNS]
    return np.array(body + wheels, dtype=np.intp)


def sample_rows(robots: Any) -> np.ndarray:
    """One trace row per robot of the batch, shape (N, len(TRACE_COLUMNS)), at ``robots.t_s``."""
    n = np.shape(robots.x_m)[0]
    rows = np.empty((n, len(TRACE_COLUMNS)))
    rows[:, 0] = robots.t_s
    for k, (_, attr) in enumerate(BODY_COLUMNS, start=1):
        rows[:, k] = getattr(robots, attr)
    base = 1 + len(BODY_COLUMNS)
    width = len(WHEEL_COLUMNS)
    for j, (_, attr) in enumerate(WHEEL_COLUMNS):
        values = np.asarray(getattr(robots, attr), dtype=float)
        for wheel in range(3):
            rows[:, base + wheel * width + j] = values[:, wheel]
    return rows


def format_rows(block: np.ndarray) -> str:
    """Trace rows as CSV text, ``%.9g`` like ``numpy.savetxt`` (formatted in numba)."""
    from omnid.offline.csv_text import format_table

    return format_table(block)


class TraceWriter:
    """Writes the header, then rows as they come; usable as a context manager."""

    def __init__(self, target: Path | str | TextIO) -> None:
        if isinstance(target, (str, Path)):
            self._file: TextIO = open(target, "w", encoding="utf-8", newline="")  # noqa: SIM115
            self._owned = True
        else:
            self._file = target
            self._owned = False
        self._file.write(",".join(TRACE_COLUMNS) + "\n")
        self.rows_written = 0

    def write(self, rows: np.ndarray) -> None:
        """Append rows, shape (k, len(TRACE_COLUMNS)), one row, or a block of samples
        (B, N, len(TRACE_COLUMNS)) as ``run_batch`` gives them (rows in that order)."""
        block = np.atleast_2d(np.asarray(rows, dtype=float))
        if block.shape[-1] != len(TRACE_COLUMNS):
            raise ValueError(f"trace rows need {len(TRACE_COLUMNS)} columns, got {block.shape[-1]}")
        block = block.reshape(-1, len(TRACE_COLUMNS))
        for start in range(0, block.shape[0], _WRITE_BLOCK_ROWS):
            self._file.write(format_rows(block[start : start + _WRITE_BLOCK_ROWS]))
        self.rows_written += block.shape[0]

    def close(self) -> None:
        if self._owned:
            self._file.close()
        else:
            self._file.flush()

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_trace(path: Path | str) -> dict[str, np.ndarray]:
    """Read a trace CSV into column arrays; TraceFormatError names the file and the problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise TraceFormatError(f"{path}: cannot read: {exc}") from None
    header, _, body = text.partition("\n")
    names = [name.strip() for name in header.split(",")]
    missing = [c for c in TRACE_COLUMNS if c not in names]
    if missing:
        raise TraceFormatError(f"{path}: not an omnid trace; missing columns: {', '.join(missing)}")
    if not body.strip():
        raise TraceFormatError(f"{path}: no data rows")
    try:
        table = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise TraceFormatError(f"{path}: bad data line: {exc}") from None
    if table.shape[1] != len(names):
        raise TraceFormatError(f"{path}: {table.shape[1]} values per row, header has {len(names)}")
    return {name: table[:, k] for k, name in enumerate(names)}


def columns_to_rows(data: Mapping[str, np.ndarray]) -> np.ndarray:
    """Stack trace columns (as returned by :func:`read_trace`) into rows in TRACE_COLUMNS order."""
    return np.column_stack([np.asarray(data[name], dtype=float) for name in TRACE_COLUMNS])
