"""The live objects of the position modes and homing (pp, csp, ip, hm) of a node.

Called from :func:`~omnid.nodes.cia402.objects.wire_objects`; the values go to the drive's
:class:`~omnid.nodes.cia402.position.PositionModes` and its :class:`~.homing.Homing`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from omnid.nodes.units import wrap_int32
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.ds402 import mode_bit
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode

if TYPE_CHECKING:
    from omnid.nodes.cia402.objects import WiredNode

#: supported drive modes (bit ``mode - 1``), as the EDS lists them
SUPPORTED_DRIVE_MODES = 0x6502
#: supported homing methods (CiA 402: sub 1..n, one INTEGER8 method each)
SUPPORTED_HOMING_METHODS = 0x60E3


def supported_homing_methods(node: WiredNode) -> set[int]:
    """The methods 0x60E3 lists."""
    st = node.store
    return {st.get_int(SUPPORTED_HOMING_METHODS, s) for s in range(1, st.get_int(0x60E3, 0) + 1)}


def wire_position(node: WiredNode) -> None:
    """Install the readers and writers of the position objects, 0x6060 and 0x6098 checks."""
    st, drive = node.store, node.drive
    pm, homing = drive.position, drive.position.homing
    pm.cycle_s = lambda: st.get_int(0x1006) * 1e-6

    def mode(value: Value) -> None:
        if not mode_bit(int(value)) & st.get_int(SUPPORTED_DRIVE_MODES):
            drive.counts["rejected_op_mode"] += 1
            raise SdoAbort(SdoAbortCode.VALUE_RANGE)
        drive.mode = int(value)

    def method(value: Value) -> None:
        if int(value) not in supported_homing_methods(node):
            drive.counts["rejected_homing_method"] += 1
            raise SdoAbort(SdoAbortCode.VALUE_RANGE)
        homing.method = int(value)

    st.on_write(0x6060, 0, mode)
    st.on_write(0x6098, 0, method)
    st.on_read(0x6062, 0, lambda: wrap_int32(round(pm.gen.pos)))
    st.on_read(0x60FC, 0, lambda: wrap_int32(round(pm.gen.pos)))
    st.on_read(0x6064, 0, lambda: wrap_int32(pm.actual()))
    st.on_read(0x60F4, 0, lambda: wrap_int32(round(pm.gen.pos) - pm.actual()))
    ms = 1e-3
    setters: dict[tuple[int, int], Callable[[Value], None]] = {
        (0x6065, 0): lambda v: setattr(pm, "following_window", int(v)),
        (0x6066, 0): lambda v: setattr(pm, "following_timeout_s", int(v) * ms),
        (0x6067, 0): lambda v: setattr(pm, "window", int(v)),
        (0x6068, 0): lambda v: setattr(pm, "window_time_s", int(v) * ms),
        (0x607A, 0): lambda v: setattr(pm, "target_position", int(v)),
        (0x607C, 0): lambda v: setattr(homing, "offset", int(v)),
        (0x607D, 1): lambda v: setattr(pm, "min_limit", int(v)),
        (0x607D, 2): lambda v: setattr(pm, "max_limit", int(v)),
        (0x6081, 0): lambda v: setattr(pm, "profile_rpm", float(v)),
        (0x6099, 1): lambda v: setattr(homing, "switch_rpm", float(v)),
        (0x6099, 2): lambda v: setattr(homing, "zero_rpm", float(v)),
        (0x609A, 0): lambda v: setattr(homing, "accel_rpm_s", float(v)),
        (0x60C1, 1): lambda v: setattr(pm, "ip_position", int(v)),
        (0x2010, 0): lambda v: setattr(pm, "gain_per_s", float(v)),
    }
    for (index, sub), setter in setters.items():
        st.on_write(index, sub, setter)
