#!/usr/bin/env python3
"""Time of the sweep figure (sweep.png) by sweep size: prints figures, asserts nothing.

Rows: a 3 x 3 grid, a 100 x 100 grid (10,000 variants) with no rise time in the low-friction
eighth of it (hatched cells, as a real sweep has), the same with no rise time in half of it,
and a one-key sweep of 10,000 values; every metric a panel. ``--csv sweep.csv`` times the
figure of a real sweep instead. Median of repeats, in this process (matplotlib imported first).

  .venv/bin/python scripts/bench_figure.py [--repeat 3] [--csv out/sweep.csv]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from omnid.offline.figure import sweep_figure
from omnid.offline.metrics import METRIC_COLUMNS
from omnid.offline.sweep_csv import read_sweep_csv

MU, MASS = "friction.mu_max", "robot.mass_kg"


def grid(n: int, no_rise_fraction: float) -> tuple[list[str], dict[str, np.ndarray]]:
    """An n x n sweep of mu_max (0.1..0.5) and mass; no rise time below a mu_max threshold."""
    rng = np.random.default_rng(0)
    mu, mass = np.meshgrid(np.linspace(0.1, 0.5, n), np.linspace(12.0, 22.0, n))
    columns = {MU: mu.ravel(), MASS: mass.ravel()}
    columns |= {name: rng.random(n * n) for name in METRIC_COLUMNS}
    columns["rise_time_s"][columns[MU] < 0.1 + 0.4 * no_rise_fraction] = np.nan
    return [MU, MASS], columns


def line(n: int) -> tuple[list[str], dict[str, np.ndarray]]:
    """A one-key sweep of n values of mu_max."""
    mu = np.linspace(0.1, 0.5, n)
    # smooth in the key, as a metric of a real sweep is (noise would make each line a zigzag
    # that costs the renderer far more than a sweep's curve)
    columns = {MU: mu} | {m: np.sin(k + 8.0 * mu) for k, m in enumerate(METRIC_COLUMNS)}
    return [MU], columns


def median_s(keys: list[str], columns: dict[str, np.ndarray], repeat: int, png: Path) -> float:
    metrics = [m for m in METRIC_COLUMNS if m in columns]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sweep_figure(keys, columns, metrics, png, "omnid sweep ...")
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="figures per row (default 3)")
    parser.add_argument("--csv", type=Path, help="time the figure of this sweep.csv instead")
    args = parser.parse_args()
    import matplotlib.figure  # noqa: F401 - its import is not the figure's cost

    with tempfile.TemporaryDirectory() as tmp:
        png = Path(tmp) / "sweep.png"
        if args.csv is not None:
            keys, columns = read_sweep_csv(args.csv)
            rows = [(f"{args.csv} ({len(columns[keys[0]])} variants)", keys, columns)]
        else:
            rows = [
                ("3 x 3 grid", *grid(3, 0.0)),
                ("100 x 100 grid, 1/8 without a rise time", *grid(100, 0.125)),
                ("100 x 100 grid, 1/2 without a rise time", *grid(100, 0.5)),
                ("one key, 10,000 values", *line(10_000)),
            ]
        median_s(*rows[0][1:], 1, png)  # fonts and caches loaded
        print(f"sweep figure (sweep.png), median of {args.repeat}")
        for label, keys, columns in rows:
            print(f"{label:<44} {median_s(keys, columns, args.repeat, png):6.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
