"""TIME (0x1012), RTR on TPDOs (COB-ID bit 30, types 252/253) and the EMCY consumer (0x1028).

TIME_OF_DAY (CiA 301): 6 bytes, milliseconds after midnight (UNSIGNED32, low 28 bits) and days
since 1984-01-01 (UNSIGNED16), little-endian. A TPDO COB-ID's bit 30 = 1: no RTR allowed.
"""

from __future__ import annotations

import datetime as dt

from omnid.protocol.canopen.ds402 import DriveState
from omnid.protocol.canopen.time_of_day import TimeOfDay
from tests.cia402.cia402_rig import Rig, h


def test_time_of_day_layout() -> None:
    # 2024-03-01 12:00:00.250 UTC: 43,200,250 ms = 0x0293_2EFA; 14,670 days = 0x394E
    when = dt.datetime(2024, 3, 1, 12, 0, 0, 250_000, tzinfo=dt.UTC)
    assert TimeOfDay.from_datetime(when).pack() == h("FA 2E 93 02 4E 39")
    assert TimeOfDay.unpack(h("FA 2E 93 02 4E 39")).to_datetime() == when  # type: ignore[union-attr]
    assert TimeOfDay.unpack(h("FA 2E 93 F2 4E 39")) == TimeOfDay(0x0293_2EFA, 0x394E)  # reserved
    assert TimeOfDay.unpack(h("FA 2E 93 02 4E")) is None


def test_time_is_consumed_stored_and_bad_lengths_counted(rig: Rig) -> None:
    assert rig.sdo(1, "40 12 10 00 00 00 00 00") == h("43 12 10 00 00 01 00 80")  # consumer
    assert rig.send(0x100, "FA 2E 93 02 4E 39") == []
    assert rig.sdo(2, "40 00 21 01 00 00 00 00") == h("43 00 21 01 FA 2E 93 02")
    assert rig.sdo(2, "40 00 21 02 00 00 00 00") == h("4B 00 21 02 4E 39 00 00")
    assert rig.send(0x100, "FA 2E 93 02") == []
    assert rig.bank.counters["time_ignored"] == 3 and rig.bank.counters["rx_time"] == 3
    # consumer bit off on node 1: it stops listening
    assert rig.sdo(1, "23 12 10 00 00 01 00 00") == h("60 12 10 00 00 00 00 00")
    rig.send(0x100, "00 00 00 00 01 00")
    assert rig.sdo(1, "40 00 21 02 00 00 00 00") == h("4B 00 21 02 4E 39 00 00")
    assert rig.sdo(2, "40 00 21 02 00 00 00 00") == h("4B 00 21 02 01 00 00 00")


def test_rtr_on_a_tpdo_only_where_the_cob_id_allows_it(rig: Rig) -> None:
    rig.start()
    assert rig.send(0x181, b"", is_remote=True) == []  # EDS default 0x40000181: no RTR
    assert rig.bank.counters["rtr_ignored"] == 1
    # TPDO1 of node 1: invalid, RTR allowed, type 253 (RTR-only, sampled at the RTR), valid
    assert rig.sdo(1, "23 00 18 01 81 01 00 C0") == h("60 00 18 01 00 00 00 00")
    assert rig.sdo(1, "2F 00 18 02 FD 00 00 00") == h("60 00 18 02 00 00 00 00")
    assert rig.sdo(1, "23 00 18 01 81 01 00 00") == h("60 00 18 01 00 00 00 00")
    assert [i for i, _ in rig.sync()].count(0x181) == 0  # RTR-only: not on SYNC
    assert all(i != 0x181 for i, _ in rig.run(0.05))  # nor on its own
    # statusword 0x0240 (switch on disabled, bit 9 remote), velocity actual 0
    assert rig.send(0x181, b"", is_remote=True) == [(0x181, h("40 02 00 00 00 00"))]
    # type 252: sampled at SYNC, sent on RTR
    assert rig.sdo(1, "23 00 18 01 81 01 00 80") == h("60 00 18 01 00 00 00 00")
    assert rig.sdo(1, "2F 00 18 02 FC 00 00 00") == h("60 00 18 02 00 00 00 00")
    assert rig.sdo(1, "23 00 18 01 81 01 00 00") == h("60 00 18 01 00 00 00 00")
    rig.sync()
    rig.send(0x201, "06 00 00 00 00 00")  # ready to switch on: statusword changes
    assert rig.send(0x181, b"", is_remote=True) == [(0x181, h("40 02 00 00 00 00"))]  # stale
    rig.sync()
    # ready to switch on 0x0231 (bits 0 ready, 4 voltage enabled, 5 quick stop), at this SYNC
    assert rig.send(0x181, b"", is_remote=True) == [(0x181, h("31 02 00 00 00 00"))]
    # an RPDO refuses 252/253
    assert rig.sdo(1, "2F 00 14 02 FD 00 00 00") == h("80 00 14 02 30 00 09 06")
    assert rig.bank.counters["rx_rtr"] == 3


def test_emcy_consumer_records_and_reacts(rig: Rig) -> None:
    # node 2 consumes node 0x7F's EMCYs (0x0FF) and faults on them (0x2101 sub 4 = 2)
    assert rig.sdo(2, "23 28 10 01 FF 00 00 00") == h("60 28 10 01 00 00 00 00")
    assert rig.sdo(2, "2F 01 21 04 02 00 00 00") == h("60 01 21 04 00 00 00 00")
    assert rig.send(0x0FF, "00 50 01 00 00 00 00 00") == []  # 0x5000 device hardware
    assert rig.sdo(2, "40 01 21 01 00 00 00 00") == h("43 01 21 01 FF 00 00 00")
    assert rig.sdo(2, "40 01 21 02 00 00 00 00") == h("4B 01 21 02 00 50 00 00")
    assert rig.sdo(2, "40 01 21 03 00 00 00 00") == h("4F 01 21 03 01 00 00 00")
    assert rig.bank.drive_states()[2] is DriveState.FAULT
    assert rig.bank.drive_states()[1] is DriveState.SWITCH_ON_DISABLED
    assert rig.send(0x0FF, "00 50") == []  # short: counted, ignored
    assert rig.bank.counters["emcy_ignored"] == 1 and rig.bank.counters["rx_emcy"] == 1
    events = [e for e in rig.bank.drain_events() if e.kind == "emcy"]
    assert events[0].detail == "consumed EMCY 0x5000 (register 0x01) on 0x0FF"


def test_a_sibling_consumes_its_neighbours_emcy(rig: Rig) -> None:
    # node 3 consumes node 1's EMCY (0x081): a node's frames loop back to its siblings
    assert rig.sdo(3, "23 28 10 02 81 00 00 00") == h("60 28 10 02 00 00 00 00")
    rig.bank.inject_fault(1, "emcy", emcy_code=0x4210)
    assert (0x081, h("10 42 01 00 00 00 00 00")) in rig.tick()
    assert rig.sdo(3, "40 01 21 02 00 00 00 00") == h("4B 01 21 02 10 42 00 00")
    assert rig.sdo(3, "23 28 10 02 81 00 00 20") == h("80 28 10 02 30 00 09 06")  # 29-bit
