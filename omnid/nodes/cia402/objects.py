"""The live objects of a node: which entries read the physics or act on a write.

Everything not wired here is a plain stored value of the EDS (communication parameters,
windows, ...); the producer heartbeat time 0x1017 is the node's own, as it schedules the
beat. Writers run after the store's length and range checks and may refuse a value with
:class:`~omnid.protocol.canopen.sdo.SdoAbort`.
"""

from __future__ import annotations

from typing import Protocol

from omnid.nodes.cia402.drive import Drive
from omnid.nodes.cia402.emergency import Errors
from omnid.nodes.cia402.position_objects import wire_position
from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.cia402.torque import wire_torque
from omnid.nodes.drive_view import DriveView
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.ds402 import QUICK_STOP_OPTIONS
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode

#: 0x1010 / 0x1011 signatures: "save" and "load" in ASCII, little-endian
SAVE_SIGNATURE = 0x65766173
LOAD_SIGNATURE = 0x64616F6C


def _int(value: Value) -> int:
    return int(value)


def _float(value: Value) -> float:
    return float(value)


class WiredNode(Protocol):
    """What the live objects read and call of a node (a :class:`~.node.Cia402Node`)."""

    store: ObjectStore
    errors: Errors
    drive: Drive
    view: DriveView
    wheel: int

    def bump_comm(self) -> None: ...
    def persist(self) -> None: ...
    def fault_cleared(self) -> bool: ...
    def velocity_rpm(self) -> int: ...


def wire_objects(node: WiredNode) -> None:
    """Install the readers and writers of ``node``'s live objects."""
    _communication(node)
    _manufacturer(node)
    _drive(node)


def _communication(node: WiredNode) -> None:
    st, errors = node.store, node.errors
    st.on_read(0x1001, 0, lambda: errors.register)
    st.on_read(0x1003, 0, lambda: len(errors.history))

    def clear_history(value: Value) -> None:
        if _int(value) != 0:
            raise SdoAbort(SdoAbortCode.VALUE_RANGE)
        errors.clear_history()

    st.on_write(0x1003, 0, clear_history)
    for sub in range(1, 9):
        st.on_read(0x1003, sub, lambda sub=sub: errors.history_entry(sub))  # type: ignore[misc]

    def sync_cob(value: Value) -> None:
        if _int(value) & 0x6000_0000:  # we do not produce SYNC; no 29-bit IDs
            raise SdoAbort(SdoAbortCode.VALUE_RANGE)
        node.bump_comm()

    st.on_write(0x1005, 0, sync_cob)
    st.on_write(0x1014, 0, reject_29_bit)

    def store(value: Value) -> None:
        if _int(value) != SAVE_SIGNATURE:
            raise SdoAbort(SdoAbortCode.CANNOT_STORE)
        st.save(k for k, e in st.od.entries.items() if e.access.writable)
        node.persist()

    def restore(value: Value) -> None:
        if _int(value) != LOAD_SIGNATURE:
            raise SdoAbort(SdoAbortCode.CANNOT_STORE)
        st.saved.clear()
        node.persist()

    st.on_write(0x1010, 1, store)
    st.on_read(0x1010, 1, lambda: 1)  # saves on command
    st.on_write(0x1011, 1, restore)
    st.on_read(0x1011, 1, lambda: 1)
    st.on_write(0x1016, 1, lambda value: node.bump_comm())


def reject_29_bit(value: Value) -> None:
    """Abort 0x06090030 for a COB-ID with bit 29 (no 29-bit IDs)."""
    if _int(value) & 0x2000_0000:
        raise SdoAbort(SdoAbortCode.VALUE_RANGE)


def _manufacturer(node: WiredNode) -> None:
    st, view, w = node.store, node.view, node.wheel
    for sub, name in ((1, "kp"), (2, "ki"), (3, "kd")):
        st.on_read(0x2000, sub, lambda name=name: view.gain(w, name))  # type: ignore[misc]
        st.on_write(
            0x2000,
            sub,
            lambda value, name=name: view.set_gain(w, name, _float(value)),  # type: ignore[misc]
        )
    st.on_read(0x2001, 0, lambda: view.current_limit_a(w))
    st.on_write(0x2001, 0, lambda value: view.set_current_limit_a(w, _float(value)))
    st.on_read(0x2002, 0, view.temperature_limit_c)
    st.on_read(0x2003, 0, lambda: view.temperature_c(w))
    st.on_read(0x2004, 0, lambda: round(view.current_a(w) * 1e3))


def _drive(node: WiredNode) -> None:
    st, view, w, drive = node.store, node.view, node.wheel, node.drive

    st.on_write(0x6040, 0, lambda v: drive.write_controlword(_int(v), node.fault_cleared))
    st.on_read(0x6040, 0, lambda: drive.controlword)
    st.on_read(0x6041, 0, drive.statusword)
    st.on_read(0x603F, 0, lambda: node.errors.error_code)

    def quick_stop_option(value: Value) -> None:
        if _int(value) not in QUICK_STOP_OPTIONS:
            raise SdoAbort(SdoAbortCode.VALUE_RANGE)
        drive.quick_stop_option = _int(value)

    st.on_write(0x605A, 0, quick_stop_option)

    st.on_read(0x6061, 0, lambda: drive.mode)
    wire_position(node)  # 0x6060 (checked against 0x6502), 0x6064, pp/csp/ip/hm objects
    st.on_read(0x606B, 0, lambda: round(drive.demand_rpm))
    st.on_read(0x606C, 0, node.velocity_rpm)
    setters = {
        0x606D: lambda v: setattr(drive, "window_rpm", _int(v)),
        0x606E: lambda v: setattr(drive, "window_time_s", _int(v) * 1e-3),
        0x606F: lambda v: setattr(drive, "threshold_rpm", _int(v)),
        0x6070: lambda v: setattr(drive, "threshold_time_s", _int(v) * 1e-3),
        0x607F: lambda v: setattr(drive, "max_profile_rpm", float(_int(v))),
        0x6083: lambda v: setattr(drive, "profile_accel", float(_int(v))),
        0x6084: lambda v: setattr(drive, "profile_decel", float(_int(v))),
        0x6085: lambda v: setattr(drive, "quick_stop_decel", float(_int(v))),
        0x60FF: lambda v: setattr(drive, "target_rpm", _int(v)),
    }
    for index, setter in setters.items():
        st.on_write(index, 0, setter)

    def per_mille(amps: float) -> int:
        return round(amps * 1e6 / max(st.get_int(0x6075), 1))

    st.on_read(0x6078, 0, lambda: per_mille(view.current_a(w)))
    st.on_read(0x6077, 0, lambda: round(drive.torque.actual_permille()))
    st.on_read(0x6079, 0, lambda: round(view.supply_voltage_v() * 1e3))
    wire_torque(st, drive.torque, lambda: drive.mode)
