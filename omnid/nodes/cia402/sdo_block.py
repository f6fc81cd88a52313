"""The SDO server's block transfers (CiA 301): one upload or download in progress.

:class:`BlockUpload` sends sub-blocks of the client's ``blksize`` and resends from the first
segment the client did not acknowledge; :class:`BlockDownload` takes segments in sequence,
drops the rest, and acknowledges at the end of each sub-block with the last one it took, so
the client resends from there. Both raise :class:`SdoAbort` on a protocol error.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from omnid.protocol.canopen import sdo_block as blk
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode


class Phase(enum.Enum):
    """What the server waits for."""

    START = "start"  #: upload: the client's start after the initiate
    ACK = "ack"  #: upload: the acknowledgement of the sub-block sent
    SEGMENTS = "segments"  #: download: the segments of a sub-block
    END = "end"  #: upload: the client's end response; download: the end request


def check_blksize(blksize: int) -> int:
    """``blksize`` if it is 1..127, else the invalid block size abort."""
    if not 0 < blksize <= blk.MAX_BLKSIZE:
        raise SdoAbort(SdoAbortCode.BLOCK_SIZE)
    return blksize


@dataclass(slots=True)
class BlockUpload:
    """Server -> client: ``data`` in sub-blocks of ``blksize`` segments."""

    index: int
    subindex: int
    last_s: float
    data: bytes
    crc: bool  #: both sides support the CRC
    blksize: int
    acked: int = 0  #: segments the client has acknowledged
    sent: int = 0  #: segments in the sub-block in flight
    phase: Phase = Phase.START

    def on_request(self, cs: int, data: bytes) -> list[bytes]:
        """A client frame of this transfer (sub-command ``cs``); the frames to send."""
        if cs == blk.UploadSub.START and self.phase is Phase.START:
            return self._sub_block()
        if cs == blk.UploadSub.BLOCK_ACK and self.phase is Phase.ACK:
            ackseq, blksize = blk.parse_ack(data)
            self.blksize = check_blksize(blksize)
            if ackseq > self.sent:
                raise SdoAbort(SdoAbortCode.SEQUENCE)
            self.acked += ackseq
            if self.acked < blk.segment_count(len(self.data)):
                return self._sub_block()
            self.phase = Phase.END
            crc = blk.crc16(self.data) if self.crc else 0
            return [blk.upload_end(blk.unused_in_last(len(self.data)), crc)]
        if cs == blk.UploadSub.END and self.phase is Phase.END:
            return []  # the client's end response: done
        raise SdoAbort(SdoAbortCode.COMMAND_SPECIFIER)

    def _sub_block(self) -> list[bytes]:
        total = blk.segment_count(len(self.data))
        first, n = self.acked, min(self.blksize, total - self.acked)
        out = []
        for k in range(first, first + n):
            chunk = self.data[k * blk.SEGMENT_BYTES : (k + 1) * blk.SEGMENT_BYTES]
            out.append(blk.segment(k - first + 1, chunk, k == total - 1))
        self.sent, self.phase = n, Phase.ACK
        return out


@dataclass(slots=True)
class BlockDownload:
    """Client -> server: segments gathered into ``data`` until the end request."""

    index: int
    subindex: int
    last_s: float
    size: int | None  #: the size the client indicated
    crc: bool
    blksize: int
    limit: int  #: most bytes the object takes
    data: bytearray = field(default_factory=bytearray)
    next_seqno: int = 1
    complete: bool = False  #: the segment with the c bit was taken
    phase: Phase = Phase.SEGMENTS

    def on_segment(self, data: bytes) -> list[bytes]:
        """One segment; the acknowledgement when it ends a sub-block."""
        seqno, last = data[0] & 0x7F, bool(data[0] & blk.LAST_SEGMENT)
        if not 0 < seqno <= self.blksize:
            raise SdoAbort(SdoAbortCode.SEQUENCE)
        if seqno == self.next_seqno:  # in sequence; anything else is dropped and resent
            self.data += data[1:8]
            self.next_seqno += 1
            self.complete = last
            if len(self.data) > self.limit + blk.SEGMENT_BYTES:
                raise SdoAbort(SdoAbortCode.LENGTH_TOO_HIGH)
        if seqno < self.blksize and not last:
            return []
        ack = blk.block_ack(5, self.next_seqno - 1, self.blksize)
        self.next_seqno = 1
        if self.complete:
            self.phase = Phase.END
        return [ack]

    def on_end(self, data: bytes) -> bytes:
        """The end request: the data to write (padding cut, size and CRC checked)."""
        unused, crc = blk.parse_end(data)
        payload = bytes(self.data[: len(self.data) - unused])
        if self.size is not None and self.size != len(payload):
            raise SdoAbort(SdoAbortCode.LENGTH_MISMATCH)
        if len(payload) > self.limit:
            raise SdoAbort(SdoAbortCode.LENGTH_TOO_HIGH)
        if self.crc and blk.crc16(payload) != crc:
            raise SdoAbort(SdoAbortCode.CRC)
        return payload
