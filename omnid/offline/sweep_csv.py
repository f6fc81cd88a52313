"""``sweep.csv``: one row per variant, the varied keys (``section.key``) then the metrics."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from omnid.offline.csv_text import format_table

VARIANT_COLUMN = "variant"


def write_sweep_csv(
    path: Path,
    keys: Sequence[str],
    values: Sequence[Mapping[str, float]],
    metrics: Mapping[str, np.ndarray],
) -> None:
    """Write variant index, varied key values and metric columns (NaN as ``nan``)."""
    names = [VARIANT_COLUMN, *keys, *metrics]
    n = len(values)
    table = np.empty((n, len(names)))
    table[:, 0] = np.arange(n)
    for j, key in enumerate(keys, start=1):
        table[:, j] = [v[key] for v in values]
    for j, name in enumerate(metrics, start=1 + len(keys)):
        table[:, j] = metrics[name]
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(names) + "\n")
        np.savetxt(f, table, delimiter=",", fmt="%.9g")


def read_sweep_csv(path: Path) -> tuple[list[str], dict[str, np.ndarray]]:
    """(varied keys, column arrays) of a sweep CSV; ValueError naming the file if it is not one."""
    text = Path(path).read_text(encoding="utf-8")
    header, _, body = text.partition("\n")
    names = [n.strip() for n in header.split(",")]
    if not names or names[0] != VARIANT_COLUMN:
        raise ValueError(f"{path}: not a sweep CSV (first column is not {VARIANT_COLUMN!r})")
    if not body.strip():
        raise ValueError(f"{path}: no data rows")
    try:
        table = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: bad data line: {exc}") from None
    if table.shape[0] == 0 or table.shape[1] != len(names):
        raise ValueError(f"{path}: rows do not match the header's {len(names)} columns")
    keys = [n for n in names[1:] if "." in n]
    return keys, {name: table[:, k] for k, name in enumerate(names)}


class SweepCsvWriter:
    """Streams ``sweep.csv``: chunks arrive in any order and leave in variant order.

    A chunk that arrives early waits until the chunks before it are written or skipped, so at
    most the chunks in flight are held; the header is written at once.
    """

    def __init__(
        self,
        path: Path,
        keys: Sequence[str],
        metric_names: Sequence[str],
        ordered: bool = True,
    ) -> None:
        """``ordered=False`` writes each chunk as it is added (a list of failed variants)."""
        self._ordered = ordered
        self._file = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        self._file.write(",".join([VARIANT_COLUMN, *keys, *metric_names]) + "\n")
        self._width = 1 + len(keys) + len(metric_names)
        self._next = 0
        self._waiting: dict[int, tuple[int, np.ndarray | None]] = {}
        self.rows_written = 0

    def add(self, start: int, values: np.ndarray, metrics: np.ndarray) -> None:
        """Rows of variants ``start..``: their varied values (n, K) and metrics (n, M)."""
        n = values.shape[0]
        table = np.empty((n, self._width))
        table[:, 0] = np.arange(start, start + n)
        table[:, 1 : 1 + values.shape[1]] = values
        table[:, 1 + values.shape[1] :] = metrics
        if not self._ordered:
            self._next = start
        self._waiting[start] = (n, table)
        self._drain()

    def skip(self, start: int, count: int) -> None:
        """Variants ``start..start+count-1`` have no rows (their chunk failed)."""
        self._waiting[start] = (count, None)
        self._drain()

    def _drain(self) -> None:
        while self._next in self._waiting:
            n, table = self._waiting.pop(self._next)
            if table is not None:
                self._file.write(format_table(table))
                self.rows_written += n
            self._next += n

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> SweepCsvWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
