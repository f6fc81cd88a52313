"""The firmware on another team's protocol (tests/protocol/data/acme.dbc): one big-endian command
frame for all wheels with a 4-bit counter, a 5-byte status, no heartbeat, no request/response."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid.config import load_config
from omnid.nodes import NodeState
from omnid.protocol import CanFrame, Feedback, Protocol, ProtocolParams, load_protocol
from tests.nodes.nodes_rig import TX, Rig, with_firmware

DATA = Path(__file__).parents[1] / "protocol" / "data"
H = bytes.fromhex


@pytest.fixture(scope="module")
def acme() -> Protocol:
    cfg = load_config(
        preset=None, files=[DATA / "acme.toml"], env={}, sets=[f"protocol.dbc={DATA / 'acme.dbc'}"]
    )
    return load_protocol(cfg.build(ProtocolParams))


def _rig(acme: Protocol) -> Rig:
    rig = Rig(protocol=acme, firmware=with_firmware(status_period_s=0.05))
    rig.boot()
    return rig


def test_acme_table_with_a_4_bit_counter(acme: Protocol) -> None:
    rig = _rig(acme)
    assert rig.log == []  # no heartbeat in this protocol
    table = [
        (0.01, "RX", 0x100, H("00 00 00 00 00 00 f1 00")),  # 0 rpm x3, Enable 1, Seq 15
        (0.05, TX, 0x321, H("02 00 09 60 5a")),  # ENABLED, 24.00 V big-endian, 25 degC
        (0.06, "RX", 0x100, H("00 00 00 00 00 00 01 00")),  # Seq 0: wraps at 16, no gap
        (0.1, TX, 0x321, H("02 00 09 60 5a")),
        (0.11, "RX", 0x100, H("00 00 00 00 00 00 20 00")),  # Enable 0, Seq 2: gap
        (0.15, TX, 0x321, H("01 40 09 60 5a")),
    ]
    rig.play(table)
    assert rig.transcript([0x100, 0x321]) == table
    assert rig.bank.counters["rx_command_all"] == 3


def test_acme_speeds_reach_each_wheel_with_their_sign(acme: Protocol) -> None:
    rig = _rig(acme)
    for k in range(10):  # +1000, -1000, 0 rpm (0.5 rpm per bit): 07d0, f830, 0000
        seq_enable = ((k % 16) << 4) | 1
        rig.send(0.01 + 0.05 * k, 0x100, H("07 d0 f8 30 00 00") + bytes([seq_enable, 0]))
    rig.run_until(0.5)
    fb = {}
    for n in (1, 2, 3):
        decoded = acme.decode(CanFrame(0x310 + n, rig.frames(0x310 + n)[-1][1]))
        assert isinstance(decoded, Feedback)
        fb[n] = decoded
    assert fb[1].encoder_count > 10_000 and fb[2].encoder_count < -10_000
    assert abs(fb[3].encoder_count) < 200
    assert fb[1].actual_speed_rpm > 900 and fb[2].actual_speed_rpm < -900
    assert rig.bank.states() == {1: NodeState.ENABLED, 2: NodeState.ENABLED, 3: NodeState.ENABLED}
