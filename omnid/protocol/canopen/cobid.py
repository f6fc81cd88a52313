"""CiA 301 pre-defined connection set: COB-IDs, NMT commands and states. Pure module."""

from __future__ import annotations

import enum

NMT_COB_ID = 0x000
SYNC_COB_ID = 0x080
EMCY_BASE = 0x080
TPDO_BASES = (0x180, 0x280, 0x380, 0x480)
RPDO_BASES = (0x200, 0x300, 0x400, 0x500)
SDO_TX_BASE = 0x580  #: server -> client
SDO_RX_BASE = 0x600  #: client -> server
HEARTBEAT_BASE = 0x700

#: COB-ID bit 31 of a PDO, SYNC or EMCY object: the object is not valid (disabled).
COB_ID_INVALID = 0x8000_0000
#: COB-ID bit 30 of a TPDO: no RTR allowed on this PDO.
COB_ID_NO_RTR = 0x4000_0000
#: COB-ID bit 29: 29-bit (extended) identifier.
COB_ID_EXTENDED = 0x2000_0000


class NmtCommand(enum.IntEnum):
    """Command specifier, byte 0 of an NMT frame (byte 1 is the node ID, 0 = all)."""

    START = 0x01
    STOP = 0x02
    PRE_OPERATIONAL = 0x80
    RESET_NODE = 0x81
    RESET_COMMUNICATION = 0x82


class NmtState(enum.IntEnum):
    """NMT state as a heartbeat frame carries it (boot-up = 0x00)."""

    BOOTUP = 0x00
    STOPPED = 0x04
    OPERATIONAL = 0x05
    PRE_OPERATIONAL = 0x7F


def parse_nmt(data: bytes) -> tuple[int, int] | None:
    """``(command, node)`` of an NMT frame's data, or None when it is not 2 bytes.

    >>> parse_nmt(bytes([0x01, 0x02]))
    (1, 2)
    """
    if len(data) != 2:
        return None
    return data[0], data[1]


#: node guarding answer byte: bit 7 the toggle bit, bits 0..6 the NMT state
GUARD_TOGGLE = 0x80


def guard_answer(state: int, toggle: int) -> bytes:
    """The node's answer to a guard RTR on 0x700 + node ID (CiA 301 node guarding).

    The toggle bit starts at 0 after a reset communication and alternates with each answer.

    >>> guard_answer(NmtState.OPERATIONAL, 1).hex()
    '85'
    >>> guard_answer(NmtState.PRE_OPERATIONAL, 0).hex()
    '7f'
    """
    return bytes([(GUARD_TOGGLE if toggle else 0) | (state & 0x7F)])
