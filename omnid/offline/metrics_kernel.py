"""Step-response metrics accumulated inside the physics loop (numba): no trace is kept.

Each robot advances ``count`` controller periods per sample with the physics' own
``batch_step.advance_one`` (the same call, and so the same bits, as ``Robots.tick_recorded``)
and folds the sample into its running metrics at once, so a sweep's per-sample work never
reaches Python or memory. The arithmetic repeats :meth:`MetricsAccumulator.update`'s numpy
expressions operation by operation (same order, numpy's NaN rules for maxima), so the metrics
are bit-identical (tested against stored ``sweep.csv`` rows).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from omnid.physics.batch_step import advance_one
from omnid.physics.jit import jit
from omnid.physics.kernel import NWK
from omnid.physics.robots import Robots

#: how progress is computed: none (zero command), linear part of the command, pure rotation
PROGRESS_KIND = {"none": 0, "linear": 1, "rotation": 2}
_NONE, _LINEAR = PROGRESS_KIND["none"], PROGRESS_KIND["linear"]


@jit(inline="always")
def _maximum(a: float, b: float) -> float:
    """``np.maximum(a, b)``: ``a`` when ``a >= b`` or ``a`` is NaN, else ``b``."""
    return a if (a >= b or a != a) else b


@jit(inline="always")
def _fold(r, S, cols, acc, kind, cx, cy, scale, t0, t1, first_t):
    """Fold robot ``r``'s current state (the sample at ``t1``) into its row of ``acc``."""
    # acc columns: rise, peak progress, peak current, peak slip, energy, last power, last progress
    power = 0.0
    peak_i = abs(S[r, cols[3]])
    peak_s = abs(S[r, cols[9]])
    for j in range(3):
        p = S[r, cols[6 + j]] * S[r, cols[3 + j]]
        power_j = p if (p >= 0.0 or p != p) else 0.0
        power = power_j if j == 0 else power + power_j
        if j > 0:
            peak_i = _maximum(peak_i, abs(S[r, cols[3 + j]]))
            peak_s = _maximum(peak_s, abs(S[r, cols[9 + j]]))
    acc[r, 4] += 0.5 * (acc[r, 5] + power) * (t1 - t0)
    if kind != _NONE:
        if kind == _LINEAR:
            progress = (S[r, cols[0]] * cx + S[r, cols[1]] * cy) / scale
        else:
            progress = S[r, cols[2]] / scale
        p0 = acc[r, 6]
        if acc[r, 0] != acc[r, 0] and p0 < 0.9 and progress >= 0.9:
            frac = (0.9 - p0) / (progress - p0)
            acc[r, 0] = (t0 + frac * (t1 - t0)) - first_t
        acc[r, 1] = _maximum(acc[r, 1], progress)
        acc[r, 6] = progress
    acc[r, 2] = _maximum(acc[r, 2], peak_i)
    acc[r, 3] = _maximum(acc[r, 3], peak_s)
    acc[r, 5] = power


@jit(inline="always")
def _one(P, S, mode, opened, stuck, limited, vsat, enc, count, samples, tick0, rate_hz, wk, r,
         cols, acc, kind, cx, cy, scale, first_t):  # fmt: skip
    rejected = 0
    t0 = tick0 / rate_hz
    for k in range(samples):
        rejected += advance_one(
            P[r], S[r], mode[r], opened[r], stuck[r], limited[r], vsat[r], enc[r], count,
            tick0 + k * count, wk,
        )  # fmt: skip
        t1 = (tick0 + (k + 1) * count) / rate_hz
        _fold(r, S, cols, acc, kind, cx, cy, scale, t0, t1, first_t[r])
        t0 = t1
    return rejected


@jit()
def advance_metrics(P, S, mode, opened, stuck, limited, vsat, enc, rejects, count, tick0,
                    samples, rate_hz, cols, acc, kind, cx, cy, scale, first_t):  # fmt: skip
    """``samples`` times ``count`` periods of every robot, each sample folded into ``acc``."""
    wk = np.empty((NWK, 3))
    for r in range(S.shape[0]):
        rejects[r] += _one(P, S, mode, opened, stuck, limited, vsat, enc, count, samples, tick0,
                           rate_hz, wk, r, cols, acc, kind, cx, cy, scale, first_t)  # fmt: skip


@jit(parallel=True)
def advance_metrics_parallel(P, S, mode, opened, stuck, limited, vsat, enc, rejects, count,
                             tick0, samples, rate_hz, cols, acc, kind, cx, cy, scale,
                             first_t):  # fmt: skip
    """:func:`advance_metrics` with the robots spread over numba's threads (same bits)."""
    for r in prange(S.shape[0]):
        wk = np.empty((NWK, 3))
        rejects[r] += _one(P, S, mode, opened, stuck, limited, vsat, enc, count, samples, tick0,
                           rate_hz, wk, r, cols, acc, kind, cx, cy, scale, first_t)  # fmt: skip


def metric_columns() -> np.ndarray:
    """State columns of vx, vy, omega, current 1..3, voltage 1..3, slip 1..3 (``Robots``)."""
    body = [Robots.state_column(a) for a in ("vx_mps", "vy_mps", "omega_radps")]
    wheel_attrs = ("current_a", "voltage_v", "slip_mps")
    wheels = [Robots.state_column(a, w) for a in wheel_attrs for w in range(3)]
    return np.array(body + wheels, dtype=np.intp)


def run_kernel(
    robots: Robots,
    count: int,
    samples: int,
    acc: np.ndarray,
    progress: tuple[int, float, float, float],
    first_t: np.ndarray,
) -> None:
    """Advance ``robots`` by ``samples * count`` periods, folding every sample into ``acc``.

    ``progress`` is (kind, command vx, command vy, divisor) as ``MetricsAccumulator`` has it.
    """
    kind, cx, cy, scale = progress
    extra = (int(samples), robots.rate_hz, metric_columns(), acc, kind, cx, cy, scale, first_t)
    robots.advance_through(advance_metrics, advance_metrics_parallel, count, samples, *extra)
