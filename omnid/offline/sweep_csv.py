"""``sweep.csv``: one row per variant, the varied keys (``section.key``) then the metrics."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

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
