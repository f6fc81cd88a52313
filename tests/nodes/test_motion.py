"""Commands move the real physics: encoder counts grow with the commanded sign and rate."""

from __future__ import annotations

import dataclasses
import math

from omnid.nodes import ErrorFlag, NodeState
from omnid.physics import RobotParams
from tests.nodes.nodes_rig import Rig, feedback_fields, with_firmware

H = bytes.fromhex
CPR = 2000  # 500 lines x 4 (encoder defaults)
RPM_1000_COUNTS_PER_S = 1000 / 60 * CPR  # 33,333 counts/s


def _drive(rig: Rig, can_id: int, payload: bytes, until_s: float) -> None:
    """Send the command every 50 ms (inside the timeout), counter byte 5 (Command) or 7."""
    at = 7 if can_id == 0x210 else 5
    k = 0
    while 0.01 + 0.05 * k <= until_s:
        data = bytearray(payload)
        data[at] = k % 256
        rig.send(0.01 + 0.05 * k, can_id, bytes(data))
        k += 1
    rig.run_until(until_s)


def _rig() -> Rig:
    rig = Rig(firmware=with_firmware(feedback_period_s=0.01, status_period_s=0.1))
    rig.boot()
    return rig


def _count_rate(rig: Rig, can_id: int, t0: float, t1: float) -> float:
    by_t = {t: feedback_fields(d)[0] for t, d in rig.frames(can_id)}
    return (by_t[t1] - by_t[t0]) / (t1 - t0)


def test_speed_command_turns_the_motor_forward() -> None:
    rig = _rig()
    # node 1: 1000.0 rpm = 10000 x 0.1 rpm, mode 1; the counter is byte 5
    _drive(rig, 0x201, H("10 27 00 00 01 00 00 00"), 1.0)
    rate = _count_rate(rig, 0x181, 0.2, 1.0)
    assert math.isclose(rate, RPM_1000_COUNTS_PER_S, rel_tol=0.05)
    count, rpm, current_ma = feedback_fields(rig.frames(0x181)[-1][1])
    assert abs(rpm - 1000) <= 31  # one count per ms is 30 rpm of resolution
    assert current_ma > 0  # driving against the chassis
    # the Feedback count is the physics encoder: floor(angle * CPR / 2 pi) at that tick
    assert count == math.floor(rig.robots.motor_angle_rad[0, 0] * CPR / (2 * math.pi))
    assert rig.frames(0x281)[-1][1][0] == 2  # ENABLED
    # the other wheels were not commanded: free-wheeling
    assert int(rig.robots.mode[0, 1]) == 0 and int(rig.robots.mode[0, 2]) == 0


def test_negative_speed_counts_down() -> None:
    rig = _rig()
    _drive(rig, 0x202, H("f0 d8 ff ff 01 00 00 00"), 1.0)  # node 2: -1000.0 rpm
    rate = _count_rate(rig, 0x182, 0.2, 1.0)
    assert math.isclose(rate, -RPM_1000_COUNTS_PER_S, rel_tol=0.05)


def test_command_all_drives_each_wheel_with_its_own_speed() -> None:
    rig = _rig()
    # 1000, -1000, 0 rpm (int16, 1 rpm), mode 1 (byte 6), counter (byte 7)
    _drive(rig, 0x210, H("e8 03 18 fc 00 00 01 00"), 1.0)
    r1, r2, r3 = (_count_rate(rig, 0x180 + n, 0.2, 1.0) for n in (1, 2, 3))
    assert math.isclose(r1, RPM_1000_COUNTS_PER_S, rel_tol=0.05)
    assert math.isclose(r2, -RPM_1000_COUNTS_PER_S, rel_tol=0.05)
    assert abs(r3) < 0.01 * RPM_1000_COUNTS_PER_S  # held at 0 rpm by its PID
    assert [rig.frames(0x280 + n)[-1][1][0] for n in (1, 2, 3)] == [2, 2, 2]
    assert rig.bank.counters.get("counter_gap", 0) == 0
    assert rig.bank.counters["rx_command_all"] == 20


def test_encoder_register_wraps_at_int32() -> None:
    rig = _rig()
    rig.run_until(0.01)
    # put the shaft 100 counts below 2^31: the firmware register must wrap to negative
    rig.robots.motor_angle_rad[0, 0] = (2**31 - 100 + 0.5) * 2 * math.pi / CPR
    _drive(rig, 0x201, H("10 27 00 00 01 00 00 00"), 0.1)
    counts = [feedback_fields(d)[0] for _, d in rig.frames(0x181)]
    assert max(counts) > 2**31 - 200
    assert counts[-1] < -(2**31) + 5000  # wrapped, then counted on upwards
    assert all(b >= a for a, b in zip(counts[2:], counts[3:], strict=False) if a < 0)


def test_overtemperature_trips_to_fault_until_cool_and_cleared() -> None:
    base = RobotParams()
    hot = dataclasses.replace(base, thermal=dataclasses.replace(base.thermal, limit_c=25.5))
    rig = Rig(params=hot, firmware=with_firmware(status_period_s=0.1))
    rig.boot()
    k = 0
    while rig.bank.states()[1] is not NodeState.FAULT and rig.t_s < 3.0:
        if rig.ticks % 50 == 0:  # a fresh command every 50 ms: I^2 R heats the winding
            rig.send(rig.t_s + 0.0005, 0x201, H("10 27 00 00 01") + bytes([k % 256, 0, 0]))
            k += 1
        rig.run_until(rig.t_s + 0.001)
    assert rig.bank.states()[1] is NodeState.FAULT
    assert rig.robots.temperature_c[0, 0] >= 25.5
    assert rig.bank.errors()[1] & ErrorFlag.OVERTEMPERATURE
    assert int(rig.robots.mode[0, 0]) == 0  # free-wheel
    fault = [e for e in rig.bank.drain_events() if e.kind == "fault"]
    assert len(fault) == 1 and fault[0].detail.startswith("overtemperature")
    clear = H("23 20 00 00 00 00 00 00")
    t_hot = rig.t_s
    rig.send(t_hot, 0x601, clear)  # still hot: answered, but the node stays in FAULT
    assert rig.bank.states()[1] is NodeState.FAULT
    rig.run_until(t_hot + 0.2)  # cooled below the limit: the live flag drops, FAULT stays
    assert rig.frames(0x281)[-1][1][:2] == H("03 00")
    rig.send(rig.t_s, 0x601, clear)
    assert rig.bank.states()[1] is NodeState.DISABLED
