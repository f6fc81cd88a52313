"""Position modes and homing frame by frame: the bits of CiA 402 against literal SDO bytes.

Statusword values (CiA 402): operation enabled 0x0027 | voltage enabled 0x0010 | remote
0x0200 = 0x0237; bit 10 target reached 0x0400, bit 11 internal limit 0x0800, bit 12 set-point
acknowledge / homing attained 0x1000, bit 13 following error / homing error 0x2000.
Controlword: enable operation 0x000F, bit 4 new set-point / start homing 0x0010, bit 5 change
set immediately 0x0020, bit 6 relative 0x0040, bit 8 halt 0x0100.
"""

from __future__ import annotations

import math
import struct

import pytest

from tests.cia402.cia402_rig import Rig, h

ENABLED = 0x0237
COUNTS_PER_REV = 2000  #: the paper robot's encoder: 500 lines x 4


def cw(rig: Rig, value: int) -> None:
    """Controlword by SDO (expedited, 2 bytes)."""
    assert rig.sdo(1, f"2B 40 60 00 {value & 0xFF:02X} {value >> 8:02X} 00 00") == h(
        "60 40 60 00 00 00 00 00"
    )


def sw(rig: Rig) -> int:
    answer = rig.sdo(1, "40 41 60 00 00 00 00 00")
    assert answer[:4] == h("4B 41 60 00")
    return int.from_bytes(answer[4:6], "little")


def write(rig: Rig, index: int, sub: int, data: bytes) -> bytes:
    """An expedited download of ``data`` (1, 2 or 4 bytes); the answer."""
    command = {1: 0x2F, 2: 0x2B, 4: 0x23}[len(data)]
    request = bytes([command, index & 0xFF, index >> 8, sub]) + data.ljust(4, b"\0")
    return rig.sdo(1, request.hex(" "))


def ok(rig: Rig, index: int, sub: int, data: bytes) -> None:
    assert write(rig, index, sub, data) == bytes([0x60, index & 0xFF, index >> 8, sub]) + bytes(4)


def i32(value: int) -> bytes:
    return struct.pack("<i", value)


def read_i32(rig: Rig, index: int, sub: int = 0) -> int:
    answer = rig.sdo(1, f"40 {index & 0xFF:02X} {index >> 8:02X} {sub:02X} 00 00 00 00")
    assert answer[0] == 0x43, answer.hex()
    return int(struct.unpack("<i", answer[4:8])[0])


def enable_in(rig: Rig, mode: int) -> None:
    rig.start()
    ok(rig, 0x6060, 0, bytes([mode & 0xFF]))
    for value in (0x06, 0x07, 0x0F):
        cw(rig, value)
    assert sw(rig) & 0x6F == 0x27


def run_until(rig: Rig, done: object, ticks: int) -> int:
    """Tick until ``done()`` (a callable) holds; the ticks it took."""
    for n in range(1, ticks + 1):
        rig.tick()
        if done():  # type: ignore[operator]
            return n
    raise AssertionError(f"not done within {ticks} ticks")


def count(rig: Rig) -> int:
    """Ground truth: the physics' encoder count of wheel 1."""
    return int(rig.robots.encoder_count[0, 0])


# profile position ----------------------------------------------------------------------------
def test_pp_set_point_handshake_bytes_and_the_physics_move(rig: Rig) -> None:
    enable_in(rig, 1)
    start = count(rig)
    assert write(rig, 0x607A, 0, h("20 4E 00 00")) == h("60 7A 60 00 00 00 00 00")  # 20000
    ok(rig, 0x6081, 0, i32(2000))  # profile velocity 2000 rpm
    rig.tick()
    assert sw(rig) == ENABLED | 0x0400  # standing: nothing to do counts as reached
    cw(rig, 0x001F)  # new set-point (rising edge of bit 4), absolute, buffered
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 37 12 00 00")  # acknowledged
    rig.tick()
    assert sw(rig) == ENABLED | 0x1000  # moving, acknowledged, not reached
    cw(rig, 0x000F)  # bit 4 low: the drive drops the acknowledge
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 37 02 00 00")
    peak_rpm = 0.0

    def reached() -> bool:
        nonlocal peak_rpm
        peak_rpm = max(peak_rpm, abs(float(rig.robots.motor_radps[0, 0])) * 60 / math.tau)
        return bool(sw(rig) & 0x0400)

    ticks = run_until(rig, reached, 3000)
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 37 06 00 00")
    assert abs(count(rig) - start - 20000) <= 20  # within the position window 0x6067
    assert read_i32(rig, 0x6064) == count(rig)
    assert read_i32(rig, 0x6062) == read_i32(rig, 0x60FC) == 20000
    # 10 motor revolutions at 10,000 rpm/s to 2000 rpm: a trapezoid of about 0.5 s
    assert 1000 < peak_rpm <= 2000 * 1.05, peak_rpm
    assert 0.4 < ticks * 1e-3 < 0.8, ticks


def test_pp_set_point_to_motion_start_within_two_ticks(rig: Rig) -> None:
    enable_in(rig, 1)
    ok(rig, 0x607A, 0, i32(5000))
    cw(rig, 0x001F)
    rig.tick()  # the set point goes to the speed loop in the first period ...
    assert float(rig.robots.target_motor_radps[0, 0]) > 0.0
    rig.tick()  # ... and the motor turns in the second
    assert float(rig.robots.motor_radps[0, 0]) > 0.0


def test_pp_buffer_of_one_then_ignored(rig: Rig) -> None:
    enable_in(rig, 1)
    start = count(rig)
    ok(rig, 0x607A, 0, i32(8000))
    cw(rig, 0x001F)
    cw(rig, 0x000F)
    rig.tick(50)
    ok(rig, 0x607A, 0, i32(2000))
    cw(rig, 0x001F)  # bit 5 clear during a move: into the buffer
    cw(rig, 0x000F)
    assert sw(rig) & 0x1400 == 0x1000  # buffer full: acknowledge stays with bit 4 low
    ok(rig, 0x607A, 0, i32(-9999))
    cw(rig, 0x001F)  # a third set-point: not taken
    cw(rig, 0x000F)
    assert rig.bank.counters["set_point_ignored"] == 1
    highest = start

    def reached() -> bool:
        nonlocal highest
        highest = max(highest, count(rig))
        return bool(sw(rig) & 0x0400)

    run_until(rig, reached, 5000)
    assert highest - start >= 8000 - 20  # the first move was finished
    assert abs(count(rig) - start - 2000) <= 20  # then the buffered one
    assert sw(rig) & 0x1000 == 0


def test_pp_change_set_immediately_and_relative(rig: Rig) -> None:
    enable_in(rig, 1)
    start = count(rig)
    ok(rig, 0x607A, 0, i32(20000))
    cw(rig, 0x001F)
    cw(rig, 0x000F)
    rig.tick(100)
    ok(rig, 0x607A, 0, i32(-5000))
    cw(rig, 0x003F)  # change set immediately: the new target replaces the old one now
    cw(rig, 0x002F)
    highest = count(rig)

    def reached() -> bool:
        nonlocal highest
        highest = max(highest, count(rig))
        return bool(sw(rig) & 0x0400)

    run_until(rig, reached, 5000)
    assert highest - start < 20000 - 1000  # it turned back well before 20000
    assert abs(count(rig) - start + 5000) <= 20
    ok(rig, 0x607A, 0, i32(1500))
    for _ in range(2):  # relative (bit 6), twice: 3000 beyond -5000
        cw(rig, 0x007F)
        cw(rig, 0x006F)
        run_until(rig, lambda: sw(rig) & 0x0400, 3000)
    assert abs(count(rig) - start + 2000) <= 20


def test_pp_halt_stops_and_the_move_resumes(rig: Rig) -> None:
    enable_in(rig, 1)
    start = count(rig)
    ok(rig, 0x607A, 0, i32(30000))
    cw(rig, 0x001F)
    cw(rig, 0x000F)
    rig.tick(200)
    cw(rig, 0x010F)  # halt: brake with 0x6084; target reached = stopped
    run_until(rig, lambda: sw(rig) & 0x0400, 1000)
    held = read_i32(rig, 0x6062)
    rig.tick(100)
    assert read_i32(rig, 0x6062) == held  # the demand stands ...
    assert abs(read_i32(rig, 0x6064) - held) <= 20  # ... and the wheel with it
    assert count(rig) - start < 30000 - 5000
    cw(rig, 0x000F)  # halt released: the move to 30000 continues
    assert sw(rig) & 0x0400 == 0
    run_until(rig, lambda: sw(rig) & 0x0400, 5000)
    assert abs(count(rig) - start - 30000) <= 20


def test_pp_target_beyond_the_software_limit_is_clamped_and_counted(rig: Rig) -> None:
    ok(rig, 0x607D, 1, i32(-1000))
    ok(rig, 0x607D, 2, i32(6000))
    enable_in(rig, 1)
    start = count(rig)
    # the write is accepted: 0x607A's meaning (absolute or relative) is only known at bit 4
    assert write(rig, 0x607A, 0, i32(50000)) == h("60 7A 60 00 00 00 00 00")
    cw(rig, 0x001F)
    assert sw(rig) & 0x1800 == 0x1800  # acknowledged, internal limit active (bit 11)
    cw(rig, 0x000F)
    run_until(rig, lambda: sw(rig) & 0x0400, 5000)
    assert abs(count(rig) - start - 6000) <= 20
    assert rig.bank.counters["position_limited"] == 1
    ok(rig, 0x607A, 0, i32(100))  # inside: the limit bit goes
    cw(rig, 0x001F)
    assert sw(rig) & 0x0800 == 0


@pytest.mark.parametrize(
    ("distance", "accel_rpm_s"), [(20000, 10000), (-7000, 10000), (3000, 2000), (2000, 10000)]
)
def test_pp_overshoot_bound(rig: Rig, distance: int, accel_rpm_s: int) -> None:
    """The position loop passes the target by at most 64 increments and settles in 0.2 s."""
    ok(rig, 0x6083, 0, i32(accel_rpm_s))
    ok(rig, 0x6084, 0, i32(accel_rpm_s))
    ok(rig, 0x6081, 0, i32(3000))
    enable_in(rig, 1)
    start = count(rig)
    ok(rig, 0x607A, 0, i32(distance))
    cw(rig, 0x001F)
    cw(rig, 0x000F)
    sign = 1 if distance > 0 else -1
    beyond = 0
    for _ in range(2000):
        rig.tick()
        beyond = max(beyond, sign * (count(rig) - start - distance))
    assert beyond <= 64, beyond
    arrived = run_until(rig, lambda: read_i32(rig, 0x6062) == distance, 1)  # demand arrived
    assert arrived and abs(count(rig) - start - distance) <= 20


def test_following_error_emcy_fault_and_reset(rig: Rig) -> None:
    enable_in(rig, 1)
    ok(rig, 0x2001, 0, struct.pack("<f", 0.3))  # current limit 0.3 A: the wheel cannot follow
    ok(rig, 0x6066, 0, h("0A 00"))  # following error time out 10 ms
    ok(rig, 0x607A, 0, i32(40000))
    cw(rig, 0x001F)
    frames = rig.tick(500)
    assert (0x081, h("11 86 21 00 00 00 00 00")) in frames  # EMCY 0x8611, register 0x21
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 08 22 00 00")  # fault, bit 13
    assert rig.sdo(1, "40 3F 60 00 00 00 00 00") == h("4B 3F 60 00 11 86 00 00")
    assert rig.bank.counters["following_errors"] == 1
    assert rig.robots.mode[0, 0] == 0  # the bridge is open
    ok(rig, 0x2001, 0, struct.pack("<f", 10.0))
    cw(rig, 0x0080)  # fault reset: the cause is gone
    assert sw(rig) == 0x0240


def test_following_error_window_off(rig: Rig) -> None:
    ok(rig, 0x6065, 0, h("FF FF FF FF"))  # following control switched off
    enable_in(rig, 1)
    ok(rig, 0x2001, 0, struct.pack("<f", 0.3))
    ok(rig, 0x607A, 0, i32(40000))
    cw(rig, 0x001F)
    rig.tick(500)
    assert sw(rig) & 0x2000 == 0 and rig.bank.counters.get("following_errors", 0) == 0


# modes and methods that are not supported ----------------------------------------------------
@pytest.mark.parametrize("mode", range(-3, 12))
def test_modes_of_operation_are_those_of_0x6502(rig: Rig, mode: int) -> None:
    supported = 0x03ED  # pp, pv, tq, hm, ip, csp, csv, cst
    assert rig.sdo(1, "40 02 65 00 00 00 00 00") == h("43 02 65 00 ED 03 00 00")
    listed = 1 <= mode <= 10 and supported >> (mode - 1) & 1
    answer = write(rig, 0x6060, 0, bytes([mode & 0xFF]))
    if listed:
        assert answer == h("60 60 60 00 00 00 00 00")
        assert rig.sdo(1, "40 61 60 00 00 00 00 00") == h(f"4F 61 60 00 {mode:02X} 00 00 00")
    else:
        assert answer == h("80 60 60 00 30 00 09 06")  # value range exceeded
        assert rig.bank.counters["rejected_op_mode"] == 1


def test_unsupported_homing_method_is_refused_and_counted(rig: Rig) -> None:
    assert rig.sdo(1, "40 E3 60 00 00 00 00 00") == h("4F E3 60 00 04 00 00 00")
    listed = [rig.sdo(1, f"40 E3 60 {sub:02X} 00 00 00 00")[4] for sub in range(1, 5)]
    assert listed == [33, 34, 35, 37]
    for method in (1, 17, 36, -1, 0):
        assert write(rig, 0x6098, 0, bytes([method & 0xFF])) == h("80 98 60 00 30 00 09 06")
    assert rig.bank.counters["rejected_homing_method"] == 5
    assert rig.sdo(1, "40 98 60 00 00 00 00 00") == h("4F 98 60 00 25 00 00 00")  # still 37
    for method in listed:
        ok(rig, 0x6098, 0, bytes([method]))


# homing ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", [35, 37])
def test_homing_on_the_current_position(rig: Rig, method: int) -> None:
    enable_in(rig, 3)
    ok(rig, 0x60FF, 0, i32(600))
    rig.run(0.3)
    ok(rig, 0x60FF, 0, i32(0))
    rig.run(0.3)
    ok(rig, 0x6098, 0, bytes([method]))
    ok(rig, 0x607C, 0, i32(-1234))  # home offset
    ok(rig, 0x6060, 0, h("06"))
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 37 06 00 00")  # not started
    before = count(rig)
    cw(rig, 0x001F)  # start homing
    assert rig.sdo(1, "40 41 60 00 00 00 00 00") == h("4B 41 60 00 37 16 00 00")  # attained
    assert read_i32(rig, 0x6064) == -1234
    rig.tick(100)
    assert abs(count(rig) - before) <= 20  # no motion: the loop holds within the window
    assert read_i32(rig, 0x6064) == -1234 + count(rig) - before


@pytest.mark.parametrize(("method", "direction"), [(33, -1), (34, 1)])
def test_homing_on_the_index_pulse(rig: Rig, method: int, direction: int) -> None:
    enable_in(rig, 3)
    ok(rig, 0x60FF, 0, i32(500))
    rig.run(0.2)
    ok(rig, 0x60FF, 0, i32(0))
    rig.run(0.3)
    start = count(rig)
    assert start % COUNTS_PER_REV not in range(-30, 31)  # not on an index already
    ok(rig, 0x6098, 0, bytes([method]))
    ok(rig, 0x607C, 0, i32(1000))
    ok(rig, 0x6060, 0, h("06"))
    cw(rig, 0x001F)
    rig.tick()
    assert sw(rig) & 0x3400 == 0  # in progress
    run_until(rig, lambda: sw(rig) & 0x3400 == 0x1400, 3000)  # completed
    rig.tick(200)
    index = (start // COUNTS_PER_REV + (1 if direction > 0 else 0)) * COUNTS_PER_REV
    angle = float(rig.robots.motor_angle_rad[0, 0])  # ground truth: at the index, the home
    assert abs(angle - index * math.tau / COUNTS_PER_REV) <= 20 * math.tau / COUNTS_PER_REV
    assert abs(read_i32(rig, 0x6064) - 1000) <= 20


def test_homing_halt_interrupts_and_a_blocked_wheel_is_a_homing_error(rig: Rig) -> None:
    ok(rig, 0x6065, 0, i32(200))  # following error window 200 increments
    enable_in(rig, 6)
    ok(rig, 0x6098, 0, h("22"))  # 34
    cw(rig, 0x001F)
    rig.tick(20)
    cw(rig, 0x011F)  # halt
    run_until(rig, lambda: sw(rig) & 0x3400 == 0x0400, 500)  # interrupted, standing
    ok(rig, 0x2001, 0, struct.pack("<f", 0.05))  # the wheel cannot move any more
    cw(rig, 0x000F)
    cw(rig, 0x001F)  # start again
    frames = rig.tick(400)
    assert (0x081, h("11 86 21 00 00 00 00 00")) in frames
    assert sw(rig) == 0x2208  # fault with the homing error bit 13


# csp and ip ------------------------------------------------------------------------------------
def test_csp_interpolates_linearly_between_syncs(rig: Rig) -> None:
    ok(rig, 0x1006, 0, i32(10000))  # communication cycle 10 ms
    enable_in(rig, 8)
    assert sw(rig) == ENABLED | 0x1000  # follows the target
    here = read_i32(rig, 0x6064)
    ok(rig, 0x607A, 0, i32(here + 100))
    rig.tick()
    assert read_i32(rig, 0x6062) == here  # nothing before the SYNC
    rig.sync()
    demands = []
    for _ in range(12):
        rig.tick()
        demands.append(read_i32(rig, 0x6062) - here)
    assert demands == [10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 100, 100]
    rig.tick(100)
    assert abs(read_i32(rig, 0x6064) - here - 100) <= 2


def test_ip_needs_bit_4_and_takes_0x60C1(rig: Rig) -> None:
    ok(rig, 0x1006, 0, i32(5000))
    enable_in(rig, 7)
    here = read_i32(rig, 0x6064)
    assert sw(rig) == ENABLED  # ip mode not active
    ok(rig, 0x60C1, 1, i32(here + 50))
    rig.sync()
    rig.tick(10)
    assert read_i32(rig, 0x6062) == here  # disabled: the record is not taken
    cw(rig, 0x001F)  # enable ip mode
    assert sw(rig) == ENABLED | 0x1000
    rig.sync()
    rig.tick(5)
    assert read_i32(rig, 0x6062) == here + 50
    assert write(rig, 0x60C0, 0, h("FF FF")) == h("80 C0 60 00 32 00 09 06")  # linear only
