"""The batch step: every robot of a batch advanced by the per-robot physics of ``kernel``.

:func:`advance_one` is one robot's step over ``count`` controller periods (firmware tick, then
the substeps, then the encoder); :func:`advance` loops it over the batch, so N = 1 and
N = 10,000 run the same code, and :func:`advance_parallel` is the same loop over numba's
threads. The ``_recorded`` pair also stores chosen state columns after every ``count``.
Kernels outside physics (the sweep metrics) build on :func:`advance_one` and
:meth:`omnid.physics.Robots.advance_through`.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from omnid.physics.jit import jit
from omnid.physics.kernel import NWK, control_all, finish_tick, substep
from omnid.physics.layout import P_PERIOD, P_SUBSTEPS


@jit(inline="always")
def advance_one(p, s, mode, opened, stuck, limited, vsat, enc, count, tick0, wk):
    """Advance one robot by ``count`` controller periods; returns its rejected inputs."""
    nsub = int(p[P_SUBSTEPS])
    h = p[P_PERIOD] / nsub
    rejected = 0
    for k in range(count):
        rejected += control_all(p, s, mode, enc, limited, vsat, tick0 + k)
        for _ in range(nsub):
            substep(p, s, mode, opened, wk, h, limited)
        finish_tick(p, s, stuck, enc)
    return rejected


@jit()
def advance(P, S, mode, opened, stuck, limited, vsat, enc, rejects, count, tick0, wk):
    """Advance every robot of the batch by ``count`` controller periods from tick ``tick0``."""
    for r in range(S.shape[0]):
        rejects[r] += advance_one(
            P[r], S[r], mode[r], opened[r], stuck[r], limited[r], vsat[r], enc[r], count, tick0, wk
        )


@jit(parallel=True)
def advance_parallel(P, S, mode, opened, stuck, limited, vsat, enc, rejects, count, tick0):
    """:func:`advance` with the robots spread over numba's threads (``prange``).

    Each robot's arithmetic is the serial code's, in the same order, so the results are
    bit-identical; only the per-robot scratch array is private to the iteration.
    """
    for r in prange(S.shape[0]):
        wk = np.empty((NWK, 3))
        rejects[r] += advance_one(
            P[r], S[r], mode[r], opened[r], stuck[r], limited[r], vsat[r], enc[r], count, tick0, wk
        )


@jit(inline="always")
def _record_one(P, S, mode, opened, stuck, limited, vsat, enc, count, tick0, wk, r, columns, out):
    """Robot ``r``: ``out.shape[0]`` samples, each ``count`` periods on; returns rejections."""
    rejected = 0
    for k in range(out.shape[0]):
        rejected += advance_one(
            P[r],
            S[r],
            mode[r],
            opened[r],
            stuck[r],
            limited[r],
            vsat[r],
            enc[r],
            count,
            tick0 + k * count,
            wk,
        )
        for c in range(columns.shape[0]):
            out[k, r, c] = S[r, columns[c]]
    return rejected


@jit()
def advance_recorded(
    P, S, mode, opened, stuck, limited, vsat, enc, rejects, count, tick0, wk, columns, out
):
    """:func:`advance` by ``out.shape[0] * count`` periods, ``out[k, r] = S[r, columns]``
    after every ``count``: a block of samples without a Python call per sample."""
    for r in range(S.shape[0]):
        rejects[r] += _record_one(
            P, S, mode, opened, stuck, limited, vsat, enc, count, tick0, wk, r, columns, out
        )


@jit(parallel=True)
def advance_recorded_parallel(
    P, S, mode, opened, stuck, limited, vsat, enc, rejects, count, tick0, columns, out
):
    """:func:`advance_recorded` with the robots spread over numba's threads."""
    for r in prange(S.shape[0]):
        wk = np.empty((NWK, 3))
        rejects[r] += _record_one(
            P, S, mode, opened, stuck, limited, vsat, enc, count, tick0, wk, r, columns, out
        )
