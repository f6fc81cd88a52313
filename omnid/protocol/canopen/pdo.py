"""CiA 301 PDO mapping entries and transmission types. Pure module."""

from __future__ import annotations

from dataclasses import dataclass

#: most mapped objects per PDO (subindices 1..8 of a mapping object)
MAX_MAPPED = 8
#: bits a classic CAN PDO carries
MAX_PDO_BITS = 64
#: transmission types: 0 acyclic synchronous, 1..240 every n-th SYNC, 252/253 RTR-only (TPDOs:
#: sampled at SYNC / at the RTR, sent only on an RTR), 254/255 event-driven
SYNC_ACYCLIC = 0
SYNC_MAX = 240
SYNC_RTR = 252
EVENT_RTR = 253
RTR_ONLY = (SYNC_RTR, EVENT_RTR)
EVENT_MANUFACTURER = 254
EVENT_PROFILE = 255


@dataclass(frozen=True, slots=True)
class MapEntry:
    """One mapping entry: object ``index``:``subindex``, ``bits`` long."""

    index: int
    subindex: int
    bits: int

    @classmethod
    def unpack(cls, value: int) -> MapEntry:
        """Decode ``index << 16 | subindex << 8 | bits``.

        >>> MapEntry.unpack(0x60410010)
        MapEntry(index=24641, subindex=0, bits=16)
        """
        return cls(value >> 16 & 0xFFFF, value >> 8 & 0xFF, value & 0xFF)

    def pack(self) -> int:
        """The mapping object value of this entry.

        >>> hex(MapEntry(0x606C, 0, 32).pack())
        '0x606c0020'
        """
        return self.index << 16 | self.subindex << 8 | self.bits


def valid_transmission_type(value: int, transmit: bool = False) -> bool:
    """0..240 synchronous, 254 and 255 event-driven; a TPDO also 252/253 (RTR-only).

    >>> valid_transmission_type(253), valid_transmission_type(253, transmit=True)
    (False, True)
    """
    if transmit and value in RTR_ONLY:
        return True
    return 0 <= value <= SYNC_MAX or value in (EVENT_MANUFACTURER, EVENT_PROFILE)


def is_synchronous(value: int) -> bool:
    """Whether a transmission type is synchronous (sampled / applied on SYNC)."""
    return 0 <= value <= SYNC_MAX
