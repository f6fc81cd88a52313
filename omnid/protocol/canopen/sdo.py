"""CiA 301 SDO: command specifiers, abort codes and the server's response frames. Pure module.

An SDO frame is 8 bytes: the command byte, index (uint16 LE), subindex, then 4 data bytes
(initiate) or 7 data bytes (segment).
"""

from __future__ import annotations

import enum
import struct

from omnid.errors import OmnidError

SDO_FRAME = struct.Struct("<BHB4s")
SDO_ABORT = struct.Struct("<BHBI")
SEGMENT_BYTES = 7


class ClientCommand(enum.IntEnum):
    """Client command specifier (ccs), bits 7-5 of byte 0 of a client -> server frame."""

    DOWNLOAD_SEGMENT = 0
    INITIATE_DOWNLOAD = 1
    INITIATE_UPLOAD = 2
    UPLOAD_SEGMENT = 3
    ABORT = 4
    BLOCK_UPLOAD = 5
    BLOCK_DOWNLOAD = 6


class SdoAbortCode(enum.IntEnum):
    """Abort codes (CiA 301 table 22) this server sends."""

    TOGGLE_BIT = 0x0503_0000
    TIMEOUT = 0x0504_0000
    COMMAND_SPECIFIER = 0x0504_0001
    BLOCK_SIZE = 0x0504_0002  #: block mode: blksize 0 or above 127
    SEQUENCE = 0x0504_0003  #: block mode: sequence number 0 or beyond the block size
    CRC = 0x0504_0004  #: block mode: CRC of the data differs
    UNSUPPORTED_ACCESS = 0x0601_0000
    WRITE_ONLY = 0x0601_0001
    READ_ONLY = 0x0601_0002
    NO_OBJECT = 0x0602_0000
    NOT_MAPPABLE = 0x0604_0041
    PDO_TOO_LONG = 0x0604_0042
    LENGTH_MISMATCH = 0x0607_0010
    LENGTH_TOO_HIGH = 0x0607_0012
    LENGTH_TOO_LOW = 0x0607_0013
    NO_SUBINDEX = 0x0609_0011
    VALUE_RANGE = 0x0609_0030
    VALUE_TOO_HIGH = 0x0609_0031
    VALUE_TOO_LOW = 0x0609_0032
    GENERAL = 0x0800_0000
    CANNOT_STORE = 0x0800_0020
    DEVICE_STATE = 0x0800_0022


class SdoAbort(OmnidError):
    """An SDO request the server refuses with ``code``; the server answers it, it never escapes."""

    def __init__(self, code: SdoAbortCode) -> None:
        super().__init__(f"SDO abort 0x{int(code):08X} ({code.name.lower()})")
        self.code = code


def abort(index: int, subindex: int, code: int) -> bytes:
    """Abort frame data: ``0x80``, index, subindex, code (uint32 LE).

    >>> abort(0x6040, 0, 0x06010002).hex()
    '8040600002000106'
    """
    return SDO_ABORT.pack(0x80, index & 0xFFFF, subindex & 0xFF, code & 0xFFFF_FFFF)


def download_response(index: int, subindex: int) -> bytes:
    """Initiate download response (``0x60``).

    >>> download_response(0x1017, 0).hex()
    '6017100000000000'
    """
    return SDO_FRAME.pack(0x60, index, subindex, bytes(4))


def expedited_upload(index: int, subindex: int, data: bytes) -> bytes:
    """Expedited upload response with the size indicated (``0x43 | (4 - n) << 2``).

    >>> expedited_upload(0x1000, 0, bytes.fromhex("92010200")).hex()
    '4300100092010200'
    >>> expedited_upload(0x1001, 0, b"\\x00").hex()
    '4f01100000000000'
    """
    n = len(data)
    return SDO_FRAME.pack(0x43 | (4 - n) << 2, index, subindex, data.ljust(4, b"\0"))


def segmented_upload_initiate(index: int, subindex: int, size: int) -> bytes:
    """Initiate upload response of a segmented transfer, size indicated (``0x41``).

    >>> segmented_upload_initiate(0x1008, 0, 19).hex()
    '4108100013000000'
    """
    return SDO_FRAME.pack(0x41, index, subindex, struct.pack("<I", size))


def upload_segment(toggle: int, chunk: bytes, last: bool) -> bytes:
    """Upload segment response: ``toggle << 4 | (7 - n) << 1 | last``, then the data.

    >>> upload_segment(1, b"drive", True).hex()
    '1564726976650000'
    """
    unused = SEGMENT_BYTES - len(chunk)
    head = (toggle & 1) << 4 | unused << 1 | int(last)
    return bytes([head]) + chunk.ljust(SEGMENT_BYTES, b"\0")


def download_segment_response(toggle: int) -> bytes:
    """Download segment response: ``0x20 | toggle << 4``.

    >>> download_segment_response(1).hex()
    '3000000000000000'
    """
    return bytes([0x20 | (toggle & 1) << 4]) + bytes(7)
