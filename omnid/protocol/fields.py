"""One mapped signal compiled for the hot path: raw bounds, scaling, wrap or saturation.

Pure module. A :class:`Field` converts between the raw integer (or float32/64) a
:class:`~omnid.protocol.layout.Layout` reads and the engineering value of a typed frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from omnid.protocol.layout import Raw

FLOAT32_MAX = 3.4028234663852886e38
_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class Field:
    """A mapped signal: ``value = raw * num / den + o``; raw valid in ``[raw_lo, raw_hi]``.

    A scale of 1/10, 1/1000, ... is kept as a division (``den``) so that decoded values are the
    nearest floats to the decimal ones (4.592 V, not 4.5920000000000005).
    """

    attr: str  #: typed-frame field it fills
    slot: int  #: index into a tuple field (CommandAll speeds), else -1
    is_int: bool  #: typed value is the raw int itself (k = 1, o = 0)
    wraps: bool  #: encode wraps into [raw_lo, raw_hi] instead of saturating
    is_float_signal: bool  #: IEEE float signal (raw is a float)
    num: float
    den: float
    o: float
    raw_lo: float
    raw_hi: float
    float_max: float = FLOAT32_MAX  #: largest finite raw of a float signal
    exact: bool = False  #: value is the raw itself (ints; float signals with identity scaling)
    bit_lo: float = -math.inf  #: smallest raw the signal's bits can hold
    bit_hi: float = math.inf  #: largest raw the signal's bits can hold

    def to_raw(self, value: object) -> Raw:
        """Raw value for ``value``: wrapped or saturated to the signal's range, never raising."""
        if value is None:
            value = 0
        try:
            x = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            x = 0.0
        if self.is_float_signal:
            return self._float_raw(x)
        if self.is_int and self.wraps and math.isfinite(x):
            lo, span = int(self.raw_lo), int(self.raw_hi) - int(self.raw_lo) + 1
            r = value if isinstance(value, int) and not isinstance(value, bool) else round(x)
            return (r - lo) % span + lo
        x = (x - self.o) * self.den / self.num
        if x != x:  # NaN: a real firmware would send 0
            x = 0.0
        if x <= self.raw_lo:
            return int(self.raw_lo)
        if x >= self.raw_hi:
            return int(self.raw_hi)
        return round(x)

    def _float_raw(self, x: float) -> float:
        if x != x:
            return x
        x = (x - self.o) * self.den / self.num
        lo, hi = max(self.raw_lo, -self.float_max), min(self.raw_hi, self.float_max)
        if math.isinf(x) and (self.raw_lo, self.raw_hi) == (-math.inf, math.inf):
            return x
        return min(max(x, lo), hi)


def raw_bounds(
    minimum: float | None,
    maximum: float | None,
    scale: float,
    offset: float,
    bit_lo: float,
    bit_hi: float,
    integer: bool,
) -> tuple[float, float]:
    """Raw range allowed by the DBC's physical [minimum, maximum], within the bit range."""
    lo, hi = bit_lo, bit_hi
    if minimum is not None and maximum is not None and minimum == maximum == 0:
        minimum = maximum = None  # DBC [0|0] means "no range given"
    ends = []
    for phys in (minimum, maximum):
        ends.append(None if phys is None else (phys - offset) / scale)
    r_min, r_max = (ends[0], ends[1]) if scale > 0 else (ends[1], ends[0])
    if r_min is not None:
        lo = max(lo, math.ceil(r_min - _EPS) if integer else r_min)
    if r_max is not None:
        hi = min(hi, math.floor(r_max + _EPS) if integer else r_max)
    return lo, hi


def split_scale(k: float) -> tuple[float, float]:
    """(num, den) with num / den == k, den an integer > 1 when k is 1/den."""
    if k != 0 and abs(k) < 1:
        inv = 1 / abs(k)
        den = round(inv)
        if abs(inv - den) < 1e-9 * inv:
            return (1.0 if k > 0 else -1.0), float(den)
    return k, 1.0
