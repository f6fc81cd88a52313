"""CiA 402 device control: state machine, quick stop, faults and EMCY, velocity modes."""

from __future__ import annotations

import pytest

from omnid.nodes import NodeState
from omnid.nodes.cia402.drive import TRANSITIONS
from omnid.physics import MODE_FREE, MODE_SPEED
from omnid.protocol.canopen.ds402 import Command, DriveState, command
from tests.cia402.cia402_rig import Rig, h


def cw(rig: Rig, value: int) -> None:
    """Controlword by SDO."""
    assert rig.sdo(1, f"2B 40 60 00 {value & 0xFF:02X} {value >> 8:02X} 00 00") == h(
        "60 40 60 00 00 00 00 00"
    )


def sw(rig: Rig) -> int:
    answer = rig.sdo(1, "40 41 60 00 00 00 00 00")
    assert answer[:4] == h("4B 41 60 00")
    return int.from_bytes(answer[4:6], "little")


def enable(rig: Rig) -> None:
    for value in (0x06, 0x07, 0x0F):
        cw(rig, value)
    assert sw(rig) & 0x6F == 0x27


@pytest.mark.parametrize(
    ("value", "cmd"),
    [
        (0x0006, Command.SHUTDOWN),
        (0x000E, Command.SHUTDOWN),
        (0x0007, Command.SWITCH_ON),
        (0x000F, Command.ENABLE_OPERATION),
        (0x0000, Command.DISABLE_VOLTAGE),
        (0x0005, Command.DISABLE_VOLTAGE),
        (0x0002, Command.QUICK_STOP),
        (0x000B, Command.QUICK_STOP),
        (0x0080, Command.NONE),
        (0x010F, Command.ENABLE_OPERATION),  # halt does not change the command
    ],
)
def test_controlword_commands(value: int, cmd: Command) -> None:
    assert command(value) is cmd


# (commands from switch on disabled, statusword & 0x6F after each) per CiA 402 table 30
PATHS = [
    ([0x06], [0x21]),
    ([0x06, 0x07], [0x21, 0x23]),
    ([0x06, 0x07, 0x0F], [0x21, 0x23, 0x27]),
    ([0x06, 0x0F], [0x21, 0x27]),  # 3 + 4 at once
    ([0x06, 0x07, 0x0F, 0x07], [0x21, 0x23, 0x27, 0x23]),  # 5 disable operation
    ([0x06, 0x07, 0x06], [0x21, 0x23, 0x21]),  # 6
    ([0x06, 0x00], [0x21, 0x40]),  # 7
    ([0x06, 0x07, 0x0F, 0x06], [0x21, 0x23, 0x27, 0x21]),  # 8
    ([0x06, 0x07, 0x0F, 0x00], [0x21, 0x23, 0x27, 0x40]),  # 9
    ([0x06, 0x07, 0x00], [0x21, 0x23, 0x40]),  # 10
    ([0x06, 0x07, 0x0F, 0x02], [0x21, 0x23, 0x27, 0x07]),  # 11 quick stop active
    ([0x07, 0x0F], [0x40, 0x40]),  # no direct path from switch on disabled
]


@pytest.mark.parametrize(("commands", "states"), PATHS)
def test_state_machine_paths(rig: Rig, commands: list[int], states: list[int]) -> None:
    assert sw(rig) & 0x4F == 0x40
    seen = []
    for value in commands:
        cw(rig, value)
        seen.append(sw(rig) & (0x4F if sw(rig) & 0x4F in (0x40, 0x08) else 0x6F))
    assert seen == states


def test_bridge_powered_only_in_operation_enabled(rig: Rig) -> None:
    cw(rig, 0x06)
    cw(rig, 0x07)
    assert rig.view.mode(0) == MODE_FREE
    cw(rig, 0x0F)
    assert rig.view.mode(0) == MODE_SPEED
    cw(rig, 0x07)
    assert rig.view.mode(0) == MODE_FREE


def test_statusword_bits(rig: Rig) -> None:
    assert sw(rig) == 0x0240  # switch on disabled + remote
    cw(rig, 0x06)
    assert sw(rig) == 0x0231  # ready to switch on, voltage enabled, quick stop, remote


def test_profile_velocity_ramps_at_the_profile_acceleration(rig: Rig) -> None:
    assert rig.sdo(1, "23 83 60 00 E8 03 00 00") == h("60 83 60 00 00 00 00 00")  # 1000 rpm/s
    enable(rig)
    assert rig.sdo(1, "23 FF 60 00 F4 01 00 00") == h("60 FF 60 00 00 00 00 00")  # 500 rpm
    rig.run(0.2)
    demand = rig.sdo(1, "40 6B 60 00 00 00 00 00")
    assert demand == h("43 6B 60 00 C8 00 00 00")  # 200 rpm after 0.2 s
    rig.run(0.5)
    assert rig.sdo(1, "40 6B 60 00 00 00 00 00") == h("43 6B 60 00 F4 01 00 00")
    rig.run(0.5)
    actual = int.from_bytes(rig.sdo(1, "40 6C 60 00 00 00 00 00")[4:], "little", signed=True)
    assert abs(actual - 500) <= 20
    assert sw(rig) & 0x0400  # target reached


def test_halt_decelerates_and_keeps_operation_enabled(rig: Rig) -> None:
    enable(rig)
    assert rig.sdo(1, "23 FF 60 00 E8 03 00 00") == h("60 FF 60 00 00 00 00 00")
    rig.run(0.5)
    cw(rig, 0x010F)
    rig.run(0.5)
    assert rig.sdo(1, "40 6B 60 00 00 00 00 00") == h("43 6B 60 00 00 00 00 00")
    assert sw(rig) & 0x6F == 0x27


def test_unsupported_mode_is_refused_and_csv_follows_sync(rig: Rig) -> None:
    assert rig.sdo(1, "2F 60 60 00 02 00 00 00") == h("80 60 60 00 30 00 09 06")  # vl: not listed
    assert rig.sdo(1, "2F 60 60 00 09 00 00 00") == h("60 60 60 00 00 00 00 00")
    assert rig.sdo(1, "40 61 60 00 00 00 00 00") == h("4F 61 60 00 09 00 00 00")
    rig.start()
    enable(rig)
    rig.send(0x201, "0F 00 2C 01 00 00")  # 300 rpm: waits for the SYNC
    rig.tick()
    assert rig.sdo(1, "40 6B 60 00 00 00 00 00") == h("43 6B 60 00 00 00 00 00")
    rig.sync()
    rig.tick()
    assert rig.sdo(1, "40 6B 60 00 00 00 00 00") == h("43 6B 60 00 2C 01 00 00")  # no ramp


@pytest.mark.parametrize(("option", "final"), [(2, 0x40), (6, 0x07), (0, 0x40)])
def test_quick_stop_options(rig: Rig, option: int, final: int) -> None:
    assert rig.sdo(1, f"2B 5A 60 00 {option:02X} 00 00 00") == h("60 5A 60 00 00 00 00 00")
    enable(rig)
    assert rig.sdo(1, "23 FF 60 00 E8 03 00 00") == h("60 FF 60 00 00 00 00 00")
    rig.run(0.5)
    cw(rig, 0x02)
    rig.run(1.0)
    status = sw(rig)
    assert status & (0x4F if final == 0x40 else 0x6F) == final
    if option == 6:
        cw(rig, 0x0F)  # transition 16
        assert sw(rig) & 0x6F == 0x27


def test_quick_stop_option_out_of_range(rig: Rig) -> None:
    assert rig.sdo(1, "2B 5A 60 00 03 00 00 00") == h("80 5A 60 00 30 00 09 06")


def test_encoder_fault_emcy_fault_reset_and_history(rig: Rig) -> None:
    rig.start()
    enable(rig)
    rig.bank.inject_fault(1, "encoder_stuck")
    sent = rig.tick()
    # EMCY 0x7305, register generic + device profile (0x21)
    assert (0x081, h("05 73 21 00 00 00 00 00")) in sent
    assert sw(rig) & 0x4F == 0x08
    assert rig.view.mode(0) == MODE_FREE
    assert rig.bank.states()[1] is NodeState.FAULT
    assert rig.sdo(1, "40 01 10 00 00 00 00 00") == h("4F 01 10 00 21 00 00 00")
    assert rig.sdo(1, "40 3F 60 00 00 00 00 00") == h("4B 3F 60 00 05 73 00 00")
    assert rig.sdo(1, "40 03 10 00 00 00 00 00") == h("4F 03 10 00 01 00 00 00")
    assert rig.sdo(1, "40 03 10 01 00 00 00 00") == h("43 03 10 01 05 73 00 00")
    # a fault reset while the cause is live does nothing
    cw(rig, 0x00)
    cw(rig, 0x80)
    assert sw(rig) & 0x4F == 0x08
    rig.bank.clear_fault(1)
    cw(rig, 0x00)
    rig.send(0x000, "01 01")
    out = rig.send(0x601, "2B 40 60 00 80 00 00 00")  # rising edge of bit 7
    assert (0x081, h("00 00 00 00 00 00 00 00")) in out  # error reset, register 0
    assert sw(rig) & 0x4F == 0x40
    assert rig.sdo(1, "40 3F 60 00 00 00 00 00") == h("4B 3F 60 00 00 00 00 00")
    # history stays until 0 is written to sub 0
    assert rig.sdo(1, "2F 03 10 00 00 00 00 00") == h("60 03 10 00 00 00 00 00")
    assert rig.sdo(1, "40 03 10 00 00 00 00 00") == h("4F 03 10 00 00 00 00 00")


def test_over_temperature_and_controller_fault(rig: Rig) -> None:
    rig.start()
    rig.robots.temperature_c[0, 1] = 200.0
    assert (0x082, h("10 43 09 00 00 00 00 00")) in rig.tick()
    rig.bank.inject_fault(3, "controller")
    assert (0x083, h("00 61 81 00 00 00 00 00")) in rig.tick()
    assert rig.bank.states() == {1: NodeState.DISABLED, 2: NodeState.FAULT, 3: NodeState.FAULT}
    assert rig.bank.errors()[2] & 0x10  # over-temperature flag for telemetry


def test_nmt_stop_disables_the_drive(rig: Rig) -> None:
    rig.start()
    enable(rig)
    rig.send(0x000, "02 01")
    rig.send(0x000, "80 01")
    assert sw(rig) & 0x4F == 0x40


def test_transition_table_has_no_way_out_of_fault() -> None:
    assert all(state is not DriveState.FAULT for state, _ in TRANSITIONS)
