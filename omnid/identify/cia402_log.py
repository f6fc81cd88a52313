"""A log of CiA 402 drives decoded with the robot's ``[cia402]`` node IDs and the shipped EDS.

The PDO layout is followed as the log sets it up: the EDS defaults (RPDO1 controlword 0x6040 +
target velocity 0x60FF; TPDO1 statusword 0x6041 + velocity actual 0x606C, TPDO2 position actual
0x6064 + current actual 0x6078), then every expedited SDO download to a drive that its server
acknowledged (communication and mapping objects 0x1400-0x1A03, SYNC COB-ID 0x1005, rated
current 0x6075 and torque 0x6076), and NMT resets (back to the EDS defaults).

The host's frames (NMT, SYNC, RPDOs, SDO requests, other nodes' heartbeats) are the replay's
inputs, as they were on the bus. The drives' TPDOs are the measurements: a synchronous TPDO is
sampled at the SYNC before it (CiA 301), an event-driven one when it was sent. Compared: velocity
actual 0x606C (rpm), position actual 0x6064 (counts, unwrapped from the first sample) and a
current: motor current 0x2004 (mA), else current actual 0x6078 (per mille of 0x6075), else
torque actual 0x6077 (per mille of 0x6076) divided by the configured torque constant (the
constant a drive converts with). Statuswords showing a fault, and EMCYs, are warnings. A drive
whose TPDOs come before any NMT command to it was running when the log started: frames at t = 0
start it (and enable it, as its first statusword shows) for the replay, with a warning.
Pure: the EDS comes as text.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from omnid.errors import UsageError
from omnid.identify.decoded import LogData, Measured, check_excitation, frames_text, unwrap_counts
from omnid.identify.logs import FrameLog
from omnid.protocol import CanFrame
from omnid.protocol.canopen.cobid import (
    COB_ID_INVALID,
    EMCY_BASE,
    HEARTBEAT_BASE,
    NMT_COB_ID,
    SDO_RX_BASE,
    SDO_TX_BASE,
    NmtCommand,
    NmtState,
)
from omnid.protocol.canopen.datatypes import decode, size_bytes
from omnid.protocol.canopen.eds import Entry, ObjectDictionary
from omnid.protocol.canopen.pdo import MapEntry, is_synchronous

RPDO_COMM, RPDO_MAP, TPDO_COMM, TPDO_MAP = 0x1400, 0x1600, 0x1800, 0x1A00
PDO_COUNT = 4
TARGET_VELOCITY = 0x60FF
STATUSWORD = 0x6041
VELOCITY_ACTUAL = 0x606C
POSITION_ACTUAL = 0x6064
#: the current sources, best first (motor current mA, current actual, torque actual)
CURRENT_SOURCES = (0x2004, 0x6078, 0x6077)
#: statusword & 0x4F of fault reaction active / fault
_FAULT_BITS = {0x0F: "fault reaction active", 0x08: "fault"}
_OTHER_PROTOCOL = (
    'is this log from another protocol (protocol.profile = "dbc"), or of other node IDs '
    "(cia402.node_ids)?"
)


@dataclass(frozen=True)
class _Pdo:
    """One valid PDO of one drive as the log has mapped it."""

    wheel: int
    entries: tuple[Entry, ...]
    size: int
    synchronous: bool


@dataclass
class _Drive:
    """One drive's objects as the log configures them (EDS defaults + acknowledged writes)."""

    wheel: int
    node_id: int
    od: ObjectDictionary
    values: dict[int, int | float | str | bytes] = field(default_factory=dict)
    #: expedited downloads requested and not yet answered: (index, sub) -> data
    pending: dict[tuple[int, int], bytes] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.reset(0x0000, 0xFFFF)

    def reset(self, low: int, high: int) -> None:
        """Objects ``low..high`` back to the EDS defaults (an NMT reset)."""
        for k, e in self.od.entries.items():
            if low <= e.index <= high:
                self.values[k] = e.default
        self.pending.clear()

    def get(self, index: int, sub: int = 0) -> int:
        value = self.values.get(index << 8 | sub, 0)
        return int(value) if isinstance(value, (int, float)) else 0

    def request(self, data: bytes) -> None:
        """An SDO request to this drive: remember an expedited download."""
        cmd = data[0]
        if cmd >> 5 != 1 or not cmd & 0x02:  # initiate download, expedited
            return
        size = 4 - (cmd >> 2 & 3) if cmd & 0x01 else 4
        index, sub = int.from_bytes(data[1:3], "little"), data[3]
        self.pending[(index, sub)] = bytes(data[4 : 4 + size])

    def answer(self, data: bytes) -> tuple[int, int] | None:
        """This drive's SDO answer; the (index, sub) of a download it acknowledged."""
        index, sub = int.from_bytes(data[1:3], "little"), data[3]
        raw = self.pending.pop((index, sub), None)
        if data[0] != 0x60 or raw is None:
            return None
        entry = self.od.entry(index, sub)
        if entry is None:
            return None
        try:
            n = size_bytes(entry.data_type)
            self.values[entry.key] = decode(entry.data_type, raw[:n].ljust(n, b"\0"))
        except (ValueError, TypeError):  # a variable-length object: not one the decoder follows
            return None
        return index, sub


@dataclass
class _Tables:
    """The COB-IDs of the drives' PDOs and SYNC as currently configured."""

    rpdos: dict[int, _Pdo]
    tpdos: dict[int, _Pdo]
    sync: int


def _tables(drives: Sequence[_Drive]) -> _Tables:
    rpdos: dict[int, _Pdo] = {}
    tpdos: dict[int, _Pdo] = {}
    for d in drives:
        for k in range(PDO_COUNT):
            for comm, mapping, table in (
                (RPDO_COMM + k, RPDO_MAP + k, rpdos),
                (TPDO_COMM + k, TPDO_MAP + k, tpdos),
            ):
                cob = d.get(comm, 1)
                if cob & COB_ID_INVALID:
                    continue
                entries = []
                for sub in range(1, d.get(mapping, 0) + 1):
                    m = MapEntry.unpack(d.get(mapping, sub))
                    entry = d.od.entry(m.index, m.subindex)
                    if entry is not None:
                        entries.append(entry)
                size = sum(e.bits for e in entries) // 8
                table[cob & 0x7FF] = _Pdo(
                    d.wheel, tuple(entries), size, is_synchronous(d.get(comm, 2))
                )
    return _Tables(rpdos, tpdos, drives[0].get(0x1005) & 0x7FF)


@dataclass
class _Series:
    """Samples of one object of one drive."""

    t: list[float] = field(default_factory=list)
    v: list[float] = field(default_factory=list)

    def add(self, t: float, v: float) -> None:
        self.t.append(t)
        self.v.append(v)


def _amps(drive: _Drive, index: int, value: float, torque_constant: float) -> float:
    """A current source's value in amps (with the rated values the drive has now and its
    wheel's torque constant)."""
    if index == 0x2004:
        return value * 1e-3
    if index == 0x6078:
        return value * drive.get(0x6075) * 1e-6
    return value * drive.get(0x6076) * 1e-6 / torque_constant


def decode_cia402_log(
    log: FrameLog,
    node_ids: Sequence[int],
    eds_text: str,
    torque_constant_nm_per_a: tuple[float, float, float],
) -> LogData:
    """Decode ``log`` of the drives ``node_ids`` (wheel i + 1 is ``node_ids[i]``); a clear
    UsageError when nothing of CiA 402 decodes, or the host's targets or the TPDOs are missing."""
    name = log.path.name
    drives = [
        _Drive(w + 1, n, ObjectDictionary.from_eds_text(eds_text, n))
        for w, n in enumerate(node_ids[:3])
    ]
    by_id = {d.node_id: d for d in drives}
    tables = _tables(drives)
    t0 = float(log.times_s[0])
    inputs: list[tuple[float, CanFrame]] = []
    series: dict[tuple[int, int], _Series] = {}
    targets: dict[int, list[tuple[float, float]]] = {d.wheel: [] for d in drives}
    kinds: Counter[str] = Counter()
    undecoded: Counter[int] = Counter()
    faults: dict[int, tuple[float, str]] = {}
    emcys: Counter[tuple[int, int]] = Counter()
    last_sync: float | None = None
    nmt_seen: set[int] = set()  #: wheels an NMT command addressed
    running: set[int] = set()  #: wheels whose TPDOs came before any NMT command to them

    def refuse(frame: CanFrame, reason: str) -> None:
        kinds[f"rejected {reason}"] += 1
        undecoded[frame.can_id] += 1

    for t_abs, frame in zip(log.times_s, log.frames, strict=True):
        t = float(t_abs) - t0
        cob, data = frame.can_id, frame.data
        if frame.is_extended or frame.is_remote or frame.is_error or frame.is_fd:
            refuse(frame, "not a CANopen frame (extended, remote, error or FD)")
            continue
        if cob == NMT_COB_ID:
            if len(data) != 2:
                refuse(frame, "NMT length")
                continue
            kinds["NMT"] += 1
            inputs.append((t, frame))
            command, target = data[0], data[1]
            for d in drives if target == 0 else [by_id[target]] if target in by_id else []:
                nmt_seen.add(d.wheel)
                if command == NmtCommand.RESET_NODE:
                    d.reset(0x0000, 0xFFFF)
                elif command == NmtCommand.RESET_COMMUNICATION:
                    d.reset(0x1000, 0x1FFF)
            tables = _tables(drives)
        elif cob == tables.sync:
            if len(data) > 1:
                refuse(frame, "SYNC length")
                continue
            kinds["SYNC"] += 1
            last_sync = t
            inputs.append((t, frame))
        elif cob in tables.rpdos:
            pdo = tables.rpdos[cob]
            if len(data) < pdo.size:
                refuse(frame, f"RPDO shorter than its mapping ({pdo.size} bytes)")
                continue
            kinds["RPDO"] += 1
            inputs.append((t, frame))
            for entry, value in _values(pdo, data):
                if entry.index == TARGET_VELOCITY:
                    targets[pdo.wheel].append((t, value))
        elif cob in tables.tpdos:
            pdo = tables.tpdos[cob]
            if len(data) != pdo.size:
                refuse(frame, f"TPDO length other than its mapping ({pdo.size} bytes)")
                continue
            kinds["TPDO"] += 1
            if pdo.wheel not in nmt_seen:  # only an operational drive sends PDOs
                running.add(pdo.wheel)
            sample_t = last_sync if pdo.synchronous and last_sync is not None else t
            drive = drives[pdo.wheel - 1]
            for entry, value in _values(pdo, data):
                if entry.index in CURRENT_SOURCES:
                    kt = torque_constant_nm_per_a[pdo.wheel - 1]
                    value = _amps(drive, entry.index, value, kt)
                series.setdefault((pdo.wheel, entry.index), _Series()).add(sample_t, value)
                state = _FAULT_BITS.get(int(value) & 0x4F) if entry.index == STATUSWORD else None
                if state is not None and pdo.wheel not in faults:
                    faults[pdo.wheel] = (t, state)
        elif cob - SDO_RX_BASE in by_id:
            if len(data) != 8:
                refuse(frame, "SDO length")
                continue
            kinds["SDO request"] += 1
            inputs.append((t, frame))
            by_id[cob - SDO_RX_BASE].request(data)
        elif cob - SDO_TX_BASE in by_id:
            if len(data) != 8:
                refuse(frame, "SDO length")
                continue
            kinds["SDO answer"] += 1
            drive = by_id[cob - SDO_TX_BASE]
            written = drive.answer(data)
            if written is None:
                continue
            if written[0] == TARGET_VELOCITY:
                targets[drive.wheel].append((t, float(drive.get(TARGET_VELOCITY))))
            if 0x1005 <= written[0] < 0x1C00:
                tables = _tables(drives)
        elif cob - HEARTBEAT_BASE in by_id:
            if len(data) != 1 or data[0] not in NmtState._value2member_map_:
                refuse(frame, "heartbeat not an NMT state")
                continue
            kinds["heartbeat"] += 1
        elif cob - EMCY_BASE in by_id:
            if len(data) != 8:
                refuse(frame, "EMCY length")
                continue
            kinds["EMCY"] += 1
            code = int.from_bytes(data[0:2], "little")
            if code:
                emcys[(by_id[cob - EMCY_BASE].wheel, code)] += 1
        elif HEARTBEAT_BASE < cob <= HEARTBEAT_BASE + 0x7F and len(data) == 1:
            kinds["heartbeat of another node"] += 1  # the drives may consume it (0x1016)
            inputs.append((t, frame))
        else:
            refuse(frame, "unknown_id")
    ids = ", ".join(str(n) for n in node_ids)
    reasons = "; ".join(sorted(k.removeprefix("rejected ") for k in kinds if "rejected" in k))
    if not kinds["TPDO"]:
        what = "frame decodes" if not (kinds["RPDO"] or kinds["SDO answer"]) else "TPDO decodes"
        raise UsageError(
            f"{name}: no {what} as CiA 402 of node IDs {ids} (the EDS PDO mapping and the "
            f"log's SDO writes): {frames_text(undecoded)} did not decode ({reasons}); "
            f"{_OTHER_PROTOCOL}"
        )
    if not any(targets.values()):
        raise UsageError(
            f"{name}: no target velocity 0x60FF of node IDs {ids} in the log (neither an RPDO "
            "mapping it nor an SDO write): the replay needs the host's RPDOs and SYNCs "
            "(record the bus, not only the drives' frames)"
        )
    warnings = list(log.warnings)
    if undecoded:
        warnings.append(
            f"{name}: {frames_text(undecoded)} did not decode and were ignored ({reasons}): "
            "another node on the bus, or another protocol"
        )
    for wheel, (t, state) in sorted(faults.items()):
        warnings.append(f"{name}: the drive of wheel {wheel} reported {state} at {t:.3f} s")
    for (wheel, code), count in sorted(emcys.items()):
        warnings.append(f"{name}: the drive of wheel {wheel} sent EMCY 0x{code:04X} ({count}x)")
    if running:
        start, notes = _already_running([drives[w - 1] for w in sorted(running)], series)
        inputs[:0] = [(0.0, f) for f in start]
        warnings += [f"{name}: {note}" for note in notes]
    measured = _measured(drives, series)
    if not measured:
        raise UsageError(
            f"{name}: the TPDOs of node IDs {ids} map none of velocity actual 0x606C, position "
            "actual 0x6064, motor current 0x2004, current actual 0x6078 or torque actual "
            "0x6077: nothing to compare the model with"
        )
    for d in drives:
        if not any(m.node == d.wheel for m in measured):
            warnings.append(f"{name}: no TPDO of node {d.node_id}: wheel {d.wheel} not compared")
    command_rpm = {
        w: (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
        for w, rows in targets.items()
        if rows
    }
    duration = float(log.times_s[-1] - t0)
    check_excitation(name, duration, command_rpm)
    return LogData(
        name,
        tuple(inputs),
        {},
        {},
        command_rpm,
        duration,
        dict(kinds),
        tuple(warnings),
        tuple(measured),
    )


def _already_running(
    drives: Sequence[_Drive], series: dict[tuple[int, int], _Series]
) -> tuple[list[CanFrame], list[str]]:
    """Frames that bring the replay's drives to where the log found them (operational, and
    enabled when their first statusword says so, in the mode 0x6061 shows if a TPDO maps it),
    and what was assumed."""
    frames: list[CanFrame] = []
    notes = []
    for d in drives:
        frames.append(CanFrame(NMT_COB_ID, bytes([NmtCommand.START, d.node_id])))
        what = "operational"
        status = series.get((d.wheel, STATUSWORD))
        if status is not None and int(status.v[0]) & 0x6F == 0x27:  # operation enabled
            mode = series.get((d.wheel, 0x6061))
            if mode is not None:
                value = int(mode.v[0]) & 0xFF
                frames.append(
                    CanFrame(
                        SDO_RX_BASE + d.node_id, bytes([0x2F, 0x60, 0x60, 0, value]) + bytes(3)
                    )
                )
                what += f", operation enabled in mode {int(mode.v[0])}"
            else:
                what += (
                    ", operation enabled in the EDS default mode 3 (profile velocity: 0x6061 is "
                    "in no TPDO)"
                )
            for controlword in (0x06, 0x07, 0x0F):
                sdo = bytes([0x2B, 0x40, 0x60, 0, controlword, 0, 0, 0])
                frames.append(CanFrame(SDO_RX_BASE + d.node_id, sdo))
        notes.append(
            f"the log starts with node {d.node_id} running (its TPDOs before any NMT command): "
            f"the replay starts it {what}; whatever the master set up before the log (SDO "
            "writes, PDO mapping) is taken as the EDS has it"
        )
    return frames, notes


def _values(pdo: _Pdo, data: bytes) -> list[tuple[Entry, float]]:
    """The mapped numbers of a PDO's data."""
    out = []
    offset = 0
    for e in pdo.entries:
        n = e.bits // 8
        value = decode(e.data_type, data[offset : offset + n])
        offset += n
        if isinstance(value, (int, float)):
            out.append((e, float(value)))
    return out


def _measured(drives: Sequence[_Drive], series: dict[tuple[int, int], _Series]) -> list[Measured]:
    """The compared signals of each wheel (at least two samples each)."""
    out = []
    for d in drives:
        w = d.wheel
        speed = series.get((w, VELOCITY_ACTUAL))
        if speed is not None and len(speed.t) >= 2:
            out.append(Measured("speed", w, np.array(speed.t), np.array(speed.v)))
        source = next(
            (i for i in CURRENT_SOURCES if len(series.get((w, i), _Series()).t) >= 2), None
        )
        if source is not None:
            s = series[(w, source)]
            out.append(Measured("current", w, np.array(s.t), np.array(s.v)))
        position = series.get((w, POSITION_ACTUAL))
        if position is not None and len(position.t) >= 2:
            counts = unwrap_counts(np.array(position.v))
            out.append(Measured("counts", w, np.array(position.t), counts))
    return [m for m in out if np.all(np.isfinite(m.values))]


__all__ = ["decode_cia402_log"]
