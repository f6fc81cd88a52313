"""Byte-for-byte tables: frames in and out at given times, real physics and real protocol.

Bytes are written by hand from the issue's layout (little-endian; float32 values from IEEE 754).
The rig runs the firmware with feedback and status every 50 ms and the heartbeat every 100 ms.
"""

from __future__ import annotations

import pytest

from omnid.nodes import NodeState
from omnid.nodes.dbc import node as node_module
from omnid.physics import MODE_BRAKE, MODE_FREE, MODE_SPEED
from omnid.protocol import Mode
from tests.nodes.nodes_rig import RX, STATUS_REST, TX, Rig, with_firmware

H = bytes.fromhex
ZERO8 = bytes(8)
NODE1 = (0x181, 0x201, 0x281, 0x581, 0x601, 0x701)


def test_boot_heartbeats_then_disabled_on_schedule() -> None:
    rig = Rig()
    rig.boot()
    rig.run_until(0.1)
    assert rig.transcript(NODE1) == [
        (0.0, TX, 0x701, H("00")),  # boot heartbeat, state BOOT
        (0.05, TX, 0x181, ZERO8),  # Feedback at rest: 0 counts, 0 rpm, 0 mA
        (0.05, TX, 0x281, STATUS_REST),  # DISABLED, 0 V, 24.000 V supply, 25 degC
        (0.1, TX, 0x181, ZERO8),
        (0.1, TX, 0x281, STATUS_REST),
        (0.1, TX, 0x701, H("01")),  # DISABLED
    ]
    assert [r for r in rig.log if r[0] == 0.0] == [
        (0.0, TX, 0x701, H("00")),
        (0.0, TX, 0x702, H("00")),
        (0.0, TX, 0x703, H("00")),
    ]
    assert rig.bank.states() == {
        1: NodeState.DISABLED,
        2: NodeState.DISABLED,
        3: NodeState.DISABLED,
    }


def test_nothing_before_boot() -> None:
    rig = Rig()
    assert rig.send(0.0, 0x601, H("40 01 00 00 00 00 00 00")) == []
    rig.run_until(0.2)
    assert rig.log == [(0.0, RX, 0x601, H("40 01 00 00 00 00 00 00"))]
    assert rig.bank.counters["rx_before_boot"] == 1


def test_mode_1_enables_and_mode_0_disables(rig: Rig) -> None:
    table = [
        (0.01, RX, 0x201, H("00 00 00 00 01 00 00 00")),  # 0 rpm, mode 1, counter 0
        (0.05, TX, 0x281, H("02 00 00 00 c0 5d 19 00")),  # ENABLED
        (0.06, RX, 0x201, H("00 00 00 00 01 01 00 00")),  # counter 1
        (0.07, RX, 0x201, H("00 00 00 00 00 02 00 00")),  # mode 0, counter 2
        (0.1, TX, 0x281, H("01 00 00 00 c0 5d 19 02")),  # DISABLED, last counter 2
        (0.1, TX, 0x701, H("01")),
    ]
    rig.play(table)
    assert rig.transcript([0x201, 0x281, 0x701], since_s=0.01) == table
    kinds = [(e.node, e.kind, e.detail.split(":")[0]) for e in rig.bank.drain_events()]
    assert (1, "state", "DISABLED -> ENABLED") in kinds
    assert (1, "state", "ENABLED -> DISABLED") in kinds


def test_brake_enables_and_shorts_the_motor(rig: Rig) -> None:
    rig.send(0.01, 0x202, H("00 00 00 00 02 00 00 00"))  # node 2: mode 2 brake
    rig.run_until(0.05)
    assert rig.frames(0x282)[-1] == (0.05, H("02 00 00 00 c0 5d 19 00"))
    assert int(rig.robots.mode[0, 1]) == 2
    assert int(rig.robots.mode[0, 0]) == 0


def test_command_timeout_disables_and_flags_until_next_command(rig: Rig) -> None:
    table = [
        (0.01, RX, 0x201, H("00 00 00 00 01 00 00 00")),
        (0.05, TX, 0x281, H("02 00 00 00 c0 5d 19 00")),
        (0.1, TX, 0x281, H("02 00 00 00 c0 5d 19 00")),  # 90 ms after the command: enabled
        (0.1, TX, 0x701, H("02")),
        (0.15, TX, 0x281, H("01 02 00 00 c0 5d 19 00")),  # timed out at 0.111: flag 1
        (0.16, RX, 0x201, H("00 00 00 00 00 01 00 00")),  # a valid command clears the flag
        (0.2, TX, 0x281, H("01 00 00 00 c0 5d 19 01")),
        (0.2, TX, 0x701, H("01")),
    ]
    rig.play(table)
    assert rig.transcript([0x201, 0x281, 0x701], since_s=0.01) == table
    assert rig.bank.counters["timeouts"] == 1
    events = [e for e in rig.bank.drain_events() if "timeout" in e.detail]
    assert [(round(e.t_s, 6), e.node) for e in events] == [(0.111, 1)]


def test_timeout_boundary_is_strictly_more_than_the_timeout(rig: Rig) -> None:
    rig.send(0.01, 0x201, H("00 00 00 00 01 00 00 00"))
    rig.run_until(0.11)  # exactly 100 ms later: still enabled
    assert rig.bank.states()[1] is NodeState.ENABLED
    rig.run_until(0.111)
    assert rig.bank.states()[1] is NodeState.DISABLED


def test_parameter_read_and_write_float32(rig: Rig) -> None:
    table = [
        (0.01, RX, 0x601, H("40 01 00 00 00 00 00 00")),  # read kp
        (0.01, TX, 0x581, H("43 01 00 00 cd cc 4c 3d")),  # 0.05
        (0.011, RX, 0x601, H("40 02 00 00 00 00 00 00")),  # read ki
        (0.011, TX, 0x581, H("43 02 00 00 00 00 c0 3f")),  # 1.5
        (0.012, RX, 0x601, H("40 03 00 00 00 00 00 00")),  # read kd
        (0.012, TX, 0x581, H("43 03 00 00 00 00 00 00")),  # 0.0
        (0.013, RX, 0x601, H("40 04 00 00 00 00 00 00")),  # read current limit
        (0.013, TX, 0x581, H("43 04 00 00 00 00 20 41")),  # 10.0 A
        (0.014, RX, 0x601, H("40 05 00 00 00 00 00 00")),  # read command timeout
        (0.014, TX, 0x581, H("43 05 00 00 cd cc cc 3d")),  # 0.1 s
        (0.015, RX, 0x601, H("40 06 00 00 00 00 00 00")),  # read feedback period
        (0.015, TX, 0x581, H("43 06 00 00 cd cc 4c 3d")),  # 0.05 s (rig setting)
        (0.016, RX, 0x601, H("40 07 00 00 00 00 00 00")),  # read status period
        (0.016, TX, 0x581, H("43 07 00 00 cd cc 4c 3d")),  # 0.05 s
        (0.02, RX, 0x601, H("23 01 00 00 00 00 80 3e")),  # write kp = 0.25
        (0.02, TX, 0x581, H("60 01 00 00 00 00 80 3e")),
        (0.021, RX, 0x601, H("40 01 00 00 00 00 00 00")),
        (0.021, TX, 0x581, H("43 01 00 00 00 00 80 3e")),
        (0.022, RX, 0x601, H("23 04 00 00 00 00 a0 40")),  # current limit = 5 A
        (0.022, TX, 0x581, H("60 04 00 00 00 00 a0 40")),
        (0.023, RX, 0x601, H("23 05 00 00 cd cc 4c 3e")),  # command timeout = 0.2 s
        (0.023, TX, 0x581, H("60 05 00 00 cd cc 4c 3e")),
        (0.03, RX, 0x601, H("40 10 00 00 00 00 00 00")),  # motor speed, at rest
        (0.03, TX, 0x581, H("43 10 00 00 00 00 00 00")),
        (0.031, RX, 0x601, H("40 11 00 00 00 00 00 00")),  # current
        (0.031, TX, 0x581, H("43 11 00 00 00 00 00 00")),
        (0.032, RX, 0x601, H("40 12 00 00 00 00 00 00")),  # terminal voltage
        (0.032, TX, 0x581, H("43 12 00 00 00 00 00 00")),
        (0.033, RX, 0x601, H("40 13 00 00 00 00 00 00")),  # encoder count
        (0.033, TX, 0x581, H("43 13 00 00 00 00 00 00")),
        (0.034, RX, 0x601, H("40 14 00 00 00 00 00 00")),  # temperature 25 degC
        (0.034, TX, 0x581, H("43 14 00 00 00 00 c8 41")),
        (0.035, RX, 0x601, H("40 20 00 00 00 00 00 00")),  # error flags: none
        (0.035, TX, 0x581, H("43 20 00 00 00 00 00 00")),
    ]
    rig.play(table)
    assert rig.transcript([0x581, 0x601]) == table
    robots = rig.robots
    assert (robots.kp[0, 0], robots.kp[0, 1], robots.kp[0, 2]) == (0.25, 0.05, 0.05)
    assert (robots.current_limit_a[0, 0], robots.current_limit_a[0, 1]) == (5.0, 10.0)
    assert rig.bank.nodes[1].firmware.command_timeout_s == 0.2
    params = [e.detail for e in rig.bank.drain_events() if e.kind == "param"]
    assert params == ["kp = 0.25", "current_limit_a = 5", "command_timeout_s = 0.2"]


def test_written_feedback_period_restarts_the_schedule(rig: Rig) -> None:
    rig.send(0.1003, 0x601, H("23 06 00 00 6f 12 03 3b"))  # feedback period = 0.002 s
    rig.run_until(0.107)
    assert rig.transcript([0x581]) == [(0.1003, TX, 0x581, H("60 06 00 00 6f 12 03 3b"))]
    assert [t for t, _ in rig.frames(0x181)] == [0.05, 0.1, 0.103, 0.105, 0.107]
    assert [t for t, _ in rig.frames(0x182)] == [0.05, 0.1]  # other nodes unchanged


def test_parameter_errors(rig: Rig) -> None:
    table = [
        (0.01, RX, 0x601, H("40 30 00 00 00 00 00 00")),  # unknown index
        (0.01, TX, 0x581, H("80 30 01 00 00 00 00 00")),
        (0.011, RX, 0x601, H("23 10 00 00 00 00 80 3f")),  # write read-only motor speed
        (0.011, TX, 0x581, H("80 10 02 00 00 00 00 00")),
        (0.012, RX, 0x601, H("23 01 00 00 00 00 80 bf")),  # kp = -1: out of range
        (0.012, TX, 0x581, H("80 01 03 00 00 00 00 00")),
        (0.013, RX, 0x601, H("23 06 00 00 6f 12 03 3a")),  # feedback 0.5 ms < controller 1 ms
        (0.013, TX, 0x581, H("80 06 03 00 00 00 00 00")),
        (0.014, RX, 0x601, H("23 20 00 00 00 00 80 3f")),  # only 0 may go to 0x20
        (0.014, TX, 0x581, H("80 20 03 00 00 00 00 00")),
        (0.015, RX, 0x601, H("99 01 00 00 00 00 00 00")),  # unknown op
        (0.015, TX, 0x581, H("80 01 04 00 00 00 00 00")),
        (0.016, RX, 0x601, H("40 01 00 00")),  # DLC 4: bad length, index unknown
        (0.016, TX, 0x581, H("80 00 05 00 00 00 00 00")),
        (0.017, RX, 0x601, H("23 05 00 00 00 00 00 00")),  # command timeout 0: out of range
        (0.017, TX, 0x581, H("80 05 03 00 00 00 00 00")),
        (0.05, TX, 0x281, H("01 08 00 00 c0 5d 19 00")),  # bad frame latched
        (0.06, RX, 0x601, H("23 20 00 00 00 00 00 00")),  # clear
        (0.06, TX, 0x581, H("60 20 00 00 00 00 00 00")),
        (0.1, TX, 0x281, STATUS_REST),
    ]
    rig.play(table)
    assert rig.transcript([0x281, 0x581, 0x601]) == table
    assert rig.robots.kp[0, 0] == 0.05
    c = rig.bank.counters
    assert (
        c["request_unknown_index"],
        c["request_read_only"],
        c["request_out_of_range"],
        c["request_unknown_op"],
        c["request_bad_length"],
    ) == (1, 1, 4, 1, 1)
    assert c["rejected_wrong_dlc"] == 1


def test_nan_write_is_refused(rig: Rig) -> None:
    out = rig.send(0.01, 0x601, H("23 02 00 00 00 00 c0 7f"))  # ki = NaN
    assert [f.data[0] for f in out] == [0x80]
    assert bytes(out[0].data)[2:] == H("03 00 00 00 00 00")
    assert rig.robots.ki[0, 0] == 1.5


def test_counter_gap_latches_until_cleared(rig: Rig) -> None:
    table = [
        (0.01, RX, 0x201, H("00 00 00 00 00 fe 00 00")),  # counter 254
        (0.011, RX, 0x201, H("00 00 00 00 00 ff 00 00")),  # 255
        (0.012, RX, 0x201, H("00 00 00 00 00 00 00 00")),  # 0: wraps, no gap
        (0.05, TX, 0x281, STATUS_REST),
        (0.06, RX, 0x201, H("00 00 00 00 00 02 00 00")),  # 2 after 0: gap
        (0.07, RX, 0x201, H("00 00 00 00 00 03 00 00")),  # in sequence again: still latched
        (0.1, TX, 0x281, H("01 40 00 00 c0 5d 19 03")),
        (0.11, RX, 0x601, H("23 20 00 00 00 00 00 00")),
        (0.11, TX, 0x581, H("60 20 00 00 00 00 00 00")),
        (0.15, TX, 0x281, H("01 00 00 00 c0 5d 19 03")),
    ]
    rig.play(table)
    assert rig.transcript([0x201, 0x281, 0x581, 0x601]) == table
    assert rig.bank.counters["counter_gap"] == 1


def test_injected_fault_stays_until_cause_gone_and_host_clears(rig: Rig) -> None:
    rig.send(0.01, 0x201, H("00 00 00 00 01 00 00 00"))
    rig.run_until(0.02)
    rig.bank.inject_fault(1, "controller")
    table = [
        (0.05, TX, 0x281, H("03 00 00 00 c0 5d 19 00")),  # FAULT since 0.021
        (0.06, RX, 0x201, H("00 00 00 00 01 01 00 00")),  # mode 1 does not leave FAULT
        (0.07, RX, 0x601, H("23 20 00 00 00 00 00 00")),  # clear while the cause persists
        (0.07, TX, 0x581, H("60 20 00 00 00 00 00 00")),
        (0.1, TX, 0x281, H("03 00 00 00 c0 5d 19 01")),
        (0.1, TX, 0x701, H("03")),
        (0.12, RX, 0x601, H("23 20 00 00 00 00 00 00")),  # after clear_fault at 0.11
        (0.12, TX, 0x581, H("60 20 00 00 00 00 00 00")),
        (0.15, TX, 0x281, H("01 00 00 00 c0 5d 19 01")),  # DISABLED
        (0.16, RX, 0x201, H("00 00 00 00 01 02 00 00")),
        (0.2, TX, 0x281, H("02 00 00 00 c0 5d 19 02")),  # enabled again
        (0.2, TX, 0x701, H("02")),
    ]
    for t_s, _, can_id, data in table:
        if t_s == 0.12:
            rig.run_until(0.11)
            rig.bank.clear_fault(1)
        if _ == RX:
            rig.send(t_s, can_id, data)
    rig.run_until(0.2)
    assert rig.transcript([0x201, 0x281, 0x581, 0x601, 0x701], since_s=0.05) == table
    faults = [e for e in rig.bank.drain_events() if e.kind == "fault"]
    assert round(faults[0].t_s, 6) == 0.021 and "controller" in faults[0].detail
    assert rig.bank.counters["faults"] == 1


def test_fault_frees_the_motor(rig: Rig) -> None:
    rig.send(0.01, 0x201, H("10 27 00 00 01 00 00 00"))  # 1000 rpm
    rig.run_until(0.05)
    assert int(rig.robots.mode[0, 0]) == 1
    rig.bank.inject_fault(1, "controller")
    rig.run_until(0.051)
    assert int(rig.robots.mode[0, 0]) == 0
    assert rig.robots.target_motor_radps[0, 0] == 0.0


def test_timeout_applies_to_brake_too() -> None:
    rig = Rig(firmware=with_firmware(command_timeout_s=0.02))
    rig.boot()
    rig.send(0.01, 0x203, H("00 00 00 00 02 00 00 00"))
    rig.run_until(0.05)
    assert rig.frames(0x283)[-1] == (0.05, H("01 02 00 00 c0 5d 19 00"))
    assert int(rig.robots.mode[0, 2]) == 0


def test_command_all_enables_and_disables_all_three(rig: Rig) -> None:
    table = [
        (0.01, RX, 0x210, H("00 00 00 00 00 00 01 07")),  # 0, 0, 0 rpm, mode 1, counter 7
        (0.05, TX, 0x281, H("02 00 00 00 c0 5d 19 07")),
        (0.05, TX, 0x282, H("02 00 00 00 c0 5d 19 07")),
        (0.05, TX, 0x283, H("02 00 00 00 c0 5d 19 07")),
        (0.06, RX, 0x210, H("00 00 00 00 00 00 00 08")),  # mode 0, counter 8
        (0.1, TX, 0x281, H("01 00 00 00 c0 5d 19 08")),
        (0.1, TX, 0x282, H("01 00 00 00 c0 5d 19 08")),
        (0.1, TX, 0x283, H("01 00 00 00 c0 5d 19 08")),
    ]
    rig.play(table)
    assert rig.transcript([0x210, 0x281, 0x282, 0x283]) == table


def test_command_all_and_command_share_the_node_counter(rig: Rig) -> None:
    rig.send(0.01, 0x210, H("00 00 00 00 00 00 01 07"))
    rig.send(0.02, 0x202, H("00 00 00 00 01 08 00 00"))  # node 2 continues at 8: no gap
    rig.send(0.03, 0x201, H("00 00 00 00 01 05 00 00"))  # node 1 jumps back to 5: gap
    rig.run_until(0.05)
    assert [rig.frames(0x280 + n)[-1][1] for n in (1, 2, 3)] == [
        H("02 40 00 00 c0 5d 19 05"),
        H("02 00 00 00 c0 5d 19 08"),
        H("02 00 00 00 c0 5d 19 07"),
    ]


def test_wire_modes_are_translated_to_physics_bridge_modes(
    rig: Rig, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert node_module.BRIDGE_MODE == {
        Mode.DISABLE: MODE_FREE,
        Mode.SPEED: MODE_SPEED,
        Mode.BRAKE: MODE_BRAKE,
    }
    # a physics numbering that differs from the wire's still gets the translated value
    monkeypatch.setitem(node_module.BRIDGE_MODE, int(Mode.BRAKE), 7)
    rig.send(0.01, 0x202, H("00 00 00 00 02 00 00 00"))  # node 2: mode 2 brake
    rig.run_until(0.02)
    assert int(rig.robots.mode[0, 1]) == 7
