"""A team in one ``omnid run`` on real kernel buses: a robot per vcan, and two on one vcan.

``omnid run --robot r1=vcan0 ... --robot r5=vcan4 --robot o=vcan0@0x20``: a command on one
robot's IDs moves that robot and never another (docs/team.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import pytest

from omnid.protocol import CanFrame, Feedback, Protocol
from omnid.protocol.files import default_dbc_text
from tests.vcan.conftest import BASE_ARGS, _require, wait_for_feedback
from tests.vcan.vcan_harness import Candump, Daemon, LoggedFrame, cansend, command

pytestmark = pytest.mark.vcan


def _speeds_rpm(frames: list[LoggedFrame], can_id: int, offset: int = 0) -> list[float]:
    """ActualSpeed of every feedback frame ``can_id`` (omnid.dbc with IDs + ``offset``)."""
    proto = Protocol.from_dbc_text(default_dbc_text(), None, offset)
    out = []
    for f in frames:
        if f.can_id == can_id:
            decoded = proto.decode(CanFrame(f.can_id, f.data))
            assert isinstance(decoded, Feedback), decoded
            out.append(decoded.actual_speed_rpm)
    return out


def _drive(iface: str, base_id_offset: int, seconds_wall: float) -> None:
    """Speed commands (1000 rpm) to the three nodes at ``0x201 + offset`` for a while."""
    end, counter = time.monotonic() + seconds_wall, 0
    while time.monotonic() < end:
        for node in (1, 2, 3):
            frame = command(node, 1000.0, 1, counter)
            can_id, _, data = frame.partition("#")
            cansend(iface, f"{int(can_id, 16) + base_id_offset:03X}#{data}")
        counter += 1
        time.sleep(0.2)  # the command timeout is 100 ms simulated: 1 s wall at x0.1


def test_vcan_team_of_six_on_five_vcans_each_robot_obeys_its_own_ids_only(
    capture: Callable[[str], Candump], daemon: Callable[..., Daemon]
) -> None:
    """One ``omnid run`` with a robot on each of vcan0..vcan4 and a sixth on vcan0 by ID offset
    (a start costs about a minute in the emulated VM, so one team covers both layouts)."""
    ifaces = [_require(f"vcan{i}") for i in range(5)]  # scripts/vm-test creates vcan0..vcan4
    dumps = [capture(iface) for iface in ifaces]
    robots = [arg for i, iface in enumerate(ifaces, 1) for arg in ("--robot", f"r{i}={iface}")]
    proc = daemon(ifaces[0], *BASE_ARGS, *robots, "--robot", f"o={ifaces[0]}@0x20")
    for dump in dumps:
        wait_for_feedback(dump, proc)
    assert "team of 6 robot(s)" in proc.log_text()

    def speeds(i: int, offset: int = 0) -> list[float]:
        frames = dumps[i].frames()
        return [v for n in (0x181, 0x182, 0x183) for v in _speeds_rpm(frames, n + offset, offset)]

    # robot o, on vcan0 at 0x221..0x223: o moves; r1, its neighbour on vcan0, does not
    _drive(ifaces[0], 0x20, 5.0)
    assert proc.alive(), proc.log_text()
    o = _speeds_rpm(dumps[0].frames(), 0x1A1, 0x20)
    assert max(abs(v) for v in o[-20:]) > 500.0, o[-20:]
    r1 = speeds(0)
    assert len(r1) > 100 and all(v == 0.0 for v in r1), sorted(set(r1))
    # robot r3 on vcan2: r3 moves; no other robot on any vcan does
    _drive(ifaces[2], 0, 5.0)
    assert proc.alive(), proc.log_text()
    for i in range(5):
        got = speeds(i)
        if i == 2:
            assert max(abs(v) for v in got[-30:]) > 500.0, got[-30:]
        else:
            assert len(got) > 100 and all(v == 0.0 for v in got), (i, sorted(set(got)))
