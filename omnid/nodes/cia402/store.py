"""The object dictionary of one node: values, SDO access rules, hooks for live objects."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from omnid.protocol.canopen.datatypes import (
    DataType,
    Value,
    decode,
    encode,
    is_variable_length,
    size_bytes,
)
from omnid.protocol.canopen.eds import Entry, ObjectDictionary
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode

Reader = Callable[[], Value]
#: called with the checked new value before it is stored; raises SdoAbort to refuse it
Writer = Callable[[Value], None]


def key(index: int, subindex: int) -> int:
    """Dictionary key of an entry: ``index << 8 | subindex``."""
    return index << 8 | subindex


class ObjectStore:
    """Values of every entry of ``od``; live entries read through readers, writes go to hooks.

    ``upload``/``download`` apply the SDO rules (existence, access, length, range) and raise
    :class:`SdoAbort`; ``get``/``put`` are the node's own unchecked access.
    """

    def __init__(self, od: ObjectDictionary) -> None:
        self.od = od
        self.values: dict[int, Value] = {k: e.default for k, e in od.entries.items()}
        self.readers: dict[int, Reader] = {}
        self.writers: dict[int, Writer] = {}
        #: values saved by 0x1010 (survive NMT resets, not a daemon restart)
        self.saved: dict[int, Value] = {}

    # the node's own access -------------------------------------------------------------
    def get(self, index: int, subindex: int = 0) -> Value:
        """Current value (a live reader if there is one)."""
        k = index << 8 | subindex
        reader = self.readers.get(k)
        return reader() if reader is not None else self.values[k]

    def get_int(self, index: int, subindex: int = 0) -> int:
        """Current value of an integer entry."""
        return int(self.get(index, subindex))

    def put(self, index: int, subindex: int, value: Value) -> None:
        """Store ``value`` without checks or hooks."""
        self.values[index << 8 | subindex] = value

    def on_read(self, index: int, subindex: int, reader: Reader) -> None:
        """Read entry ``index:subindex`` live through ``reader``."""
        self.readers[key(index, subindex)] = reader

    def on_write(self, index: int, subindex: int, writer: Writer) -> None:
        """Call ``writer`` (checks and effects) on every accepted write."""
        self.writers[key(index, subindex)] = writer

    # SDO access --------------------------------------------------------------------------
    def lookup(self, index: int, subindex: int) -> Entry:
        """The entry, or the abort for a missing object / subindex."""
        entry = self.od.entries.get(index << 8 | subindex)
        if entry is None:
            code = SdoAbortCode.NO_SUBINDEX if index in self.od.objects else SdoAbortCode.NO_OBJECT
            raise SdoAbort(code)
        return entry

    def upload(self, index: int, subindex: int) -> bytes:
        """Bytes of a readable entry."""
        entry = self.lookup(index, subindex)
        if not entry.access.readable:
            raise SdoAbort(SdoAbortCode.WRITE_ONLY)
        return encode(entry.data_type, self.get(index, subindex))

    def download(self, index: int, subindex: int, data: bytes) -> None:
        """Check and write ``data`` to a writable entry (hook first, then the value)."""
        entry = self.lookup(index, subindex)
        if not entry.access.writable:
            raise SdoAbort(SdoAbortCode.READ_ONLY)
        self.write_entry(entry, data)

    def write_entry(self, entry: Entry, data: bytes) -> None:
        """Length and range checks, hook, store: the common path of SDO and RPDO writes."""
        dt = entry.data_type
        if not is_variable_length(dt):
            size = size_bytes(dt)
            if len(data) > size:
                raise SdoAbort(SdoAbortCode.LENGTH_TOO_HIGH)
            if len(data) < size:
                raise SdoAbort(SdoAbortCode.LENGTH_TOO_LOW)
        value = decode(dt, data)
        check_range(entry, value)
        writer = self.writers.get(entry.key)
        if writer is not None:
            writer(value)
        self.values[entry.key] = value

    # store / restore / reset ---------------------------------------------------------------
    def save(self, keys: Iterable[int]) -> None:
        """Remember the current values of ``keys`` (0x1010 "save")."""
        self.saved = {k: self.get(k >> 8, k & 0xFF) for k in keys}

    def reset(self, low: int, high: int) -> None:
        """Entries with ``low <= index <= high`` back to their saved or EDS default values."""
        for k, entry in self.od.entries.items():
            if low <= entry.index <= high:
                self.values[k] = self.saved.get(k, entry.default)


def check_range(entry: Entry, value: Value) -> None:
    """Raise the value-range abort when ``value`` is outside the entry's limits."""
    if isinstance(value, bytes):
        return
    if isinstance(value, float) and not math.isfinite(value):
        raise SdoAbort(SdoAbortCode.VALUE_RANGE)
    if entry.high is not None and value > entry.high:
        raise SdoAbort(SdoAbortCode.VALUE_TOO_HIGH)
    if entry.low is not None and value < entry.low:
        raise SdoAbort(SdoAbortCode.VALUE_TOO_LOW)


__all__ = ["DataType", "ObjectStore", "check_range", "key"]
