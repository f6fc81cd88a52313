"""Unit conversions and register arithmetic shared by both firmware kinds. Pure module."""

from __future__ import annotations

import math

#: rpm -> rad/s (the bus carries motor speeds in rpm, the physics in rad/s)
RPM_TO_RADPS = 2.0 * math.pi / 60.0
#: rad/s -> rpm
RADPS_TO_RPM = 60.0 / (2.0 * math.pi)


def wrap_int32(value: int) -> int:
    """Two's-complement wrap of ``value`` to int32, as a 32-bit counter register does.

    >>> wrap_int32(0x8000_0000), wrap_int32(-1)
    (-2147483648, -1)
    """
    return ((value + 0x8000_0000) & 0xFFFF_FFFF) - 0x8000_0000
