"""The CANopen fault catalogue on a node bank: each fault, its effect on the wire, clearing it.

The same ``inject_fault``/``clear_fault`` path serves ``omnid control fault``, scenario files
and the test plugin (their tests drive it through control requests).
"""

from __future__ import annotations

import pytest

from tests.cia402.cia402_rig import Rig, h

UPLOAD_1008 = "40 08 10 00 00 00 00 00"  # device name: a segmented upload (19 bytes)


def ids(frames: list[tuple[int, bytes]]) -> set[int]:
    return {i for i, _ in frames}


def test_mute_sends_nothing_but_still_listens(rig: Rig) -> None:
    rig.bank.inject_fault(2, "mute")
    assert not ids(rig.run(0.2)) & {0x702, 0x182, 0x282}
    assert rig.send(0x602, "40 17 10 00 00 00 00 00") == []
    rig.start()
    assert 0x182 not in ids(rig.sync())
    assert rig.bank.counters["fault_mute"] >= 3
    rig.bank.clear_fault(2, "mute")
    assert 0x182 in ids(rig.sync())
    events = [e.detail for e in rig.bank.drain_events() if e.kind == "inject"]
    assert events == ["mute", "mute cleared"]


def test_heartbeat_stop_keeps_sdo_and_pdos(rig: Rig) -> None:
    rig.bank.inject_fault(1, "heartbeat_stop")
    rig.start()
    out = rig.run(0.3) + rig.sync()
    assert 0x701 not in ids(out) and {0x702, 0x181} <= ids(out)
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")
    rig.bank.clear_fault(1, "heartbeat_stop")
    assert 0x701 in ids(rig.run(0.1))


def test_restart_is_a_boot_up_again(rig: Rig) -> None:
    rig.start()
    rig.bank.inject_fault(3, "restart")
    assert (0x703, h("00")) in rig.tick()
    assert [d for i, d in rig.run(0.1) if i == 0x703] == [h("7F")]  # pre-operational again
    assert rig.bank.counters["fault_restart"] == 1


def test_sdo_abort_with_a_given_code(rig: Rig) -> None:
    rig.bank.inject_fault(1, "sdo_abort", abort_code=0x0606_0000)
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("80 17 10 00 00 00 06 06")
    rig.bank.clear_fault(1, "sdo_abort")
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")


def test_sdo_drop_serves_the_request_and_loses_the_answer(rig: Rig) -> None:
    rig.bank.inject_fault(1, "sdo_drop")
    assert rig.send(0x601, "2B 17 10 00 C8 00 00 00") == []
    rig.bank.clear_fault(1)  # every fault of the node
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 C8 00 00 00")


def test_sdo_delay_in_simulation_time(rig: Rig) -> None:
    rig.bank.inject_fault(1, "sdo_delay", delay_s=0.05)
    assert rig.send(0x601, "40 17 10 00 00 00 00 00") == []
    answers = [(round(rig.t_s, 3), f) for _ in range(60) for f in rig.tick() if f[0] == 0x581]
    assert answers == [(0.05, (0x581, h("4B 17 10 00 64 00 00 00")))]


def test_sdo_bad_toggle_bit_in_segment_answers(rig: Rig) -> None:
    rig.bank.inject_fault(1, "sdo_toggle")
    assert rig.sdo(1, UPLOAD_1008) == h("41 08 10 00 13 00 00 00")  # initiate: no toggle
    assert rig.sdo(1, "60 00 00 00 00 00 00 00")[0] == 0x10  # toggle 0 requested, 1 answered


def test_pdo_dropout_freeze_and_length(rig: Rig) -> None:
    rig.start()
    rig.sync()
    rig.bank.inject_fault(1, "pdo_dropout")
    assert not ids(rig.sync()) & {0x181, 0x281}
    rig.bank.clear_fault(1, "pdo_dropout")
    rig.bank.inject_fault(1, "pdo_freeze")
    frozen = dict(rig.sync())[0x181]
    rig.send(0x201, "06 00 00 00 00 00")  # the statusword changes; TPDO1 keeps the stale one
    assert dict(rig.sync())[0x181] == frozen
    assert dict(rig.sync())[0x182] == frozen  # node 2, not frozen, has the same state
    rig.bank.clear_fault(1, "pdo_freeze")
    assert dict(rig.sync())[0x181] != frozen
    rig.bank.inject_fault(1, "pdo_length", length=2)
    assert len(dict(rig.sync())[0x181]) == 2
    rig.bank.inject_fault(1, "pdo_length", length=8)
    assert dict(rig.sync())[0x181][6:] == b"\0\0"


def test_emcy_injection_with_any_code_and_its_reset(rig: Rig) -> None:
    rig.bank.inject_fault(2, "emcy", emcy_code=0xFF01)
    assert (0x082, h("01 FF 01 00 00 00 00 00")) in rig.tick()
    assert rig.sdo(2, "40 03 10 01 00 00 00 00") == h("43 03 10 01 01 FF 00 00")
    rig.bank.clear_fault(2, "emcy")
    assert (0x082, h("00 00 00 00 00 00 00 00")) in rig.tick()


@pytest.mark.parametrize("kind", ["warp", ""])
def test_unknown_faults_are_a_clear_error(rig: Rig, kind: str) -> None:
    with pytest.raises(ValueError, match="FaultKind"):
        rig.bank.inject_fault(1, kind)
