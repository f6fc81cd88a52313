"""Two CiA 402 robots on one channel, driven by a ``canopen`` master in lockstep.

Robot a has node IDs 1-3, robot b 4-6, both on one python-can ``virtual`` channel. The master
(tests/cia402/canopen_master.py) knows only b's drives: it brings them to operation enabled in
profile velocity and then runs the communication cycle itself, one SYNC at a time (each is
0x1006 = 1 ms of robot time), so what the daemon's ground truth shows is deterministic.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import pytest

from tests.team.team_harness import TeamRun, cia402_pair_config

canopen = pytest.importorskip("canopen")

from omnid.protocol import CanFrame  # noqa: E402
from omnid.protocol.canopen.cobid import NmtState  # noqa: E402
from omnid.protocol.canopen.ds402 import DriveState  # noqa: E402
from tests.cia402.canopen_master import CYCLE_TIMEOUT_S, RADPS_TO_RPM, Master  # noqa: E402

A_IDS = (1, 2, 3)
B_IDS = (4, 5, 6)
#: robot b's target velocities 0x60FF, rpm at the motor shaft (node 4 by SDO, 5 and 6 by RPDO1)
TARGET_RPM = (600, -400, 300)
#: CiA 402 statusword masks: state bits of switch on disabled, and of the other states
SOD_MASK, STATE_MASK = 0x004F, 0x006F


@dataclass
class Team:
    """The running team, the master of b's drives, and the channel they share."""

    run: TeamRun
    master: Master
    bus: str
    #: robot a's CiA 402 states before the master did anything
    a_initial: dict[int, DriveState]


def drive_states(run: TeamRun, index: int) -> dict[int, DriveState]:
    """Robot ``index``'s CiA 402 state per wheel (1..3), from the daemon."""
    return run.call(lambda: run.daemon.slots[index].bank.drive_states())  # type: ignore[union-attr]


def nmt_states(run: TeamRun, index: int) -> dict[int, NmtState]:
    """Robot ``index``'s NMT state per node ID, from the daemon."""
    return run.call(
        lambda: {n.node_id: n.nmt for n in run.daemon.slots[index].bank.nodes.values()}  # type: ignore[union-attr]
    )


def frames(run: TeamRun, bus: str) -> list[can.Message]:
    """Every frame on ``bus`` since the last call (the daemon's loop is flushed first)."""
    run.call(lambda: None)
    return run.received(bus)


def rx_frames(run: TeamRun) -> int:
    """Frames the daemon has taken off its buses so far."""
    return int(run.call(lambda: run.daemon.counters.get("rx_frames")))  # type: ignore[union-attr]


def sdo_upload(run: TeamRun, bus: str, node_id: int, index: int, sub: int) -> list[can.Message]:
    """Every SDO server answer (0x580-0x5FF) to an expedited upload request to ``node_id``."""
    frames(run, bus)
    before = rx_frames(run)
    request = bytes([0x40, index & 0xFF, index >> 8, sub, 0, 0, 0, 0])
    run.send(bus, CanFrame(0x600 + node_id, request))
    # the daemon answers in the callback that takes the request: once taken, every answer is out
    deadline = time.monotonic() + 5
    while rx_frames(run) <= before:
        assert time.monotonic() < deadline, "the daemon did not take the SDO request"
        time.sleep(0.005)
    return [m for m in frames(run, bus) if 0x580 <= m.arbitration_id <= 0x5FF]


def upload_int(run: TeamRun, bus: str, node_id: int, index: int, sub: int = 0) -> int:
    """An expedited upload's value from the one answer, which must come from 0x580 + node."""
    answers = sdo_upload(run, bus, node_id, index, sub)
    assert [m.arbitration_id for m in answers] == [0x580 + node_id], answers
    data = bytes(answers[0].data)
    assert data[0] & 0xE3 == 0x43 and data[1:4] == bytes([index & 0xFF, index >> 8, sub]), data
    return int.from_bytes(data[4:8], "little")


def step_counting(master: Master, cycles: int, tpdos: int) -> None:
    """``cycles`` SYNCs, each waiting for ``tpdos`` of the master's drives' TPDOs."""
    for _ in range(cycles):
        target = master.cycle_tpdos.count + tpdos
        master.network.sync.transmit()
        if not master.cycle_tpdos.wait_beyond(target, CYCLE_TIMEOUT_S):
            raise TimeoutError(f"{tpdos} TPDOs of a SYNC did not arrive")


@pytest.fixture
def team(tmp_path: Path, new_channel: Callable[[], str]) -> Iterator[Team]:
    """Robots a (1-3) and b (4-6) on one channel; b's drives operation enabled, SYNC stepped."""
    bus = new_channel()
    config = cia402_pair_config(tmp_path, bus)
    with TeamRun(config) as run:
        a_initial = drive_states(run, 0)
        master = Master({"interface": "virtual", "channel": bus}, node_ids=B_IDS)
        try:
            master.enable("PROFILED VELOCITY")  # NMT start 4-6, SYNC producer, 402 machine
            master.start_stepping(cycle_us=1000)  # from here on: one SYNC per master.step
            frames(run, bus)
            yield Team(run, master, bus, a_initial)
        finally:
            master.close()


def test_team_cia402_master_drives_b_and_never_moves_a(team: Team) -> None:
    run, master, bus = team.run, team.master, team.bus
    assert team.a_initial == dict.fromkeys((1, 2, 3), DriveState.SWITCH_ON_DISABLED)
    assert drive_states(run, 1) == dict.fromkeys((1, 2, 3), DriveState.OPERATION_ENABLED)
    assert all(n.op_mode == "PROFILED VELOCITY" for n in master.nodes)
    node4, *by_rpdo = master.nodes
    node4.sdo[0x60FF].raw = TARGET_RPM[0]  # target velocity by SDO ...
    for node, rpm in zip(by_rpdo, TARGET_RPM[1:], strict=True):  # ... and by RPDO1
        node.rpdo[1]["Controlword"].raw = 0x000F
        node.rpdo[1]["Target velocity"].raw = rpm
        node.rpdo[1].transmit()
    master.step(1000)  # 1 s of robot time: the ramp takes 60 ms, the robot settles within 1 s
    a, b = run.truth(0), run.truth(1)
    heard = frames(run, bus)
    counters = run.call(run.daemon.snapshot)  # type: ignore[union-attr]
    # b's wheels turn at the commanded motor shaft speeds (0x60FF in rpm: 0x60A9 = 0x00B44700)
    for wheel, rpm in enumerate(TARGET_RPM):
        assert b["motor_radps"][wheel] * RADPS_TO_RPM == pytest.approx(rpm, rel=0.03), b
    # the master's own view: TPDO1's velocity actual value 0x606C (rpm, in steps of 30 rpm,
    # one encoder count per 1 ms cycle) and the statusword
    for node, rpm in zip(master.nodes, TARGET_RPM, strict=True):
        assert int(node.tpdo[1]["Velocity actual value"].raw) == pytest.approx(rpm, abs=31)
        assert int(node.tpdo[1]["Statusword"].raw) & STATE_MASK == 0x27
    assert (b["x_m"], b["y_m"]) != (0.0, 0.0)
    # a did not move, and its drives stay where the boot left them
    assert a["motor_radps"] == [0.0, 0.0, 0.0]
    assert (a["x_m"], a["y_m"], a["heading_rad"]) == (0.0, 0.0, 0.0)
    assert drive_states(run, 0) == team.a_initial
    assert nmt_states(run, 0) == dict.fromkeys(A_IDS, NmtState.PRE_OPERATIONAL)
    # one TPDO1 and TPDO2 per SYNC from each of b's drives, none from a's (pre-operational)
    ids = Counter(m.arbitration_id for m in heard)
    for n in B_IDS:
        assert ids[0x180 + n] == ids[0x280 + n] == 1000, n
    for n in A_IDS:
        assert ids[0x180 + n] == ids[0x280 + n] == 0, n
    # heartbeats every 100 ms: a's pre-operational (0x7F), b's operational (0x05)
    beats = {(m.arbitration_id, bytes(m.data)) for m in heard if m.arbitration_id >> 7 == 0xE}
    want = {(0x700 + n, b"\x7f") for n in A_IDS} | {(0x700 + n, b"\x05") for n in B_IDS}
    assert beats == want
    for n in (*A_IDS, *B_IDS):
        assert ids[0x700 + n] == 10, n
    assert counters["b.node.rx_rpdo"] > 0 and counters.get("a.node.rx_rpdo", 0) == 0
    assert counters.get("a.node.rx_sdo", 0) == 0


def test_team_cia402_sdo_answers_come_from_the_addressed_node(team: Team) -> None:
    run, bus = team.run, team.bus
    for n in A_IDS:  # robot a: switch on disabled (0x0040), as booted
        assert upload_int(run, bus, n, 0x6041) & SOD_MASK == 0x40, n
        assert upload_int(run, bus, n, 0x1018, 4) == n  # serial number = node ID
    for n in B_IDS:  # robot b: operation enabled (0x0027), the master's doing
        assert upload_int(run, bus, n, 0x6041) & STATE_MASK == 0x27, n
        assert upload_int(run, bus, n, 0x1018, 4) == n
    assert upload_int(run, bus, 1, 0x6061) == 3  # modes of operation display: the default
    # a node ID neither robot has: nobody answers
    assert sdo_upload(run, bus, 7, 0x6041, 0) == []
    assert drive_states(run, 0) == team.a_initial
    counters = run.call(run.daemon.snapshot)  # type: ignore[union-attr]
    assert counters["a.node.rx_sdo"] == 7 and counters["b.node.rx_sdo"] >= 6


def test_team_cia402_nmt_stop_of_node_5_stops_only_node_5(team: Team) -> None:
    run, master, bus = team.run, team.master, team.bus
    master.set_rpm([500.0, 500.0, 500.0])
    master.step(100)
    frames(run, bus)  # what came before the stop
    master.nodes[1].nmt.state = "STOPPED"  # NMT 000#02 05
    step_counting(master, 300, tpdos=4)  # TPDO1 and TPDO2 of nodes 4 and 6 only
    heard = frames(run, bus)
    b = run.truth(1)
    ids = Counter(m.arbitration_id for m in heard)
    assert ids[0x185] == ids[0x285] == 0
    for n in (4, 6):
        assert ids[0x180 + n] == ids[0x280 + n] == 300, n
    # node 5 still sends its heartbeat, now stopped (0x04); the others are as they were
    beats = {(m.arbitration_id, bytes(m.data)) for m in heard if m.arbitration_id >> 7 == 0xE}
    assert beats == {
        *((0x700 + n, b"\x7f") for n in A_IDS),
        (0x704, b"\x05"),
        (0x705, b"\x04"),
        (0x706, b"\x05"),
    }
    assert nmt_states(run, 1) == {
        4: NmtState.OPERATIONAL,
        5: NmtState.STOPPED,
        6: NmtState.OPERATIONAL,
    }
    assert nmt_states(run, 0) == dict.fromkeys(A_IDS, NmtState.PRE_OPERATIONAL)
    # stopped switches node 5's power stage off; 4 and 6 keep driving
    assert drive_states(run, 1) == {
        1: DriveState.OPERATION_ENABLED,
        2: DriveState.SWITCH_ON_DISABLED,
        3: DriveState.OPERATION_ENABLED,
    }
    assert drive_states(run, 0) == team.a_initial
    assert b["motor_radps"][0] * RADPS_TO_RPM == pytest.approx(500.0, abs=25.0), b
    assert b["motor_radps"][2] * RADPS_TO_RPM == pytest.approx(500.0, abs=25.0), b
    # a stopped node answers NMT only: no SDO answer
    assert sdo_upload(run, bus, 5, 0x6041, 0) == []
