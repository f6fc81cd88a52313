"""NMT, boot-up, heartbeat and SYNC byte tables (CiA 301 7.2.8, 7.2.5)."""

from __future__ import annotations

from omnid.nodes.cia402 import Cia402Params
from tests.cia402.cia402_rig import Rig, h

UPLOAD_1017 = "40 17 10 00 00 00 00 00"


def test_boot_up_messages() -> None:
    rig = Rig()
    assert rig.boot() == [(0x701, h("00")), (0x702, h("00")), (0x703, h("00"))]


def test_heartbeat_every_100_ms_with_the_nmt_state(rig: Rig) -> None:
    beats = [f for f in rig.run(0.25) if f[0] == 0x701]
    assert beats == [(0x701, h("7F"))] * 2  # pre-operational at 0.1 s and 0.2 s
    rig.start()
    assert [f for f in rig.run(0.1) if f[0] == 0x701] == [(0x701, h("05"))]
    assert rig.send(0x000, "02 01") == []
    assert [f for f in rig.run(0.1) if f[0] == 0x701] == [(0x701, h("04"))]
    assert rig.send(0x000, "80 00") == []
    assert [f for f in rig.run(0.1) if f[0] == 0x702] == [(0x702, h("7F"))]


def test_producer_heartbeat_time_is_0x1017(rig: Rig) -> None:
    assert rig.sdo(1, "2B 17 10 00 0A 00 00 00") == h("60 17 10 00 00 00 00 00")
    assert len([f for f in rig.run(0.1) if f[0] == 0x701]) == 10
    assert rig.sdo(1, "2B 17 10 00 00 00 00 00") == h("60 17 10 00 00 00 00 00")
    assert [f for f in rig.run(0.3) if f[0] == 0x701] == []  # 0 = off


def test_stopped_answers_only_nmt(rig: Rig) -> None:
    rig.start()
    assert rig.send(0x000, "02 01") == []
    assert rig.send(0x601, UPLOAD_1017) == []
    assert sorted(i for i, _ in rig.sync()) == [0x182, 0x183, 0x282, 0x283]  # none of node 1
    assert rig.send(0x000, "01 01") == []
    assert rig.sdo(1, UPLOAD_1017) == h("4B 17 10 00 64 00 00 00")


def test_pdos_only_in_operational(rig: Rig) -> None:
    assert rig.sync() == []  # pre-operational: no TPDO
    rig.start()
    ids = sorted(i for i, _ in rig.sync())
    assert ids == [0x181, 0x182, 0x183, 0x281, 0x282, 0x283]


def test_reset_node_and_reset_communication() -> None:
    rig = Rig()
    rig.boot()
    assert rig.sdo(1, "2B 17 10 00 C8 00 00 00") == h("60 17 10 00 00 00 00 00")
    assert rig.sdo(1, "23 83 60 00 E8 03 00 00") == h("60 83 60 00 00 00 00 00")
    rig.start()
    # reset communication: communication objects back to the EDS, the application keeps its own
    assert rig.send(0x000, "82 01") == [(0x701, h("00"))]
    assert rig.sdo(1, UPLOAD_1017) == h("4B 17 10 00 64 00 00 00")
    assert rig.sdo(1, "40 83 60 00 00 00 00 00") == h("43 83 60 00 E8 03 00 00")
    assert sorted(i for i, _ in rig.sync()) == [0x182, 0x183, 0x282, 0x283]  # 1: pre-op
    # reset node: application parameters too
    assert rig.send(0x000, "81 00") == [(0x701, h("00")), (0x702, h("00")), (0x703, h("00"))]
    assert rig.sdo(1, "40 83 60 00 00 00 00 00") == h("43 83 60 00 10 27 00 00")


def test_nmt_for_other_nodes_and_bad_frames_are_counted(rig: Rig) -> None:
    assert rig.send(0x000, "02 05") == []
    assert rig.send(0x000, "02") == []
    assert rig.send(0x000, "99 01") == []  # unknown command: no effect
    counters = rig.bank.counters
    assert counters["nmt_other_node"] == 1
    assert counters["rejected_nmt_length"] == 1
    assert rig.sdo(1, UPLOAD_1017) == h("4B 17 10 00 64 00 00 00")  # still pre-operational


def test_other_node_ids_for_a_second_robot() -> None:
    rig = Rig(params=Cia402Params(node_ids=(11, 12, 13)))
    assert rig.boot() == [(0x70B, h("00")), (0x70C, h("00")), (0x70D, h("00"))]
    assert rig.send(0x601, UPLOAD_1017) == []
    assert rig.sdo(12, "40 18 10 04 00 00 00 00") == h("43 18 10 04 0C 00 00 00")
    assert rig.send(0x000, "01 0C") == []
    assert sorted(i for i, _ in rig.sync()) == [0x18C, 0x28C]


def test_sync_with_counter_and_bad_sync(rig: Rig) -> None:
    rig.start()
    assert len(rig.sync(5)) == 6
    assert rig.send(0x080, "01 02") == []
    assert rig.bank.counters["rejected_sync_length"] == 1


def test_heartbeat_consumer_timeout_faults_the_drive(rig: Rig) -> None:
    # consume node 0x7F's heartbeat with 50 ms: 0x007F0032
    assert rig.sdo(1, "23 16 10 01 32 00 7F 00") == h("60 16 10 01 00 00 00 00")
    rig.start()
    rig.send(0x201, "06 00 00 00 00 00")
    rig.send(0x201, "0F 00 00 00 00 00")
    assert rig.run(0.2) and all(f[0] != 0x081 for f in rig.log)  # not active before the first
    rig.send(0x77F, "05")
    sent = rig.run(0.04)
    assert (0x081, h("30 81 11 00 00 00 00 00")) not in sent
    sent = rig.run(0.02)
    # EMCY 0x8130, error register generic + communication (0x11)
    assert (0x081, h("30 81 11 00 00 00 00 00")) in sent
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 08 02 00 00")  # fault
    assert rig.sdo(1, "40 3F 60 00 00 00 00 00") == h("4B 3F 60 00 30 81 00 00")


def test_frames_with_wrong_flags_are_refused(rig: Rig) -> None:
    assert rig.send(0x601, UPLOAD_1017, is_extended=True) == []
    assert rig.send(0x601, UPLOAD_1017, is_remote=True) == []
    assert rig.send(0x601, UPLOAD_1017, is_error=True) == []
    assert rig.send(0x123, "00") == []
    c = rig.bank.counters
    assert (c["rejected_extended_id"], c["rejected_remote_frame"], c["rejected_error_frame"]) == (
        1,
        1,
        1,
    )
    assert c["foreign"] == 1
