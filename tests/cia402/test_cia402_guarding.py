"""Node guarding, life guarding and error behaviour 0x1029 / 0x6007: byte tables from CiA 301.

The guard answer (CiA 301 7.2.8.3.1): one byte, bit 7 the toggle bit (0 in the first answer after
a reset communication, then alternating), bits 0..6 the NMT state: 4 stopped, 5 operational,
127 pre-operational.
"""

from __future__ import annotations

from omnid.protocol.canopen.ds402 import DriveState
from tests.cia402.cia402_rig import Rig, h

HEARTBEAT_OFF = "2B 17 10 00 00 00 00 00"  # 0x1017 = 0
GUARD_100_MS = "2B 0C 10 00 64 00 00 00"  # 0x100C = 100 ms
FACTOR_3 = "2F 0D 10 00 03 00 00 00"  # 0x100D = 3: life time 300 ms
LIFE_GUARD_EMCY = h("30 81 11 00 00 00 00 00")  # 0x8130, register generic | communication
DOWNLOAD_OK = "60 {lo} {hi} {sub} 00 00 00 00"


def ok(index: int, sub: int = 0) -> bytes:
    return h(DOWNLOAD_OK.format(lo=f"{index & 0xFF:02X}", hi=f"{index >> 8:02X}", sub=f"{sub:02X}"))


def guard(rig: Rig, node_id: int = 1) -> list[tuple[int, bytes]]:
    return rig.send(0x700 + node_id, b"", is_remote=True)


def test_guard_answers_toggle_and_carry_the_nmt_state(rig: Rig) -> None:
    assert rig.sdo(1, HEARTBEAT_OFF) == ok(0x1017)
    assert guard(rig) == [(0x701, h("7F"))]  # toggle 0, pre-operational
    assert guard(rig) == [(0x701, h("FF"))]  # toggle 1
    rig.start()
    assert guard(rig) == [(0x701, h("05"))]  # toggle 0, operational
    assert guard(rig) == [(0x701, h("85"))]
    assert rig.send(0x000, "02 01") == []
    assert guard(rig) == [(0x701, h("04"))]  # stopped still answers guarding
    assert rig.send(0x000, "82 01") == [(0x701, h("00"))]  # reset communication: toggle 0
    assert rig.sdo(1, HEARTBEAT_OFF) == ok(0x1017)
    assert guard(rig) == [(0x701, h("7F"))]
    assert rig.bank.counters["guard_without_life_time"] == 6  # guarded, no guard time: counted


def test_heartbeat_and_guarding_are_exclusive_the_heartbeat_wins(rig: Rig) -> None:
    assert guard(rig) == []  # 0x1017 = 100 ms (EDS default): guard RTRs are not answered
    assert rig.bank.counters["guard_ignored_heartbeat"] == 1
    assert guard(rig, 2) == []


def test_life_guard_event_after_guard_time_times_factor(rig: Rig) -> None:
    for req in (HEARTBEAT_OFF, GUARD_100_MS, FACTOR_3):
        rig.sdo(1, req)
    rig.start()
    assert all(i != 0x081 for i, _ in rig.run(1.0))  # life guarding waits for an RTR
    assert guard(rig) == [(0x701, h("05"))]
    sent = rig.run(0.3)
    assert (0x081, LIFE_GUARD_EMCY) not in sent  # 300 ms exactly: still alive
    sent = rig.run(0.002)
    assert (0x081, LIFE_GUARD_EMCY) in sent
    # 0x1029 sub 1 = 0 (EDS default): operational -> pre-operational
    assert guard(rig) == [(0x701, h("FF"))]
    # 0x6007 = 1 (fault signal): the drive is in fault (statusword bit 3)
    assert rig.sdo(1, "40 41 60 00 00 00 00 00")[4] & 0x08
    assert rig.bank.counters["life_guard_events"] == 1
    assert rig.bank.drain_events()  # the fault and the NMT change are events


def test_life_guarding_off_with_factor_0(rig: Rig) -> None:
    for req in (HEARTBEAT_OFF, GUARD_100_MS):
        rig.sdo(1, req)
    assert guard(rig) == [(0x701, h("7F"))]
    assert all(i != 0x081 for i, _ in rig.run(1.0))
    assert "life_guard_events" not in rig.bank.counters


def _consume_heartbeat_of_0x7f(rig: Rig, behaviour: int, option: int) -> list[tuple[int, bytes]]:
    rig.sdo(1, "23 16 10 01 32 00 7F 00")  # heartbeat of node 0x7F, 50 ms
    assert rig.sdo(1, f"2F 29 10 01 {behaviour:02X} 00 00 00") == ok(0x1029, 1)
    assert rig.sdo(1, f"2B 07 60 00 {option:02X} 00 00 00") == ok(0x6007)
    rig.start()
    for cw in ("06", "07", "0F"):
        rig.send(0x201, f"{cw} 00 00 00 00 00")
    assert rig.bank.drive_states()[1] is DriveState.OPERATION_ENABLED
    rig.send(0x77F, "05")
    return rig.run(0.1)


def heartbeats(frames: list[tuple[int, bytes]]) -> list[bytes]:
    return [d for i, d in frames if i == 0x701]


def test_error_behaviour_stopped_sends_the_emcy_first() -> None:
    rig = Rig()
    rig.boot()
    sent = _consume_heartbeat_of_0x7f(rig, behaviour=2, option=0)
    assert (0x081, LIFE_GUARD_EMCY) in sent
    assert heartbeats(rig.run(0.1)) == [h("04")]  # stopped
    # 0x6007 = 0: no action of its own; NMT stopped switches the power stage off
    assert rig.bank.drive_states()[1] is DriveState.SWITCH_ON_DISABLED


def test_error_behaviour_no_change_keeps_operational() -> None:
    rig = Rig()
    rig.boot()
    sent = _consume_heartbeat_of_0x7f(rig, behaviour=1, option=2)
    assert (0x081, LIFE_GUARD_EMCY) in sent
    assert heartbeats(rig.run(0.1)) == [h("05")]
    assert rig.bank.drive_states()[1] is DriveState.SWITCH_ON_DISABLED  # 0x6007 = 2
    # the heartbeat comes back: the error resets (EMCY 0x0000), the drive did not fault
    assert (0x081, h("00 00 00 00 00 00 00 00")) in rig.send(0x77F, "05")


def test_error_behaviour_pre_operational_and_quick_stop() -> None:
    rig = Rig()
    rig.boot()
    _consume_heartbeat_of_0x7f(rig, behaviour=0, option=3)
    assert heartbeats(rig.run(0.1)) == [h("7F")]
    # 0x6007 = 3: quick stop (at rest the ramp ends at once: switch on disabled)
    changes = [e.detail for e in rig.bank.drain_events() if e.node == 1 and e.kind == "state"]
    assert any("-> quick stop active (heartbeat of node 127 lost)" in c for c in changes), changes
    assert rig.bank.drive_states()[2] is DriveState.SWITCH_ON_DISABLED  # others: untouched


def test_error_behaviour_out_of_range_is_refused(rig: Rig) -> None:
    assert rig.sdo(1, "2F 29 10 01 03 00 00 00") == h("80 29 10 01 31 00 09 06")  # too high
    assert rig.sdo(1, "2B 07 60 00 04 00 00 00") == h("80 07 60 00 31 00 09 06")
