"""The kicker board of a CANopen robot, driven by the ``canopen`` library from its EDS."""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator
from pathlib import Path

import canopen
import pytest

from omnid.physics.kicker import pulse
from omnid.physics.world_params import KickerParams
from omnid.protocol.canopen.kicker_eds import eds_text
from omnid.testing import Emulator

EDS = Path(__file__).resolve().parents[2] / "omnid" / "protocol" / "kicker.eds"
NODE = 16
#: the ball just in front of the plate of the robot at the origin
SETS = ('field.preset="msl"', "ball.start_x_m=0.362")


def test_the_shipped_kicker_eds_is_the_generator_s_output() -> None:
    assert EDS.read_text(encoding="utf-8") == eds_text()


@pytest.fixture
def kicker(omnid_emulator) -> Iterator[tuple[Emulator, canopen.RemoteNode, canopen.Network]]:
    emu: Emulator = omnid_emulator(profile="cia402", sets=SETS)
    network = canopen.Network()
    network.connect(**emu.bus_kwargs)
    node = network.add_node(NODE, str(EDS))
    node.sdo.RESPONSE_TIMEOUT = 2.0
    try:
        yield emu, node, network
    finally:
        network.disconnect()


def test_sdo_reads_the_charging_capacitor_and_an_sdo_command_kicks_the_ball(kicker) -> None:
    emu, node, _ = kicker
    assert node.sdo[0x1018][2].raw == 0x4B49  # its own identity, not a drive's
    emu.advance(1.0)  # pre-operational: SDO works, the charger runs
    k = KickerParams()
    volts = node.sdo[0x2001][1].raw / 100.0
    assert 0.5 * k.capacitance_f * volts**2 == pytest.approx(k.charger_power_w * 1.0, rel=0.01)
    flags = node.sdo[0x2001][2].raw
    assert flags == 0b111  # charging, ready (above 200 V), ball on the plate
    node.sdo[0x2000][1].raw = 800  # 8 ms
    node.sdo[0x2000][2].raw = 1  # flat
    node.sdo[0x2000][4].raw = 1  # the counter: the command
    energy, _ = pulse(k, volts, 8e-3)
    emu.advance(0.002)
    ball = emu.ground_truth().ball
    assert ball is not None
    assert ball.vx_mps == pytest.approx(math.sqrt(2 * k.efficiency * energy / 0.43), rel=0.01)
    assert node.sdo[0x2001][3].raw == 1  # kick count
    node.sdo[0x2000][4].raw = 1  # the same counter again: no second kick
    assert node.sdo[0x2001][3].raw == 1


def test_operational_the_rpdo_kicks_and_tpdo1_reports_the_status(kicker) -> None:
    emu, node, network = kicker
    node.tpdo.read()
    node.rpdo.read()
    got: list[dict[str, int]] = []
    seen = threading.Event()

    def on_tpdo(pdo_map: canopen.pdo.PdoMap) -> None:
        got.append({var.subindex: var.raw for var in pdo_map})
        seen.set()

    node.tpdo[1].add_callback(on_tpdo)
    node.nmt.state = "OPERATIONAL"
    emu.advance(1.0)
    assert seen.wait(5.0)
    assert got[-1][2] & 0b110 == 0b110  # ready, ball on the plate
    rpdo = node.rpdo[1]
    rpdo["Kick command.Pulse duration (0.01 ms)"].raw = 1000
    rpdo["Kick command.Mode"].raw = 2  # chip
    rpdo["Kick command.Charge"].raw = 1
    rpdo["Kick command.Counter"].raw = 5
    rpdo.transmit()
    emu.advance(0.05)
    ball = emu.ground_truth().ball
    assert ball is not None and ball.vz_mps > 0.5  # a chip: it flies
    emu.advance(0.05)
    assert got[-1][3] == 1 and got[-1][5] == 5  # kick count, last counter
    kicks = [e for e in emu.events() if e["kind"] == "kick" and e.get("source") == "world"]
    assert len(kicks) == 1


def test_a_short_rpdo_is_counted_and_flagged(kicker) -> None:
    emu, node, network = kicker
    node.nmt.state = "OPERATIONAL"
    emu.advance(0.05)
    network.send_message(0x200 + NODE, b"\x00\x01")  # 2 of 5 bytes
    emu.advance(0.02)
    assert node.sdo[0x2001][4].raw & 16  # bad frame
    assert node.sdo[0x1001].raw == 1  # error register: generic error
    node.sdo[0x2002].raw = 1  # clear
    assert node.sdo[0x2001][4].raw == 0
