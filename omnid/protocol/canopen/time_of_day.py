"""The CiA 301 TIME message (TIME_OF_DAY): 6 bytes, milliseconds and days. Pure module.

Bytes 0..3: milliseconds after midnight in the low 28 bits (the top 4 bits reserved, 0);
bytes 4..5: days since 1984-01-01; both little-endian.
"""

from __future__ import annotations

import datetime as dt
import struct
from dataclasses import dataclass

TIME_OF_DAY = struct.Struct("<IH")
EPOCH = dt.datetime(1984, 1, 1, tzinfo=dt.UTC)
MS_MASK = 0x0FFF_FFFF
#: COB-ID TIME 0x1012 bits: 31 the node consumes TIME, 30 it produces TIME, 29 a 29-bit ID
TIME_CONSUMER = 0x8000_0000
TIME_PRODUCER = 0x4000_0000
MS_PER_DAY = 86_400_000


@dataclass(frozen=True, slots=True)
class TimeOfDay:
    """A TIME_OF_DAY value: ``ms`` after midnight and ``days`` since 1984-01-01."""

    ms: int
    days: int

    def pack(self) -> bytes:
        """The 6 bytes of a TIME message.

        >>> TimeOfDay(1, 2).pack().hex(" ")
        '01 00 00 00 02 00'
        """
        return TIME_OF_DAY.pack(self.ms & MS_MASK, self.days & 0xFFFF)

    @classmethod
    def unpack(cls, data: bytes) -> TimeOfDay | None:
        """Decode a TIME message's data; None unless it is 6 bytes (reserved bits ignored).

        >>> TimeOfDay.unpack(bytes.fromhex("00 5C 26 F5 5B 3A"))
        TimeOfDay(ms=86400000, days=14939)
        """
        if len(data) != TIME_OF_DAY.size:
            return None
        ms, days = TIME_OF_DAY.unpack(bytes(data))
        return cls(ms & MS_MASK, days)

    @classmethod
    def from_datetime(cls, when: dt.datetime) -> TimeOfDay:
        """The value of an aware ``datetime`` (UTC).

        >>> TimeOfDay.from_datetime(dt.datetime(1984, 1, 2, 0, 0, 1, tzinfo=dt.timezone.utc))
        TimeOfDay(ms=1000, days=1)
        """
        delta = when - EPOCH
        ms = (delta.seconds * 1000) + delta.microseconds // 1000
        return cls(ms, delta.days)

    def to_datetime(self) -> dt.datetime:
        """The UTC ``datetime`` this value names."""
        return EPOCH + dt.timedelta(days=self.days, milliseconds=self.ms)
