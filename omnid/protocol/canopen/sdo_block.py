"""CiA 301 SDO block transfer: sub-commands, frame layouts and the CRC. Pure module.

Block download is client command 6 and server command 5; block upload is client command 5 and
server command 6. A sub-block is up to ``blksize`` (1..127) segments ``c << 7 | seqno`` with 7
data bytes each; the receiver acknowledges it with the last sequence number it took in order.
The CRC is CRC-16/CCITT (polynomial 0x1021, initial value 0) over the data without padding,
used when both sides announce it (bit 2 of the initiate frames; this server announces it
whenever the client does).
"""

from __future__ import annotations

import binascii
import enum
import struct

MAX_BLKSIZE = 127
CRC_SUPPORTED = 0x04  #: cc / sc bit of the initiate frames
SIZE_INDICATED = 0x02  #: s bit of the initiate frames
LAST_SEGMENT = 0x80  #: c bit of a segment
SEGMENT_BYTES = 7
_INIT = struct.Struct("<BHBI")
_ACK = struct.Struct("<BBB5x")
_END = struct.Struct("<BH5x")


class UploadSub(enum.IntEnum):
    """Client sub-command (cs, bits 1-0) of block upload (ccs 5)."""

    INITIATE = 0
    END = 1
    BLOCK_ACK = 2
    START = 3


class DownloadSub(enum.IntEnum):
    """Client sub-command (cs, bit 0) of block download (ccs 6)."""

    INITIATE = 0
    END = 1


def crc16(data: bytes, crc: int = 0) -> int:
    """CRC-16/CCITT of ``data`` (poly 0x1021, init 0, no reflection), continued from ``crc``.

    >>> hex(crc16(b"123456789"))
    '0x31c3'
    >>> crc16(b"6789", crc16(b"12345")) == crc16(b"123456789")
    True
    """
    return binascii.crc_hqx(data, crc)


def segment_count(size: int) -> int:
    """Segments of ``size`` bytes (one, all padding, for no data).

    >>> segment_count(19), segment_count(14), segment_count(0)
    (3, 2, 1)
    """
    return max(1, -(-size // SEGMENT_BYTES))


def unused_in_last(size: int) -> int:
    """Padding bytes in the last segment (the end frames' ``n``).

    >>> unused_in_last(19), unused_in_last(14), unused_in_last(0)
    (2, 0, 7)
    """
    return segment_count(size) * SEGMENT_BYTES - size


def download_initiate_response(index: int, subindex: int, blksize: int, crc: bool) -> bytes:
    """Initiate block download response: ``0xA0 | sc << 2``, index, sub, blksize.

    >>> download_initiate_response(0x2005, 0, 127, True).hex()
    'a40520007f000000'
    """
    return _INIT.pack(0xA0 | crc * CRC_SUPPORTED, index, subindex, blksize & 0xFF)


def block_ack(scs: int, ackseq: int, blksize: int) -> bytes:
    """Sub-block acknowledgement ``scs << 5 | 2``, ackseq, blksize (server 5, client 5).

    >>> block_ack(5, 3, 127).hex()
    'a2037f0000000000'
    """
    return _ACK.pack(scs << 5 | 2, ackseq & 0xFF, blksize & 0xFF)


def download_end_response() -> bytes:
    """End block download response ``0xA1``.

    >>> download_end_response().hex()
    'a100000000000000'
    """
    return bytes([0xA1]) + bytes(7)


def upload_initiate_response(index: int, subindex: int, size: int, crc: bool) -> bytes:
    """Initiate block upload response: ``0xC2 | sc << 2`` (size indicated), size LE.

    >>> upload_initiate_response(0x1008, 0, 19, True).hex()
    'c608100013000000'
    """
    return _INIT.pack(0xC0 | crc * CRC_SUPPORTED | SIZE_INDICATED, index, subindex, size)


def segment(seqno: int, chunk: bytes, last: bool) -> bytes:
    """One sub-block segment: ``c << 7 | seqno``, 7 data bytes (padded with 0).

    >>> segment(3, b"drive", True).hex()
    '8364726976650000'
    """
    return bytes([int(last) << 7 | seqno & 0x7F]) + chunk.ljust(SEGMENT_BYTES, b"\0")


def upload_end(unused: int, crc: int) -> bytes:
    """End block upload request (server): ``0xC1 | n << 2``, CRC LE.

    >>> upload_end(2, 0x31C3).hex()
    'c9c3310000000000'
    """
    return _END.pack(0xC1 | (unused & 0x07) << 2, crc & 0xFFFF)


def parse_ack(data: bytes) -> tuple[int, int]:
    """(ackseq, blksize) of a block acknowledgement."""
    return data[1], data[2]


def parse_end(data: bytes) -> tuple[int, int]:
    """(unused bytes n, CRC) of an end frame (either direction)."""
    head, crc = _END.unpack_from(data)
    return head >> 2 & 0x07, crc
