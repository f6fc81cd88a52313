"""CSV text of float tables, ``%.9g`` byte for byte, formatted in numba (traces, sweep rows).

Python's ``'%.9g' % value`` costs about 270 ns a value, the whole of a 20 s trace's write. Here
the nine digits come from one correctly rounded scaling by an exact power of ten,
``value / 10**q`` with ``|q| <= 22``; its error is below 1e-7 of a unit in the ninth digit, so
rounding it is exact unless the value sits within 1e-6 of a half unit. Those rare values, and
non-finite ones or magnitudes outside the exact powers, are formatted by Python instead
(tested against ``%`` over millions of values, halfway cases included).
"""

from __future__ import annotations

import math

import numpy as np

from omnid.physics.jit import jit

#: characters per formatted value slot (``%.9g`` needs at most 16: ``-1.23456789e-308``)
SLOT = 24
_POW10 = np.array([10.0**k for k in range(23)])
_TIE_MARGIN = 1e-6
_LOG10_2 = math.log10(2.0)


@jit(inline="always")
def _digits(a, pow10):
    """(9-digit integer, decimal exponent, ok) of ``a > 0``; ok False when unsure."""
    e = int(math.floor((math.frexp(a)[1] - 1) * _LOG10_2))  # within one of floor(log10(a))
    for _ in range(3):
        q = e - 8
        if q > 22 or q < -22:
            return 0, e, False
        y = a / pow10[q] if q >= 0 else a * pow10[-q]
        if y >= 1e9:
            e += 1
        elif y < 1e8:
            e -= 1
        else:
            d = math.floor(y)
            frac = y - d
            if abs(frac - 0.5) < _TIE_MARGIN:
                return 0, e, False
            digits = int(d) + (1 if frac > 0.5 else 0)
            if digits == 1_000_000_000:
                return 100_000_000, e + 1, True
            return digits, e, True
    return 0, e, False


@jit(inline="always")
def _put_digits(out, k, pos, digs, first, last):
    for j in range(first, last):
        out[k, pos] = 48 + digs[j]
        pos += 1
    return pos


@jit()
def format_slots(values, out, lengths, fallback, pow10):
    """Each of ``values`` as ``%.9g`` ASCII in its row of ``out``; ``fallback[k]`` marks the
    values left to Python (``lengths[k]`` 0). Serial: a threaded kernel's cache load (about
    0.3 s) costs more than it saves on a trace's block."""
    digs = np.empty(9, dtype=np.int64)
    for k in range(values.shape[0]):
        _format_one(values[k], out, lengths, fallback, pow10, digs, k)


@jit(inline="always")
def _format_one(x, out, lengths, fallback, pow10, digs, k):
    """``x`` as ``%.9g`` into ``out[k]``, its length into ``lengths[k]`` (0: ``fallback[k]``)."""
    lengths[k] = 0
    fallback[k] = False
    if x != x or x == np.inf or x == -np.inf:
        fallback[k] = True
        return
    pos = 0
    if x < 0 or (x == 0 and math.copysign(1.0, x) < 0):
        out[k, 0] = 45  # '-'
        pos = 1
    a = abs(x)
    if a == 0:
        out[k, pos] = 48
        lengths[k] = pos + 1
        return
    number, e, ok = _digits(a, pow10)
    if not ok:
        fallback[k] = True
        return
    for j in range(8, -1, -1):
        digs[j] = number % 10
        number //= 10
    nd = 9
    while nd > 1 and digs[nd - 1] == 0:
        nd -= 1
    if -4 <= e < 9:
        if e >= 0:
            pos = _put_digits(out, k, pos, digs, 0, e + 1)
            if nd > e + 1:
                out[k, pos] = 46  # '.'
                pos = _put_digits(out, k, pos + 1, digs, e + 1, nd)
        else:
            out[k, pos] = 48
            out[k, pos + 1] = 46
            pos += 2
            for _ in range(-e - 1):
                out[k, pos] = 48
                pos += 1
            pos = _put_digits(out, k, pos, digs, 0, nd)
    else:
        out[k, pos] = 48 + digs[0]
        pos += 1
        if nd > 1:
            out[k, pos] = 46
            pos = _put_digits(out, k, pos + 1, digs, 1, nd)
        out[k, pos] = 101  # 'e'
        out[k, pos + 1] = 45 if e < 0 else 43
        ae = abs(e)
        out[k, pos + 2] = 48 + ae // 10
        out[k, pos + 3] = 48 + ae % 10
        pos += 4
    lengths[k] = pos


@jit()
def join_slots(out, lengths, width):
    """The slots as CSV lines of ``width`` values: ``,`` between values, ``\\n`` after each line."""
    total = 0
    for k in range(lengths.shape[0]):
        total += lengths[k] + 1
    text = np.empty(total, dtype=np.uint8)
    pos = 0
    for k in range(lengths.shape[0]):
        for c in range(lengths[k]):
            text[pos] = out[k, c]
            pos += 1
        text[pos] = 10 if (k + 1) % width == 0 else 44
        pos += 1
    return text


def format_table(table: np.ndarray) -> str:
    """Rows of ``table`` (n, width) as CSV lines, each value ``%.9g`` (as ``numpy.savetxt``).

    >>> format_table(np.array([[0.0, -0.0, 1e-5, 0.1 + 0.2], [123456789012.0, np.nan, 2.5, 1e300]]))
    '0,-0,1e-05,0.3\\n1.23456789e+11,nan,2.5,1e+300\\n'
    """
    block = np.ascontiguousarray(table, dtype=np.float64)
    if block.ndim != 2 or block.size == 0:
        return ""
    out, lengths = format_values(block.ravel())
    return join_slots(out, lengths, block.shape[1]).tobytes().decode("ascii")


def format_values(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each of ``values`` (1-D float64) as ``%.9g`` ASCII: (slots (n, SLOT) uint8, lengths)."""
    out = np.empty((values.size, SLOT), dtype=np.uint8)
    lengths = np.empty(values.size, dtype=np.int64)
    fallback = np.empty(values.size, dtype=np.bool_)
    format_slots(values, out, lengths, fallback, _POW10)
    for k in np.flatnonzero(fallback).tolist():
        text = format(float(values[k]), ".9g").encode("ascii")
        out[k, : len(text)] = np.frombuffer(text, dtype=np.uint8)
        lengths[k] = len(text)
    return out, lengths
