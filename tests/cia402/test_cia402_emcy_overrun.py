"""EMCY 0x8110 CAN overrun (CiA 301): raised on every node when the daemon lost received frames.

EMCY data: error code 0x8110 LE, error register 0x11 (bit 0 generic, bit 4 communication), five
zero manufacturer bytes; when the error is gone, error code 0x0000 with the remaining register.
"""

from __future__ import annotations

from omnid.nodes.cia402 import Cia402Params
from tests.cia402.cia402_rig import Rig, h

OVERRUN = h("10 81 11 00 00 00 00 00")
RESET = h("00 00 00 00 00 00 00 00")
EMCY_IDS = (0x081, 0x082, 0x083)


def emcys(frames: list[tuple[int, bytes]]) -> list[tuple[int, bytes]]:
    return [(i, d) for i, d in frames if i in EMCY_IDS]


def test_overrun_raises_on_every_node_and_clears_after_a_quiet_second(rig: Rig) -> None:
    rig.bank.report_rx_overrun(rig.t_s, 3)
    assert emcys(rig.tick()) == [(0x081, OVERRUN), (0x082, OVERRUN), (0x083, OVERRUN)]
    for node in (1, 2, 3):
        assert rig.sdo(node, "40 01 10 00 00 00 00 00") == h("4F 01 10 00 11 00 00 00")
        assert rig.sdo(node, "40 03 10 00 00 00 00 00") == h("4F 03 10 00 01 00 00 00")
        assert rig.sdo(node, "40 03 10 01 00 00 00 00") == h("43 03 10 01 10 81 00 00")
    assert rig.bank.counters["rx_overruns"] == 1
    # a warning: no fault, the drives stay in switch on disabled (statusword 0x0240)
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 40 02 00 00")
    assert emcys(rig.run(0.9)) == []
    sent = emcys(rig.run(0.2))
    assert sent == [(0x081, RESET), (0x082, RESET), (0x083, RESET)]
    assert rig.sdo(1, "40 01 10 00 00 00 00 00") == h("4F 01 10 00 00 00 00 00")
    # the history keeps it
    assert rig.sdo(1, "40 03 10 01 00 00 00 00") == h("43 03 10 01 10 81 00 00")


def test_further_overruns_keep_it_active_without_more_emcy(rig: Rig) -> None:
    rig.bank.report_rx_overrun(rig.t_s, 1)
    assert len(emcys(rig.run(0.6))) == 3
    rig.bank.report_rx_overrun(rig.t_s, 5)  # more lost: one episode, the quiet time restarts
    assert emcys(rig.run(0.6)) == []
    rig.bank.report_rx_overrun(rig.t_s, 5)  # no rise: nothing new was lost
    assert emcys(rig.run(0.5)) == [(0x081, RESET), (0x082, RESET), (0x083, RESET)]
    assert rig.sdo(1, "40 03 10 00 00 00 00 00") == h("4F 03 10 00 01 00 00 00")
    # a later overrun is a new error: EMCY and a second history entry
    rig.bank.report_rx_overrun(rig.t_s, 6)
    assert emcys(rig.tick()) == [(0x081, OVERRUN), (0x082, OVERRUN), (0x083, OVERRUN)]
    assert rig.sdo(1, "40 03 10 00 00 00 00 00") == h("4F 03 10 00 02 00 00 00")


def test_overrun_emcy_leaves_with_the_next_handled_frame_too(rig: Rig) -> None:
    rig.bank.report_rx_overrun(rig.t_s, 2)
    out = rig.send(0x601, "40 00 10 00 00 00 00 00")
    assert out[0] == (0x581, h("43 00 10 00 92 01 02 00"))
    assert (0x081, OVERRUN) in out
    assert emcys(rig.tick()) == [(0x082, OVERRUN), (0x083, OVERRUN)]


def test_overrun_beside_another_error_keeps_its_register_bits(rig: Rig) -> None:
    # the heartbeat consumer of node 1 watches node 0x7F with 50 ms: its timeout faults (0x8130)
    assert rig.sdo(1, "23 16 10 01 32 00 7F 00") == h("60 16 10 01 00 00 00 00")
    rig.send(0x77F, "05")
    assert (0x081, h("30 81 11 00 00 00 00 00")) in rig.run(0.1)
    rig.bank.report_rx_overrun(rig.t_s, 1)
    assert (0x081, OVERRUN) in rig.tick()
    # 0x8110 clears; 0x8130 stays: code 0, register still generic | communication
    assert (0x081, h("00 00 11 00 00 00 00 00")) in rig.run(1.1)


def test_no_emcy_before_boot_or_in_stopped() -> None:
    rig = Rig(params=Cia402Params(can_overrun_clear_s=0.5))
    rig.bank.report_rx_overrun(0.0, 4)  # before boot: only the count is taken
    rig.boot()
    assert emcys(rig.tick()) == []
    assert rig.send(0x000, "02 02") == []  # node 2 stopped: recorded, but it sends no EMCY
    rig.bank.report_rx_overrun(rig.t_s, 5)
    assert emcys(rig.tick()) == [(0x081, OVERRUN), (0x083, OVERRUN)]
    assert emcys(rig.run(0.6)) == [(0x081, RESET), (0x083, RESET)]
