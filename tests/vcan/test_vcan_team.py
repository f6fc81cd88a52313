"""A team in one ``omnid run`` on real kernel buses: a robot per vcan, and two on one vcan.

``omnid run --robot a=vcan0 --robot b=vcan1`` (and ``--robot b=vcan0@0x20``): a command on
one robot's IDs moves that robot and never the other (docs/team.md).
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


def test_vcan_team_command_on_vcan0_moves_a_not_b(
    vcan0: str,
    vcan1: str,
    capture: Callable[[str], Candump],
    daemon: Callable[..., Daemon],
) -> None:
    dump0, dump1 = capture(vcan0), capture(vcan1)
    proc = daemon(vcan0, *BASE_ARGS, "--robot", f"a={vcan0}", "--robot", f"b={vcan1}")
    wait_for_feedback(dump0, proc)
    wait_for_feedback(dump1, proc)
    _drive(vcan0, 0, 5.0)
    assert proc.alive(), proc.log_text()
    a = _speeds_rpm(dump0.frames(), 0x181)
    b = [v for i in (0x181, 0x182, 0x183) for v in _speeds_rpm(dump1.frames(), i)]
    assert "team of 2 robot(s)" in proc.log_text()
    assert max(abs(v) for v in a[-20:]) > 500.0, a[-20:]  # a follows its 1000 rpm
    assert len(b) > 100 and all(v == 0.0 for v in b), sorted(set(b))  # b never moved


def test_vcan_team_two_robots_on_one_vcan_by_id_offset(
    vcan0: str, capture: Callable[[str], Candump], daemon: Callable[..., Daemon]
) -> None:
    dump = capture(vcan0)
    proc = daemon(vcan0, *BASE_ARGS, "--robot", f"a={vcan0}", "--robot", f"b={vcan0}@0x20")
    wait_for_feedback(dump, proc)
    _drive(vcan0, 0x20, 5.0)  # robot b's nodes: 0x221..0x223
    assert proc.alive(), proc.log_text()
    frames = dump.frames()
    b = _speeds_rpm(frames, 0x1A1, 0x20)
    a = [v for i in (0x181, 0x182, 0x183) for v in _speeds_rpm(frames, i)]
    assert max(abs(v) for v in b[-20:]) > 500.0, b[-20:]
    assert len(a) > 100 and all(v == 0.0 for v in a), sorted(set(a))


def test_vcan_team_five_robots_a_vcan_each(
    capture: Callable[[str], Candump], daemon: Callable[..., Daemon]
) -> None:
    ifaces = [_require(f"vcan{i}") for i in range(5)]  # scripts/vm-test creates vcan0..vcan4
    dumps = [capture(iface) for iface in ifaces]
    robots = [arg for i, iface in enumerate(ifaces, 1) for arg in ("--robot", f"r{i}={iface}")]
    proc = daemon(ifaces[0], *BASE_ARGS, *robots)
    for dump in dumps:
        wait_for_feedback(dump, proc)
    _drive(ifaces[2], 0, 5.0)  # robot r3 only
    assert proc.alive(), proc.log_text()
    assert "team of 5 robot(s)" in proc.log_text()
    for i, dump in enumerate(dumps):
        speeds = [v for n in (0x181, 0x182, 0x183) for v in _speeds_rpm(dump.frames(), n)]
        if i == 2:
            assert max(abs(v) for v in speeds[-30:]) > 500.0, speeds[-30:]
        else:
            assert len(speeds) > 100 and all(v == 0.0 for v in speeds), (i, sorted(set(speeds)))
