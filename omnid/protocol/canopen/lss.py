"""CiA 305 layer setting services (LSS): command specifiers, frames, bit timings. Pure module.

Every LSS frame is 8 bytes: the command specifier in byte 0, then its data, the rest 0. The
master sends on 0x7E5, the slaves answer on 0x7E4.
"""

from __future__ import annotations

import enum
import struct

LSS_MASTER_COB_ID = 0x7E5  #: master -> slaves
LSS_SLAVE_COB_ID = 0x7E4  #: slave -> master
#: node-ID of a slave without one (CiA 305: configure node-ID with 0xFF un-configures)
UNCONFIGURED_NODE_ID = 0xFF
_U32 = struct.Struct("<BI")


class LssCommand(enum.IntEnum):
    """Command specifiers (byte 0) of CiA 305."""

    SWITCH_STATE_GLOBAL = 0x04
    CONFIGURE_NODE_ID = 0x11
    CONFIGURE_BIT_TIMING = 0x13
    ACTIVATE_BIT_TIMING = 0x15
    STORE_CONFIGURATION = 0x17
    SWITCH_SELECTIVE_VENDOR = 0x40
    SWITCH_SELECTIVE_PRODUCT = 0x41
    SWITCH_SELECTIVE_REVISION = 0x42
    SWITCH_SELECTIVE_SERIAL = 0x43
    SWITCH_SELECTIVE_RESPONSE = 0x44
    IDENTIFY_VENDOR = 0x46
    IDENTIFY_PRODUCT = 0x47
    IDENTIFY_REVISION_LOW = 0x48
    IDENTIFY_REVISION_HIGH = 0x49
    IDENTIFY_SERIAL_LOW = 0x4A
    IDENTIFY_SERIAL_HIGH = 0x4B
    IDENTIFY_NON_CONFIGURED = 0x4C
    IDENTIFY_SLAVE = 0x4F  #: slave's answer to identify remote slave and fast scan
    IDENTIFY_NON_CONFIGURED_SLAVE = 0x50
    FAST_SCAN = 0x51
    INQUIRE_VENDOR = 0x5A
    INQUIRE_PRODUCT = 0x5B
    INQUIRE_REVISION = 0x5C
    INQUIRE_SERIAL = 0x5D
    INQUIRE_NODE_ID = 0x5E


class LssState(enum.IntEnum):
    """LSS slave state; byte 1 of switch state global."""

    WAITING = 0
    CONFIGURATION = 1


class ConfigError(enum.IntEnum):
    """Error codes (byte 1) of the configure answers; 0xFF: byte 2 is implementation specific."""

    SUCCESS = 0
    OUT_OF_RANGE = 1  #: node-ID out of range / bit timing not supported / storing not supported
    STORAGE_ACCESS = 2  #: store configuration: storage media access error
    IMPLEMENTATION = 0xFF


#: CiA 305 standard bit timing table (table selector 0): index -> kbit/s (5 is reserved)
BIT_TIMINGS: dict[int, int] = {0: 1000, 1: 800, 2: 500, 3: 250, 4: 125, 6: 50, 7: 20, 8: 10}
#: fast scan bit checker 0x80: every slave in waiting answers and restarts its scan
FAST_SCAN_CONFIRM = 0x80


def frame(cs: int, payload: bytes = b"") -> bytes:
    """An LSS frame: command specifier, payload, zero padding to 8 bytes.

    >>> frame(LssCommand.INQUIRE_NODE_ID).hex(" ")
    '5e 00 00 00 00 00 00 00'
    """
    return (bytes([cs]) + payload).ljust(8, b"\0")[:8]


def configure_answer(cs: int, error: int, specific: int = 0) -> bytes:
    """Answer to configure node-ID / bit timing / store: cs, error code, specific error.

    >>> configure_answer(LssCommand.CONFIGURE_NODE_ID, ConfigError.OUT_OF_RANGE).hex(" ")
    '11 01 00 00 00 00 00 00'
    """
    return frame(cs, bytes([error & 0xFF, specific & 0xFF]))


def u32_frame(cs: int, value: int) -> bytes:
    """A frame carrying one UNSIGNED32 (LSS address parts, inquire identity answers).

    >>> u32_frame(LssCommand.INQUIRE_PRODUCT, 0x402).hex(" ")
    '5b 02 04 00 00 00 00 00'
    """
    return frame(cs, _U32.pack(0, value & 0xFFFF_FFFF)[1:])


def u32_of(data: bytes) -> int:
    """The UNSIGNED32 in bytes 1..4 of an LSS frame.

    >>> u32_of(bytes.fromhex("40 78 56 34 12 00 00 00"))
    305419896
    """
    return int(_U32.unpack_from(bytes(data).ljust(8, b"\0"))[1])


def fast_scan_match(identity: tuple[int, int, int, int], data: bytes, position: int) -> bool:
    """Whether a fast scan frame matches the slave at scan ``position`` (0 vendor .. 3 serial).

    Bytes 1..4: the ID number, 5: bit checker (bits below it are not compared), 6: LSS sub.

    >>> fast_scan_match((0, 0x402, 0x10000, 2), frame(0x51, bytes([0, 0, 0, 0, 2, 3])), 3)
    True
    """
    bit_check, sub = data[5], data[6]
    if sub != position or bit_check > 31:
        return False
    mask = (0xFFFF_FFFF << bit_check) & 0xFFFF_FFFF
    return (u32_of(data) ^ identity[sub]) & mask == 0
