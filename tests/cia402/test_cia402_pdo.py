"""PDO byte tables (CiA 301 7.2.2): default mappings, transmission types, remapping rules."""

from __future__ import annotations

import pytest

from tests.cia402.cia402_rig import Rig, h

OK_1800_1 = "60 00 18 01 00 00 00 00"


def test_default_tpdos_on_sync_at_rest(rig: Rig) -> None:
    rig.start()
    sent = dict(rig.sync())
    # TPDO1: statusword 0x0240 (switch on disabled, remote), velocity actual 0 rpm
    assert sent[0x181] == h("40 02 00 00 00 00")
    # TPDO2: position actual value 0 increments, current actual 0 per mille
    assert sent[0x281] == h("00 00 00 00 00 00")


def test_rpdo1_controlword_and_target_velocity_enable_and_drive(rig: Rig) -> None:
    rig.start()
    rig.send(0x201, "06 00 00 00 00 00")  # shutdown -> ready to switch on
    assert dict(rig.sync())[0x181][:2] == h("31 02")  # 0x0231: ready, voltage enabled, remote
    rig.send(0x201, "07 00 00 00 00 00")  # switch on
    assert dict(rig.sync())[0x181][:2] == h("33 02")
    rig.send(0x201, "0F 00 00 00 00 00")  # enable operation
    assert dict(rig.sync())[0x181][:2] == h("37 12")  # speed zero (bit 12)
    rig.tick()  # one period at rest: target reached (bit 10) too
    assert dict(rig.sync())[0x181][:2] == h("37 16")
    rig.send(0x201, "0F 00 E8 03 00 00")  # 1000 rpm
    rig.run(0.5)
    sw_vel = dict(rig.sync())[0x181]
    velocity = int.from_bytes(sw_vel[2:], "little", signed=True)
    assert 950 <= velocity <= 1050
    assert int.from_bytes(sw_vel[:2], "little") & 0x6F == 0x27


def test_rpdo_ignored_when_short_or_not_operational(rig: Rig) -> None:
    rig.send(0x201, "06 00 00 00 00 00")  # pre-operational: ignored
    rig.start()
    rig.send(0x201, "06 00")  # too short for its 6 mapped bytes
    assert rig.bank.counters["rpdo_ignored"] == 2
    assert dict(rig.sync())[0x181][:2] == h("40 02")


def _remap_tpdo1(rig: Rig, entries: list[str], transmission: str = "01") -> None:
    """The CiA 301 procedure: invalidate, sub0 = 0, entries, sub0 = n, validate."""
    assert rig.sdo(1, "23 00 18 01 81 01 00 C0") == h(OK_1800_1)
    assert rig.sdo(1, f"2F 00 18 02 {transmission} 00 00 00") == h("60 00 18 02 00 00 00 00")
    assert rig.sdo(1, "2F 00 1A 00 00 00 00 00") == h("60 00 1A 00 00 00 00 00")
    for k, entry in enumerate(entries, 1):
        assert rig.sdo(1, f"23 00 1A {k:02X} {entry}") == h(f"60 00 1A {k:02X} 00 00 00 00")
    n = len(entries)
    assert rig.sdo(1, f"2F 00 1A 00 {n:02X} 00 00 00") == h("60 00 1A 00 00 00 00 00")
    assert rig.sdo(1, "23 00 18 01 81 01 00 40") == h(OK_1800_1)


def test_remap_tpdo1_to_statusword_and_mode_display(rig: Rig) -> None:
    _remap_tpdo1(rig, ["10 00 41 60", "08 00 61 60"])  # 0x60410010, 0x60610008
    rig.start()
    assert dict(rig.sync())[0x181] == h("40 02 03")


def test_transmission_type_every_third_sync(rig: Rig) -> None:
    _remap_tpdo1(rig, ["10 00 41 60"], transmission="03")
    rig.start()
    counts = [sum(1 for i, _ in rig.sync() if i == 0x181) for _ in range(9)]
    assert counts == [0, 0, 1, 0, 0, 1, 0, 0, 1]


def test_acyclic_synchronous_sends_on_change_only(rig: Rig) -> None:
    _remap_tpdo1(rig, ["10 00 41 60"], transmission="00")
    rig.start()
    assert dict(rig.sync())[0x181] == h("40 02")
    assert 0x181 not in dict(rig.sync())
    rig.send(0x201, "06 00 00 00 00 00")
    assert dict(rig.sync())[0x181] == h("31 02")
    assert 0x181 not in dict(rig.sync())


def test_event_driven_with_event_timer_and_inhibit_time(rig: Rig) -> None:
    _remap_tpdo1(rig, ["10 00 41 60"], transmission="FF")
    # event timer 20 ms (sub 5); inhibit time only while invalid
    assert rig.sdo(1, "2B 00 18 05 14 00 00 00") == h("60 00 18 05 00 00 00 00")
    assert rig.sdo(1, "2B 00 18 03 64 00 00 00") == h("80 00 18 03 22 00 00 08")
    rig.start()
    sent = [d for i, d in rig.run(0.1) if i == 0x181]
    assert sent == [h("40 02")] * 5  # first at once (new data), then every 20 ms
    # inhibit 10 ms (100 x 100 us): changes are held back, then sent
    assert rig.sdo(1, "23 00 18 01 81 01 00 C0") == h(OK_1800_1)
    assert rig.sdo(1, "2B 00 18 03 64 00 00 00") == h("60 00 18 03 00 00 00 00")
    assert rig.sdo(1, "2B 00 18 05 00 00 00 00") == h("60 00 18 05 00 00 00 00")
    assert rig.sdo(1, "23 00 18 01 81 01 00 40") == h(OK_1800_1)
    assert [d for i, d in rig.tick() if i == 0x181] == [h("40 02")]
    t0 = rig.t_s
    rig.send(0x201, "06 00 00 00 00 00")
    rig.send(0x201, "07 00 00 00 00 00")
    sent = [(rig.t_s - t0, d) for _ in range(15) for i, d in rig.tick() if i == 0x181]
    assert [d for _, d in sent] == [h("33 02")]  # 0x0231 superseded within the inhibit time
    assert sent[0][0] == pytest.approx(0.010, abs=1.5e-3)


@pytest.mark.parametrize(
    ("request_hex", "answer_hex"),
    [
        # entry write while sub0 != 0 (PDO invalid): device state
        ("23 00 1A 01 20 00 6C 60", "80 00 1A 01 22 00 00 08"),
        # change the COB-ID of a valid PDO
        ("23 00 18 01 85 01 00 40", "80 00 18 01 30 00 09 06"),
        # 29-bit COB-ID
        ("23 00 18 01 81 01 00 E0", "80 00 18 01 30 00 09 06"),
        # reserved transmission type 241
        ("2F 00 18 02 F1 00 00 00", "80 00 18 02 30 00 09 06"),
        # more than 8 entries: above the EDS high limit of sub 0
        ("2F 00 1A 00 09 00 00 00", "80 00 1A 00 31 00 09 06"),
    ],
)
def test_remap_refusals_on_a_valid_pdo(rig: Rig, request_hex: str, answer_hex: str) -> None:
    if request_hex.startswith("23 00 1A"):
        assert rig.sdo(1, "23 00 18 01 81 01 00 C0") == h(OK_1800_1)
    assert rig.sdo(1, request_hex) == h(answer_hex)


def test_mapping_aborts(rig: Rig) -> None:
    assert rig.sdo(1, "23 00 18 01 81 01 00 C0") == h(OK_1800_1)
    assert rig.sdo(1, "2F 00 1A 00 00 00 00 00") == h("60 00 1A 00 00 00 00 00")
    # not mappable: device type 0x10000020; wrong length 0x60410020; missing object
    assert rig.sdo(1, "23 00 1A 01 20 00 00 10") == h("80 00 1A 01 41 00 04 06")
    assert rig.sdo(1, "23 00 1A 01 20 00 41 60") == h("80 00 1A 01 41 00 04 06")
    assert rig.sdo(1, "23 00 1A 01 20 00 00 50") == h("80 00 1A 01 41 00 04 06")
    # a TPDO cannot map a write-only... the controlword is readable; an RPDO cannot map ro
    assert rig.sdo(1, "23 00 14 01 01 02 00 80") == h("60 00 14 01 00 00 00 00")
    assert rig.sdo(1, "2F 00 16 00 00 00 00 00") == h("60 00 16 00 00 00 00 00")
    assert rig.sdo(1, "23 00 16 01 10 00 41 60") == h("80 00 16 01 41 00 04 06")
    # too long: 3 x 32 bits
    for k, entry in enumerate(["20 00 64 60", "20 00 6C 60", "20 00 6B 60"], 1):
        assert rig.sdo(1, f"23 00 1A {k:02X} {entry}") == h(f"60 00 1A {k:02X} 00 00 00 00")
    assert rig.sdo(1, "2F 00 1A 00 03 00 00 00") == h("80 00 1A 00 42 00 04 06")
    assert rig.sdo(1, "2F 00 1A 00 02 00 00 00") == h("60 00 1A 00 00 00 00 00")


def test_synchronous_rpdo_takes_effect_on_sync(rig: Rig) -> None:
    assert rig.sdo(1, "23 00 14 01 01 02 00 80") == h("60 00 14 01 00 00 00 00")
    assert rig.sdo(1, "2F 00 14 02 01 00 00 00") == h("60 00 14 02 00 00 00 00")
    assert rig.sdo(1, "23 00 14 01 01 02 00 00") == h("60 00 14 01 00 00 00 00")
    rig.start()
    rig.send(0x201, "06 00 00 00 00 00")
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 40 02 00 00")
    assert dict(rig.sync())[0x181][:2] == h("31 02")


def test_rpdo_timeout_by_event_timer(rig: Rig) -> None:
    assert rig.sdo(1, "2B 00 14 05 14 00 00 00") == h("60 00 14 05 00 00 00 00")  # 20 ms
    rig.start()
    rig.send(0x201, "06 00 00 00 00 00")
    rig.send(0x201, "0F 00 00 00 00 00")
    assert all(i != 0x081 for i, _ in rig.run(0.02))
    # EMCY 0x8250, register generic + communication; the drive faults
    assert (0x081, h("50 82 11 00 00 00 00 00")) in rig.run(0.002)
    assert dict(rig.sync())[0x181][:2] == h("08 02")


def test_muted_tpdos_are_not_sent_and_the_drive_runs_the_same(rig: Rig) -> None:
    """``Cia402Bank.mute_tpdos`` (omnid identify's replay): no TPDO, the same drive."""
    rig.start()
    for cw in ("06", "07", "0F"):
        rig.send(0x201, f"{cw} 00 00 00 00 00")
    rig.bank.mute_tpdos()
    rig.send(0x201, "0F 00 E8 03 00 00")  # 1000 rpm
    sent = rig.sync() + rig.run(0.5) + rig.sync()
    assert [i for i, _ in sent if 0x180 < i < 0x500] == []
    # the drive still answers SDO: operation enabled, near 1000 rpm
    assert rig.sdo(1, "40 41 60 00 00 00 00 00")[4] & 0x6F == 0x27
    velocity = rig.sdo(1, "40 6C 60 00 00 00 00 00")[4:]
    assert 950 <= int.from_bytes(velocity, "little", signed=True) <= 1050
