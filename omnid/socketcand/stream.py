"""Cutting a client's byte stream into ``< ... >`` elements, in bounded memory.

Pure module (no I/O). Bytes between elements are skipped: whitespace silently, anything else
reported once per run as garbage, however many reads the run spans. A ``<`` before the
closing ``>`` ends the unfinished element as unterminated and starts a new one. An element
longer than the limit is reported once and skipped up to its ``>`` (or the next ``<``). The
reader never holds more than ``max_element_bytes``, however much arrives.

>>> reader = ElementReader(64)
>>> reader.feed(b"< echo >\\n< send 123 0 >< ope")
[b'< echo >', b'< send 123 0 >']
>>> reader.feed(b"n vcan0 >junk< rawmode")
[b'< open vcan0 >', StreamError(kind='garbage', size=4)]
>>> reader.pending
9
"""

from __future__ import annotations

from dataclasses import dataclass

_OPEN = b"<"
_CLOSE = b">"


@dataclass(frozen=True, slots=True)
class StreamError:
    """Something in the stream that is not an element; ``size`` is how many bytes it cost."""

    kind: str  #: ``garbage``, ``unterminated`` (``<`` before ``>``) or ``too_long``
    size: int


Element = bytes | StreamError


class ElementReader:
    """Feed bytes as they arrive; get the complete elements and errors, in order."""

    def __init__(self, max_element_bytes: int) -> None:
        self.max_element_bytes = max_element_bytes
        self._buf = bytearray()  #: the unfinished element, from its ``<``
        self._skipping = False  #: inside an over-long element, dropping it
        self._in_garbage = False  #: a garbage run was reported and has not ended yet

    @property
    def pending(self) -> int:
        """Bytes of an unfinished element held (a half-sent command)."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Element]:
        """The elements and errors completed by ``data``."""
        out: list[Element] = []
        view = memoryview(data)
        pos, end = 0, len(data)
        while pos < end:
            if self._skipping:
                pos = self._skip(data, pos)
            elif self._buf:
                pos = self._continue(data, pos, out)
            else:
                pos = self._between(data, view, pos, out)
        return out

    def _between(self, data: bytes, view: memoryview, pos: int, out: list[Element]) -> int:
        """Outside an element: skip to the next ``<``; non-whitespace on the way is garbage."""
        start = data.find(_OPEN, pos)
        stop = len(data) if start < 0 else start
        if not self._in_garbage and bytes(view[pos:stop]).strip():
            out.append(StreamError("garbage", stop - pos))
            self._in_garbage = True
        if start >= 0:
            self._in_garbage = False
            self._buf += b"<"
            return start + 1
        return stop

    def _continue(self, data: bytes, pos: int, out: list[Element]) -> int:
        """Inside an element: up to its ``>``, a new ``<``, the size limit or the data's end."""
        close = data.find(_CLOSE, pos)
        reopen = data.find(_OPEN, pos, close if close >= 0 else len(data))
        upto = reopen if reopen >= 0 else close + 1 if close >= 0 else len(data)
        if len(self._buf) + upto - pos > self.max_element_bytes:
            out.append(StreamError("too_long", len(self._buf) + upto - pos))
            self._buf.clear()
            self._skipping = True
            return pos
        if reopen >= 0:
            out.append(StreamError("unterminated", len(self._buf) + reopen - pos))
            self._buf.clear()
            return reopen
        self._buf += data[pos:upto]
        if close >= 0:
            out.append(bytes(self._buf))
            self._buf.clear()
        return upto

    def _skip(self, data: bytes, pos: int) -> int:
        """Inside an over-long element: drop bytes up to its ``>`` or the next ``<``."""
        close = data.find(_CLOSE, pos)
        reopen = data.find(_OPEN, pos, close if close >= 0 else len(data))
        if reopen >= 0 or close >= 0:
            self._skipping = False
            return reopen if reopen >= 0 else close + 1
        return len(data)
