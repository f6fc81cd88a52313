"""CiA 301 emergency frames, error register bits and the error codes omnid sends. Pure module."""

from __future__ import annotations

import enum
import struct

EMCY_FRAME = struct.Struct("<HB5s")


class EmcyCode(enum.IntEnum):
    """Emergency error codes (CiA 301 table 21, CiA 402)."""

    NO_ERROR = 0x0000
    CURRENT_LIMIT = 0x2310  #: continuous over-current
    OVER_TEMPERATURE = 0x4310  #: drive (winding) over-temperature
    INTERNAL_SOFTWARE = 0x6100  #: the injected "controller" fault
    ENCODER = 0x7305  #: incremental sensor 1 fault
    CAN_OVERRUN = 0x8110
    HEARTBEAT = 0x8130  #: life guard / heartbeat consumer timeout
    RPDO_TIMEOUT = 0x8250
    FOLLOWING_ERROR = 0x8611  #: CiA 402: position following error (0x6065 / 0x6066)


class ErrorRegister(enum.IntFlag):
    """Object 0x1001 bits."""

    GENERIC = 0x01
    CURRENT = 0x02
    VOLTAGE = 0x04
    TEMPERATURE = 0x08
    COMMUNICATION = 0x10
    DEVICE_PROFILE = 0x20
    MANUFACTURER = 0x80


#: the error register bit each code sets (besides GENERIC, which any error sets)
REGISTER_BIT: dict[EmcyCode, ErrorRegister] = {
    EmcyCode.CURRENT_LIMIT: ErrorRegister.CURRENT,
    EmcyCode.OVER_TEMPERATURE: ErrorRegister.TEMPERATURE,
    EmcyCode.INTERNAL_SOFTWARE: ErrorRegister.MANUFACTURER,
    EmcyCode.ENCODER: ErrorRegister.DEVICE_PROFILE,
    EmcyCode.CAN_OVERRUN: ErrorRegister.COMMUNICATION,
    EmcyCode.HEARTBEAT: ErrorRegister.COMMUNICATION,
    EmcyCode.RPDO_TIMEOUT: ErrorRegister.COMMUNICATION,
    EmcyCode.FOLLOWING_ERROR: ErrorRegister.DEVICE_PROFILE,
}


def emcy(code: int, register: int, manufacturer: bytes = b"") -> bytes:
    """EMCY frame data: error code (uint16 LE), error register, 5 manufacturer bytes.

    >>> emcy(0x4310, 0x09).hex()
    '1043090000000000'
    """
    return EMCY_FRAME.pack(code & 0xFFFF, register & 0xFF, manufacturer[:5].ljust(5, b"\0"))
