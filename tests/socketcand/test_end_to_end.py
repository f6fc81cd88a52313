"""python-can's socketcand client against omnid: feedback, status, heartbeats, driving, requests."""

from __future__ import annotations

import struct

from omnid.physics import RobotParams
from tests.daemon.daemon_harness import command, feedback, request
from tests.socketcand.socketcand_harness import (
    FEEDBACK_IDS,
    HEARTBEAT_IDS,
    STATUS_IDS,
    collect,
    served,
    wait_for_id,
)


def test_client_receives_feedback_status_heartbeats(channel: str) -> None:
    with served(channel) as s, s.client() as bus:
        msgs = collect(bus, 1.0)
    ids = {m.arbitration_id for m in msgs}
    assert set(FEEDBACK_IDS) | set(STATUS_IDS) | set(HEARTBEAT_IDS) <= ids
    fb1 = [m for m in msgs if m.arbitration_id == 0x181]
    assert 800 <= len(fb1) <= 1100  # 1 ms feedback period (the first 0.2 s wait, not lost)
    assert all(len(m.data) == 8 and not m.is_extended_id for m in fb1)
    stamps = [m.timestamp for m in fb1]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] > 0.5


def test_client_drives_node_1(channel: str) -> None:
    with served(channel) as s, s.client() as bus:
        for counter in range(40):  # 2 s of commands every 50 ms
            bus.send(command(1, 1000.0, counter=counter))
            msgs = collect(bus, 0.05)
        speeds = [feedback(m)[1] for m in msgs if m.arbitration_id == 0x181]
    assert len(speeds) >= 30 and abs(sum(speeds) / len(speeds) - 1000) < 50
    assert s.counters()["frames_from_clients"] == 40
    # the server's counters are the daemon's too (exit log, omnid query counters)
    assert s.daemon.counters["socketcand.frames_from_clients"] == 40


def test_client_reads_a_parameter(channel: str) -> None:
    with served(channel) as s, s.client() as bus:
        bus.send(request(2, 0x40, 0x01))
        msg = wait_for_id(bus, 0x582)
    op, index, _, value = struct.unpack("<BBhf", bytes(msg.data))
    assert (op, index) == (0x43, 0x01)
    assert abs(value - RobotParams().controller.kp) < 1e-6 * max(1.0, RobotParams().controller.kp)
