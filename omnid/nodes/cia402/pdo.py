"""PDO engine of one node (CiA 301): the four RPDOs and four TPDOs, their mapping checks.

Communication and mapping objects live in the :class:`ObjectStore`; this module compiles
them into :class:`Tpdo`/:class:`Rpdo` tables whenever one of them is written (the store's
hooks call :meth:`PdoEngine.check_comm` / :meth:`check_mapping` before the write and
:meth:`rebuild` after it).
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from omnid.nodes.cia402.store import ObjectStore
from omnid.protocol.canopen.cobid import COB_ID_EXTENDED, COB_ID_INVALID, COB_ID_NO_RTR
from omnid.protocol.canopen.datatypes import INTEGER_TYPES, encode, struct_of
from omnid.protocol.canopen.eds import Entry
from omnid.protocol.canopen.pdo import (
    MAX_MAPPED,
    MAX_PDO_BITS,
    RTR_ONLY,
    SYNC_ACYCLIC,
    SYNC_RTR,
    MapEntry,
    is_synchronous,
    valid_transmission_type,
)
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode

RPDO_COMM, RPDO_MAP, TPDO_COMM, TPDO_MAP = 0x1400, 0x1600, 0x1800, 0x1A00
PDO_COUNT = 4


@dataclass(slots=True)
class Tpdo:
    """One valid TPDO, compiled."""

    number: int  #: 1..4
    cob_id: int
    transmission: int
    inhibit_s: float
    event_s: float
    entries: tuple[Entry, ...]
    #: per entry, the struct that packs an int value directly (None: :func:`encode` it)
    packers: tuple[struct.Struct | None, ...]
    sync_count: int = 0
    last_sent_s: float = -1e9
    last_data: bytes | None = None
    pending: bool = False  #: an event waits for the inhibit time
    rtr_allowed: bool = False  #: COB-ID bit 30 clear: an RTR on its COB-ID is answered
    sampled: bytes | None = None  #: type 252: the data sampled at the last SYNC


@dataclass(slots=True)
class Rpdo:
    """One valid RPDO, compiled."""

    number: int
    cob_id: int
    transmission: int
    event_s: float  #: deadline monitoring (0 = off)
    entries: tuple[Entry, ...]
    size: int
    last_rx_s: float | None = None
    timed_out: bool = False
    buffered: bytes | None = None  #: synchronous RPDO: applied at the next SYNC


@dataclass
class PdoEngine:
    """Compiled PDO tables over one node's :class:`ObjectStore`."""

    store: ObjectStore
    tpdos: list[Tpdo] = field(default_factory=list)
    rpdos: list[Rpdo] = field(default_factory=list)
    #: incremented on every rebuild (the bank re-routes COB-IDs when it changes)
    version: int = 0
    on_rebuild: Callable[[], None] | None = None
    #: build and send no TPDO (:meth:`Cia402Bank.mute_tpdos`)
    muted: bool = False

    def install_hooks(self) -> None:
        """Guard the communication and mapping objects with the CiA 301 rules."""
        st = self.store
        for k in range(PDO_COUNT):
            for base_comm, base_map in ((RPDO_COMM, RPDO_MAP), (TPDO_COMM, TPDO_MAP)):
                comm, mapping = base_comm + k, base_map + k
                st.on_write(comm, 1, self._cob_writer(comm))
                st.on_write(comm, 2, self._type_writer(comm))
                for sub in (3, 5):
                    if st.od.entry(comm, sub) is not None:
                        st.on_write(comm, sub, self._plain_writer(comm, sub))
                st.on_write(mapping, 0, self._count_writer(comm, mapping))
                for sub in range(1, MAX_MAPPED + 1):
                    st.on_write(mapping, sub, self._entry_writer(comm, mapping, sub))

    # write hooks ------------------------------------------------------------------------
    def _valid(self, comm: int) -> bool:
        return not self.store.get_int(comm, 1) & COB_ID_INVALID

    def _cob_writer(self, comm: int) -> Callable[[object], None]:
        def write(value: object) -> None:
            new = int(value)  # type: ignore[call-overload]
            old = self.store.get_int(comm, 1)
            if new & COB_ID_EXTENDED:
                raise SdoAbort(SdoAbortCode.VALUE_RANGE)
            both_valid = not old & COB_ID_INVALID and not new & COB_ID_INVALID
            if both_valid and (new & 0x7FF) != (old & 0x7FF):
                raise SdoAbort(SdoAbortCode.VALUE_RANGE)  # change the ID only while invalid
            self._after(comm, 1, new)

        return write

    def _type_writer(self, comm: int) -> Callable[[object], None]:
        def write(value: object) -> None:
            if not valid_transmission_type(int(value), comm >= TPDO_COMM):  # type: ignore[call-overload]
                raise SdoAbort(SdoAbortCode.VALUE_RANGE)
            self._after(comm, 2, value)

        return write

    def _plain_writer(self, comm: int, sub: int) -> Callable[[object], None]:
        def write(value: object) -> None:
            if sub == 3 and self._valid(comm):  # CiA 301: inhibit time only while invalid
                raise SdoAbort(SdoAbortCode.DEVICE_STATE)
            self._after(comm, sub, value)

        return write

    def _count_writer(self, comm: int, mapping: int) -> Callable[[object], None]:
        def write(value: object) -> None:
            count = int(value)  # type: ignore[call-overload]
            if self._valid(comm):
                raise SdoAbort(SdoAbortCode.DEVICE_STATE)
            if count > MAX_MAPPED:
                raise SdoAbort(SdoAbortCode.VALUE_TOO_HIGH)
            entries = [self.store.get_int(mapping, s) for s in range(1, count + 1)]
            bits = sum(MapEntry.unpack(e).bits for e in entries)
            if bits > MAX_PDO_BITS:
                raise SdoAbort(SdoAbortCode.PDO_TOO_LONG)
            for e in entries:
                self._mappable(MapEntry.unpack(e), comm >= TPDO_COMM)
            self._after(mapping, 0, count)

        return write

    def _entry_writer(self, comm: int, mapping: int, sub: int) -> Callable[[object], None]:
        def write(value: object) -> None:
            if self._valid(comm) or self.store.get_int(mapping, 0) != 0:
                raise SdoAbort(SdoAbortCode.DEVICE_STATE)
            raw = int(value)  # type: ignore[call-overload]
            if raw:
                self._mappable(MapEntry.unpack(raw), comm >= TPDO_COMM)
            self.store.put(mapping, sub, raw)

        return write

    def _mappable(self, m: MapEntry, transmit: bool) -> None:
        """Abort 0x06040041 unless ``m`` names a mappable object of the right direction."""
        entry = self.store.od.entry(m.index, m.subindex)
        if entry is None or not entry.pdo_mappable or entry.bits != m.bits:
            raise SdoAbort(SdoAbortCode.NOT_MAPPABLE)
        if transmit and not entry.access.readable:
            raise SdoAbort(SdoAbortCode.NOT_MAPPABLE)
        if not transmit and not entry.access.writable:
            raise SdoAbort(SdoAbortCode.NOT_MAPPABLE)

    def _after(self, index: int, sub: int, value: object) -> None:
        self.store.put(index, sub, value)  # type: ignore[arg-type]
        self.rebuild()

    # compile ------------------------------------------------------------------------------
    def rebuild(self) -> None:
        """Recompile the valid PDOs from the store (after a write or an NMT reset)."""
        st = self.store
        self.tpdos, self.rpdos = [], []
        for k in range(PDO_COUNT):
            comm, mapping = TPDO_COMM + k, TPDO_MAP + k
            if self._valid(comm):
                entries = self._entries(mapping)
                self.tpdos.append(
                    Tpdo(
                        k + 1,
                        st.get_int(comm, 1) & 0x7FF,
                        st.get_int(comm, 2),
                        st.get_int(comm, 3) * 100e-6,
                        st.get_int(comm, 5) * 1e-3,
                        entries,
                        tuple(map(_int_packer, entries)),
                        rtr_allowed=not st.get_int(comm, 1) & COB_ID_NO_RTR,
                    )
                )
            comm, mapping = RPDO_COMM + k, RPDO_MAP + k
            if self._valid(comm):
                entries = self._entries(mapping)
                self.rpdos.append(
                    Rpdo(
                        k + 1,
                        st.get_int(comm, 1) & 0x7FF,
                        st.get_int(comm, 2),
                        st.get_int(comm, 5) * 1e-3,
                        entries,
                        sum(e.bits for e in entries) // 8,
                    )
                )
        self.version += 1
        if self.on_rebuild is not None:
            self.on_rebuild()

    def _entries(self, mapping: int) -> tuple[Entry, ...]:
        st = self.store
        out = []
        for sub in range(1, st.get_int(mapping, 0) + 1):
            m = MapEntry.unpack(st.get_int(mapping, sub))
            entry = st.od.entry(m.index, m.subindex)
            if entry is not None:
                out.append(entry)
        return tuple(out)

    # run time -----------------------------------------------------------------------------
    def tpdo_data(self, tpdo: Tpdo) -> bytes:
        """Sample the mapped objects of ``tpdo``."""
        get = self.store.get
        parts = []
        for e, packer in zip(tpdo.entries, tpdo.packers, strict=True):
            value = get(e.index, e.subindex)
            if packer is not None and isinstance(value, int):
                try:
                    parts.append(packer.pack(value))
                    continue
                except struct.error:  # out of range: encode saturates
                    pass
            parts.append(encode(e.data_type, value))
        return b"".join(parts)

    def on_sync(self, counter: int | None, t_s: float) -> list[tuple[int, bytes]]:
        """Synchronous TPDOs due at this SYNC: ``(cob_id, data)``."""
        if self.muted:
            return []
        out = []
        for p in self.tpdos:
            t = p.transmission
            if t == SYNC_RTR:
                p.sampled = self.tpdo_data(p)
                continue
            if not is_synchronous(t):
                continue
            if t == SYNC_ACYCLIC:
                data = self.tpdo_data(p)
                if data != p.last_data:
                    out.append(self._sent(p, data, t_s))
                continue
            p.sync_count += 1
            if p.sync_count >= t:
                p.sync_count = 0
                out.append(self._sent(p, self.tpdo_data(p), t_s))
        return out

    def on_tick(self, t_s: float) -> list[tuple[int, bytes]]:
        """Event-driven TPDOs due: event timer elapsed, or data changed after the inhibit time."""
        if self.muted:
            return []
        out = []
        for p in self.tpdos:
            if is_synchronous(p.transmission) or p.transmission in RTR_ONLY:
                continue
            timer_due = p.event_s > 0 and t_s - p.last_sent_s >= p.event_s - 1e-9
            data = self.tpdo_data(p)
            changed = data != p.last_data
            if (timer_due or changed or p.pending) and t_s - p.last_sent_s >= p.inhibit_s - 1e-9:
                out.append(self._sent(p, data, t_s))
            elif changed:
                p.pending = True
        return out

    def remote_request(self, cob_id: int, t_s: float) -> tuple[int, bytes] | None:
        """An RTR on ``cob_id``: the TPDO's answer, or None when no valid TPDO there allows RTR.

        Type 252 answers the data sampled at the last SYNC (sampled now before the first);
        every other type samples now (CiA 301).
        """
        for p in self.tpdos:
            if p.cob_id != cob_id:
                continue
            if not p.rtr_allowed:
                return None
            data = p.sampled if p.transmission == SYNC_RTR and p.sampled is not None else None
            return self._sent(p, data if data is not None else self.tpdo_data(p), t_s)
        return None

    @staticmethod
    def _sent(p: Tpdo, data: bytes, t_s: float) -> tuple[int, bytes]:
        p.last_data, p.last_sent_s, p.pending = data, t_s, False
        return p.cob_id, data

    def receive(self, rpdo: Rpdo, data: bytes, t_s: float) -> bool:
        """An RPDO arrived: apply (event-driven) or buffer (synchronous); False if too short."""
        if len(data) < rpdo.size:
            return False
        rpdo.last_rx_s = t_s
        rpdo.timed_out = False
        if is_synchronous(rpdo.transmission):
            rpdo.buffered = bytes(data)
        else:
            self.apply(rpdo, data)
        return True

    def apply(self, rpdo: Rpdo, data: bytes) -> None:
        """Write the mapped objects (hooks run as for SDO writes; refusals are ignored)."""
        offset = 0
        for e in rpdo.entries:
            n = e.bits // 8
            # out of range: the object keeps its value, as a drive ignores it
            with contextlib.suppress(SdoAbort):
                self.store.write_entry(e, data[offset : offset + n])
            offset += n

    def apply_buffered(self) -> None:
        """SYNC: synchronous RPDOs received since the last SYNC take effect."""
        for r in self.rpdos:
            if r.buffered is not None:
                data, r.buffered = r.buffered, None
                self.apply(r, data)

    def timed_out_rpdos(self, t_s: float) -> list[Rpdo]:
        """RPDOs whose event timer (deadline) passed since their last reception, once each."""
        out = []
        for r in self.rpdos:
            last = r.last_rx_s
            if r.event_s > 0 and last is not None and not r.timed_out:
                r.timed_out = t_s - last > r.event_s + 1e-9
                if r.timed_out:
                    out.append(r)
        return out


def _int_packer(entry: Entry) -> struct.Struct | None:
    """The struct of an integer entry (its in-range ints pack as they are), else None."""
    return struct_of(entry.data_type) if entry.data_type in INTEGER_TYPES else None
