"""EMCY inhibit time 0x1015 (CiA 301): UNSIGNED16 in 100 us; two EMCYs of a node never closer.

An EMCY due within the inhibit time of the previous one waits (in order) until it has passed.
"""

from __future__ import annotations

from omnid.nodes.cia402 import Cia402Params
from tests.cia402.cia402_rig import Rig, h

OVERRUN = h("10 81 11 00 00 00 00 00")
#: 0x6100 internal software (the injected controller fault), register generic | comm. | manuf.
CONTROLLER = h("00 61 91 00 00 00 00 00")


def emcy_of(frames: list[tuple[int, bytes]], node: int = 1) -> list[bytes]:
    return [d for i, d in frames if i == 0x080 + node]


def test_default_is_off_and_the_object_is_a_uint16(rig: Rig) -> None:
    assert rig.sdo(1, "40 15 10 00 00 00 00 00") == h("4B 15 10 00 00 00 00 00")
    assert rig.sdo(1, "23 15 10 00 E8 03 00 00") == h("80 15 10 00 12 00 07 06")
    assert rig.sdo(1, "2B 15 10 00 FF FF 00 00") == h("60 15 10 00 00 00 00 00")
    assert rig.sdo(1, "40 15 10 00 00 00 00 00") == h("4B 15 10 00 FF FF 00 00")


def test_without_inhibit_time_emcys_follow_at_once(rig: Rig) -> None:
    rig.bank.report_rx_overrun(rig.t_s, 1)
    assert emcy_of(rig.tick()) == [OVERRUN]
    rig.bank.inject_fault(1, "controller")
    assert emcy_of(rig.tick()) == [CONTROLLER]


def test_an_emcy_within_the_inhibit_time_waits(rig: Rig) -> None:
    # 1000 x 100 us = 100 ms
    assert rig.sdo(1, "2B 15 10 00 E8 03 00 00") == h("60 15 10 00 00 00 00 00")
    rig.bank.report_rx_overrun(rig.t_s, 1)
    first = rig.tick()
    t0_s = rig.t_s
    assert emcy_of(first) == [OVERRUN]
    assert emcy_of(first, 2) == [OVERRUN]  # node 2 has no inhibit time: unaffected
    rig.bank.inject_fault(1, "controller")
    assert emcy_of(rig.run(0.095)) == []
    # the drive faulted at once; only the EMCY waits
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 08 02 00 00")
    late: list[float] = []
    for _ in range(20):
        if emcy_of(rig.tick()) == [CONTROLLER]:
            late.append(rig.t_s - t0_s)
    assert len(late) == 1 and 0.1 - 1e-9 <= late[0] < 0.102, late


def test_waiting_emcys_go_in_order_one_inhibit_time_apart(rig: Rig) -> None:
    assert rig.sdo(1, "2B 15 10 00 F4 01 00 00") == h("60 15 10 00 00 00 00 00")  # 50 ms
    rig.bank.report_rx_overrun(rig.t_s, 1)
    rig.bank.inject_fault(1, "controller")
    sent: list[tuple[float, bytes]] = []
    for _ in range(1200):
        sent += [(rig.t_s, d) for d in emcy_of(rig.tick())]
    # raised: 0x8110 (t0), 0x6100 (t0); cleared: 0x8110 after 1 s (code 0, register 0x81 left)
    assert [d for _, d in sent] == [OVERRUN, CONTROLLER, h("00 00 81 00 00 00 00 00")]
    assert sent[1][0] - sent[0][0] >= 0.05 - 1e-9
    assert sent[1][0] - sent[0][0] < 0.052


def test_reset_communication_restores_off_and_drops_what_waits(rig: Rig) -> None:
    assert rig.sdo(1, "2B 15 10 00 10 27 00 00") == h("60 15 10 00 00 00 00 00")  # 1 s
    rig.bank.report_rx_overrun(rig.t_s, 1)
    assert emcy_of(rig.tick()) == [OVERRUN]
    rig.bank.inject_fault(1, "controller")
    rig.tick()
    assert rig.send(0x000, "82 01") == [(0x701, h("00"))]
    assert rig.sdo(1, "40 15 10 00 00 00 00 00") == h("4B 15 10 00 00 00 00 00")
    assert CONTROLLER not in emcy_of(rig.run(1.2))


def test_at_most_16_wait_and_the_rest_is_counted() -> None:
    rig = Rig(params=Cia402Params(can_overrun_clear_s=0.001))
    rig.boot()
    assert rig.sdo(1, "2B 15 10 00 FF FF 00 00") == h("60 15 10 00 00 00 00 00")  # 6.5535 s
    for k in range(10):  # ten overruns that clear at once: 20 EMCYs of node 1
        rig.bank.report_rx_overrun(rig.t_s, k + 1)
        rig.tick(2)
    # the first went out; 19 waited, 16 are kept
    assert rig.bank.counters["emcy_dropped"] == 3
    assert [d for i, d in rig.log if i == 0x081] == [OVERRUN]
    assert len(emcy_of(rig.run(6.6))) == 1
