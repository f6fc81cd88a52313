"""SDO server of one node (CiA 301): expedited, segmented and block upload/download, aborts.

``handle(data, t_s)`` takes the 8 data bytes of a client -> server frame and returns the data
of the answers: none after a client abort or inside a download sub-block, one usually, a whole
sub-block of segments in a block upload.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from omnid.nodes.cia402.sdo_block import BlockDownload, BlockUpload, Phase, check_blksize
from omnid.nodes.cia402.store import ObjectStore
from omnid.protocol.canopen import sdo, sdo_block
from omnid.protocol.canopen.datatypes import is_variable_length, size_bytes
from omnid.protocol.canopen.sdo import ClientCommand, SdoAbort, SdoAbortCode

_SIZE = struct.Struct("<I")
#: most bytes a download to a string or domain object may carry (more: 0x06070012)
MAX_DOWNLOAD_BYTES = 4096


@dataclass(slots=True)
class _Transfer:
    """A segmented transfer in progress."""

    upload: bool
    index: int
    subindex: int
    toggle: int
    last_s: float
    data: bytearray  #: upload: what is left to send; download: what has arrived
    size: int | None = None  #: download: the size the client indicated


class SdoServer:
    """One node's SDO server over an :class:`ObjectStore`."""

    def __init__(self, store: ObjectStore, timeout_s: float, block_size: int = 127) -> None:
        self.store = store
        self.timeout_s = timeout_s
        self.block_size = check_blksize(block_size)  #: blksize this server asks for downloads
        self._transfer: _Transfer | BlockUpload | BlockDownload | None = None
        self.aborts = 0

    def handle(self, data: bytes, t_s: float) -> list[bytes]:
        """Answer one request frame; a malformed one gets an abort, never silence."""
        if len(data) != 8:
            # DLC other than 8: the command byte may be missing; abort on what can be read
            index, sub = _address(data)
            self._transfer = None
            return [self._abort(index, sub, SdoAbortCode.COMMAND_SPECIFIER)]
        t = self._transfer
        if isinstance(t, BlockDownload) and t.phase is Phase.SEGMENTS and data[0] != 0x80:
            # inside a sub-block every frame but an abort is a segment (byte 0 = c, seqno)
            return self._guarded(t.index, t.subindex, partial(t.on_segment, data), t_s)
        ccs = data[0] >> 5
        index, sub = _address(data)
        if not _addressed(ccs, data[0]):
            # a segment or a block sub-command carries no address: the transfer's, or 0
            index, sub = (t.index, t.subindex) if t is not None else (0, 0)
        step = partial(self._dispatch, ccs, data, index, sub, t_s)
        return self._guarded(index, sub, step, t_s)

    def _guarded(
        self, index: int, sub: int, step: Callable[[], list[bytes]], t_s: float
    ) -> list[bytes]:
        """Run one protocol step; an :class:`SdoAbort` ends the transfer with its abort frame."""
        try:
            out = step()
        except SdoAbort as exc:
            self._transfer = None
            return [self._abort(index, sub, exc.code)]
        if self._transfer is not None:
            self._transfer.last_s = t_s
        return out

    def _dispatch(self, ccs: int, data: bytes, index: int, sub: int, t_s: float) -> list[bytes]:
        if ccs == ClientCommand.INITIATE_UPLOAD:
            return [self._initiate_upload(index, sub, t_s)]
        if ccs == ClientCommand.INITIATE_DOWNLOAD:
            return [self._initiate_download(data, index, sub, t_s)]
        if ccs == ClientCommand.UPLOAD_SEGMENT:
            return [self._upload_segment(data, t_s)]
        if ccs == ClientCommand.DOWNLOAD_SEGMENT:
            return [self._download_segment(data, t_s)]
        if ccs == ClientCommand.BLOCK_UPLOAD:
            return self._block_upload(data, index, sub, t_s)
        if ccs == ClientCommand.BLOCK_DOWNLOAD:
            return self._block_download(data, index, sub, t_s)
        if ccs == ClientCommand.ABORT:
            self._transfer = None
            return []
        raise SdoAbort(SdoAbortCode.COMMAND_SPECIFIER)  # ccs 7

    def check_timeout(self, t_s: float) -> bytes | None:
        """The timeout abort of a segmented or block transfer the client abandoned, once."""
        t = self._transfer
        if t is None or t_s - t.last_s < self.timeout_s:
            return None
        self._transfer = None
        return self._abort(t.index, t.subindex, SdoAbortCode.TIMEOUT)

    def reset(self) -> None:
        """Forget a transfer in progress (NMT reset)."""
        self._transfer = None

    # ------------------------------------------------------------------------------------
    def _abort(self, index: int, sub: int, code: int) -> bytes:
        self.aborts += 1
        return sdo.abort(index, sub, code)

    def _initiate_upload(self, index: int, sub: int, t_s: float) -> bytes:
        value = self.store.upload(index, sub)
        if len(value) <= 4 and len(value) > 0:
            self._transfer = None
            return sdo.expedited_upload(index, sub, value)
        self._transfer = _Transfer(True, index, sub, 0, t_s, bytearray(value))
        return sdo.segmented_upload_initiate(index, sub, len(value))

    def _upload_segment(self, data: bytes, t_s: float) -> bytes:
        t = self._transfer
        if not isinstance(t, _Transfer) or not t.upload:
            raise SdoAbort(SdoAbortCode.COMMAND_SPECIFIER)
        toggle = data[0] >> 4 & 1
        if toggle != t.toggle:
            raise SdoAbort(SdoAbortCode.TOGGLE_BIT)
        chunk = bytes(t.data[: sdo.SEGMENT_BYTES])
        del t.data[: sdo.SEGMENT_BYTES]
        last = not t.data
        answer = sdo.upload_segment(toggle, chunk, last)
        t.toggle ^= 1
        t.last_s = t_s
        if last:
            self._transfer = None
        return answer

    def _initiate_download(self, data: bytes, index: int, sub: int, t_s: float) -> bytes:
        head = data[0]
        expedited, size_indicated = head & 0x02, head & 0x01
        if expedited:
            n = 4 - (head >> 2 & 0x03) if size_indicated else self._natural_size(index, sub)
            self._transfer = None
            self.store.download(index, sub, bytes(data[4 : 4 + n]))
            return sdo.download_response(index, sub)
        entry = self.store.lookup(index, sub)
        if not entry.access.writable:
            raise SdoAbort(SdoAbortCode.READ_ONLY)
        size = _SIZE.unpack_from(data, 4)[0] if size_indicated else None
        self._transfer = _Transfer(False, index, sub, 0, t_s, bytearray(), size)
        return sdo.download_response(index, sub)

    def _block_upload(self, data: bytes, index: int, sub: int, t_s: float) -> list[bytes]:
        head = data[0]
        cs = head & 0x03
        t = self._transfer
        if cs != sdo_block.UploadSub.INITIATE:
            if not isinstance(t, BlockUpload):
                raise SdoAbort(SdoAbortCode.COMMAND_SPECIFIER)
            out = t.on_request(cs, data)
            if cs == sdo_block.UploadSub.END:
                self._transfer = None
            return out
        blksize, pst = check_blksize(data[4]), data[5]
        value = self.store.upload(index, sub)
        if pst and len(value) <= pst:
            return [self._initiate_upload(index, sub, t_s)]  # protocol switch: expedited/segmented
        crc = bool(head & sdo_block.CRC_SUPPORTED)
        self._transfer = BlockUpload(index, sub, t_s, value, crc, blksize)
        return [sdo_block.upload_initiate_response(index, sub, len(value), crc)]

    def _block_download(self, data: bytes, index: int, sub: int, t_s: float) -> list[bytes]:
        head = data[0]
        t = self._transfer
        if head & 0x01 == sdo_block.DownloadSub.END:
            if not isinstance(t, BlockDownload) or t.phase is not Phase.END:
                raise SdoAbort(SdoAbortCode.COMMAND_SPECIFIER)
            payload = t.on_end(data)
            self.store.download(t.index, t.subindex, payload)
            self._transfer = None
            return [sdo_block.download_end_response()]
        entry = self.store.lookup(index, sub)
        if not entry.access.writable:
            raise SdoAbort(SdoAbortCode.READ_ONLY)
        size = _SIZE.unpack_from(data, 4)[0] if head & sdo_block.SIZE_INDICATED else None
        variable = is_variable_length(entry.data_type)
        limit = MAX_DOWNLOAD_BYTES if variable else size_bytes(entry.data_type)
        if size is not None and size > limit:
            raise SdoAbort(SdoAbortCode.LENGTH_TOO_HIGH)
        if size is not None and not variable and size < limit:
            raise SdoAbort(SdoAbortCode.LENGTH_TOO_LOW)
        crc = bool(head & sdo_block.CRC_SUPPORTED)
        blksize = self.block_size
        self._transfer = BlockDownload(index, sub, t_s, size, crc, blksize, limit)
        return [sdo_block.download_initiate_response(index, sub, blksize, crc)]

    def _natural_size(self, index: int, sub: int) -> int:
        """Bytes an expedited download without size indication carries: the object's size."""
        entry = self.store.lookup(index, sub)
        return 4 if is_variable_length(entry.data_type) else min(4, size_bytes(entry.data_type))

    def _download_segment(self, data: bytes, t_s: float) -> bytes:
        t = self._transfer
        if not isinstance(t, _Transfer) or t.upload:
            raise SdoAbort(SdoAbortCode.COMMAND_SPECIFIER)
        head = data[0]
        toggle = head >> 4 & 1
        if toggle != t.toggle:
            raise SdoAbort(SdoAbortCode.TOGGLE_BIT)
        n = sdo.SEGMENT_BYTES - (head >> 1 & 0x07)
        t.data += data[1 : 1 + n]
        if len(t.data) > MAX_DOWNLOAD_BYTES:
            raise SdoAbort(SdoAbortCode.LENGTH_TOO_HIGH)
        t.toggle ^= 1
        t.last_s = t_s
        if head & 0x01:  # last segment (an abort clears the transfer in handle)
            if t.size is not None and t.size != len(t.data):
                raise SdoAbort(SdoAbortCode.LENGTH_MISMATCH)
            self.store.download(t.index, t.subindex, bytes(t.data))
            self._transfer = None
        return sdo.download_segment_response(toggle)


def _addressed(ccs: int, head: int) -> bool:
    """Whether a request with command byte ``head`` carries index and subindex."""
    if ccs == ClientCommand.BLOCK_UPLOAD:
        return head & 0x03 == sdo_block.UploadSub.INITIATE
    if ccs == ClientCommand.BLOCK_DOWNLOAD:
        return head & 0x01 == sdo_block.DownloadSub.INITIATE
    return ccs not in (ClientCommand.UPLOAD_SEGMENT, ClientCommand.DOWNLOAD_SEGMENT)


def _address(data: bytes) -> tuple[int, int]:
    index = int.from_bytes(data[1:3], "little") if len(data) >= 3 else 0
    sub = data[3] if len(data) >= 4 else 0
    return index, sub
