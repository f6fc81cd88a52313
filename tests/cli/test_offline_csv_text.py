"""The numba CSV formatter writes exactly what Python's ``'%.9g' %`` writes."""

from __future__ import annotations

import numpy as np

from omnid.offline.csv_text import format_table

EDGES = [
    0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, -1e-310, 1e308, 0.5, 1.5, 2.5, 1e-4, 9.99999999e-5,
    1e-5, 0.0001, 123456789.0, 1234567895.0, 1234567885.0, 999999999.5, 9.999999995,
    99999999.95, 0.00009999999995, 1e16, 1e9, 1e8, 999999999.0, 0.1 + 0.2, -2.0**-30, 1e22,
    1e23, 1e-22, 1e-23, 4.35025752, 3.61659991,
]  # fmt: skip


def _python(table: np.ndarray) -> str:
    row = ",".join(["%.9g"] * table.shape[1]) + "\n"
    return (row * table.shape[0]) % tuple(table.ravel().tolist())


def test_edge_values() -> None:
    table = np.array(EDGES).reshape(-1, 2)
    assert format_table(table) == _python(table)


def test_literal_text() -> None:
    table = np.array([[0.0, -0.0, 1e-5, 0.1 + 0.2], [123456789012.0, np.nan, -2.5, 1e300]])
    assert format_table(table) == "0,-0,1e-05,0.3\n1.23456789e+11,nan,-2.5,1e+300\n"


def test_random_values_of_every_magnitude_and_halfway_cases() -> None:
    rng = np.random.default_rng(7)
    n = 200_000
    parts = [
        rng.standard_normal(n) * 10.0 ** rng.integers(-25, 30, n),
        np.arange(n) / 1000.0,  # sample times
        rng.integers(-(10**12), 10**12, n).astype(float),
        (rng.integers(0, 10**9, n) * 10 + 5).astype(float),  # ties of the tenth digit
        (rng.integers(0, 10**9, n) + 0.5) / 10.0 ** rng.integers(0, 12, n),
        rng.integers(0, 2**63, n, dtype=np.uint64).view(np.float64),  # any bit pattern
    ]
    table = np.concatenate(parts).reshape(-1, 6)
    assert format_table(table) == _python(table)


def test_empty_and_single_column() -> None:
    assert format_table(np.empty((0, 3))) == ""
    assert format_table(np.array([[1.0], [2.0]])) == "1\n2\n"
