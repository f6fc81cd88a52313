"""Profile torque (tq, 4) and cyclic synchronous torque (cst, 10): objects and physics.

SDO rows are (client -> server data on 0x601, server -> client data on 0x581) from CiA 301's
expedited layout; object types and units from CiA 402 (0x6071 INT16, 0x6072 UINT16, 0x6074
INT16, 0x6076 UINT32 mN m, 0x6087 UINT32 per mille/s). The drive's effect is checked in the
physics (the Robots state), against the motor law.
"""

from __future__ import annotations

import pytest

from omnid.physics import MODE_SPEED, MODE_TORQUE, RobotParams
from tests.cia402.cia402_rig import Rig, h
from tests.cia402.test_cia402_drive import cw, enable, sw

OBJECTS = [
    # target torque 0x6071 INT16 (0x4B: 2 bytes), 0 at boot
    ("40 71 60 00 00 00 00 00", "4B 71 60 00 00 00 00 00"),
    # max torque 0x6072 UINT16 = 2000 per mille
    ("40 72 60 00 00 00 00 00", "4B 72 60 00 D0 07 00 00"),
    # torque demand 0x6074 INT16
    ("40 74 60 00 00 00 00 00", "4B 74 60 00 00 00 00 00"),
    # motor rated torque 0x6076 UINT32 = k_t 0.0302 N m/A x 0x6075 5480 mA = 165 mN m
    ("40 76 60 00 00 00 00 00", "43 76 60 00 A5 00 00 00"),
    ("40 75 60 00 00 00 00 00", "43 75 60 00 68 15 00 00"),
    # torque slope 0x6087 UINT32 = 10000 per mille/s
    ("40 87 60 00 00 00 00 00", "43 87 60 00 10 27 00 00"),
    # target torque -300 (0xFED4), 2 bytes indicated (0x2B)
    ("2B 71 60 00 D4 FE 00 00", "60 71 60 00 00 00 00 00"),
    ("40 71 60 00 00 00 00 00", "4B 71 60 00 D4 FE 00 00"),
    # 4 bytes indicated for a 2-byte object: 0x06070012 length too high
    ("23 71 60 00 2C 01 00 00", "80 71 60 00 12 00 07 06"),
    # torque demand is read-only: 0x06010002
    ("2B 74 60 00 01 00 00 00", "80 74 60 00 02 00 01 06"),
    # a torque slope of 0 is below the EDS low limit: 0x06090032
    ("23 87 60 00 00 00 00 00", "80 87 60 00 32 00 09 06"),
    # modes 4 and 10 are taken, vl (2) is not supported: 0x06090030
    ("2F 60 60 00 04 00 00 00", "60 60 60 00 00 00 00 00"),
    ("40 61 60 00 00 00 00 00", "4F 61 60 00 04 00 00 00"),
    ("2F 60 60 00 0A 00 00 00", "60 60 60 00 00 00 00 00"),
    ("40 61 60 00 00 00 00 00", "4F 61 60 00 0A 00 00 00"),
    ("2F 60 60 00 02 00 00 00", "80 60 60 00 30 00 09 06"),
    # supported drive modes 0x6502: bit 3 tq and bit 9 cst among them
    ("40 02 65 00 00 00 00 00", "43 02 65 00 ED 03 00 00"),
]


def test_torque_objects_table(rig: Rig) -> None:
    for request, answer in OBJECTS:
        assert rig.sdo(1, request) == h(answer), request


def _booted(robot: RobotParams | None = None) -> Rig:
    rig = Rig(robot=robot or RobotParams())
    rig.boot()
    return rig


def _lifted() -> Rig:
    """Wheel 1 in the air: its motor feels only k_t I and the bearing friction."""
    return _booted(RobotParams().replace(**{"robot.normal_forces_n": (0.0, 55.0, 55.0)}))


def _int16(rig: Rig, index: int) -> int:
    answer = rig.sdo(1, f"40 {index & 0xFF:02X} {index >> 8:02X} 00 00 00 00 00")
    assert answer[:4] == bytes([0x4B, index & 0xFF, index >> 8, 0])
    return int.from_bytes(answer[4:6], "little", signed=True)


def _tq(rig: Rig, target: int) -> None:
    assert rig.sdo(1, "2F 60 60 00 04 00 00 00") == h("60 60 60 00 00 00 00 00")
    enable(rig)
    raw = (target & 0xFFFF).to_bytes(2, "little").hex(" ")
    assert rig.sdo(1, f"2B 71 60 00 {raw} 00 00") == h("60 71 60 00 00 00 00 00")


def test_profile_torque_ramps_at_the_slope_and_the_wheel_follows_the_motor_law() -> None:
    rig = _lifted()
    p = rig.robot
    kt, rated_nm = p.motor.torque_constant_nm_per_a, 0.165
    _tq(rig, 300)
    rig.tick(10)  # 10 ms at 10000 per mille/s: 100 per mille
    assert _int16(rig, 0x6074) == 100
    assert rig.view.mode(0) == MODE_TORQUE
    assert rig.view.target_current_a(0) == pytest.approx(0.1 * rated_nm / kt)
    # the physics ran the last period on the demand of the period before (90 per mille)
    assert rig.robots.current_a[0, 0] == pytest.approx(0.09 * rated_nm / kt)
    assert _int16(rig, 0x6077) == round(kt * rig.robots.current_a[0, 0] * 1e3 / rated_nm) == 90
    assert _int16(rig, 0x6078) == round(rig.robots.current_a[0, 0] * 1e6 / 5480)
    assert not sw(rig) & 0x0400  # still ramping
    rig.tick(30)
    assert _int16(rig, 0x6074) == 300 and _int16(rig, 0x6077) == 300
    assert sw(rig) & 0x0400 and not sw(rig) & 0x0800  # target reached, no limit
    # the lifted wheel accelerates at (k_t I - friction) / J
    w0 = float(rig.robots.motor_radps[0, 0])
    rig.tick(50)
    w1 = float(rig.robots.motor_radps[0, 0])
    g = p.drivetrain.total_ratio
    friction = p.drivetrain.bearing_friction_nm / g
    friction += p.drivetrain.viscous_friction_nm_s_per_rad / g**2 * 0.5 * (w0 + w1)
    law = (kt * 0.3 * rated_nm / kt - friction) / p.motor_side_inertia_kg_m2
    assert (w1 - w0) / 0.05 == pytest.approx(law, rel=2e-3)


def test_a_target_above_max_torque_is_clamped_counted_and_flagged() -> None:
    rig = _lifted()
    assert rig.sdo(1, "2B 72 60 00 C8 00 00 00") == h("60 72 60 00 00 00 00 00")  # 200
    _tq(rig, 500)
    rig.run(0.1)
    assert _int16(rig, 0x6074) == 200 and _int16(rig, 0x6077) == 200
    status = sw(rig)
    assert status & 0x0800 and not status & 0x0400  # internal limit; the target is not reached
    assert rig.bank.counters["torque_clamped"] == 1
    # a target within the limit clears the flag and is reached
    assert rig.sdo(1, "2B 71 60 00 96 00 00 00") == h("60 71 60 00 00 00 00 00")  # 150
    rig.run(0.02)
    assert sw(rig) & 0x0C00 == 0x0400
    assert rig.bank.counters["torque_clamped"] == 1


def test_a_torque_beyond_traction_slips() -> None:
    rig = _booted()
    p = rig.robot
    rho = p.wheels.radius_m / p.drivetrain.total_ratio
    cap = p.friction.mu_max * p.robot.normal_forces_n[0]
    carried = rho * cap / p.drivetrain.efficiency * 1e3 / 0.165  # per mille
    assert rig.sdo(1, "23 87 60 00 A0 86 01 00") == h("60 87 60 00 00 00 00 00")  # 100000/s
    _tq(rig, round(1.8 * carried))
    rig.run(0.08)
    assert _int16(rig, 0x6077) == round(1.8 * carried)  # the bridge delivers it all
    assert rig.robots.slip_mps[0, 0] > 10 * p.friction.slip_velocity_mps
    assert rig.robots.force_n[0, 0] == pytest.approx(cap)
    # within traction: no such slip
    rig2 = _booted()
    _tq(rig2, round(0.5 * carried))
    rig2.run(0.08)
    assert abs(rig2.robots.slip_mps[0, 0]) < p.friction.slip_velocity_mps


def test_cyclic_synchronous_torque_takes_the_target_at_sync() -> None:
    rig = _lifted()
    assert rig.sdo(1, "2F 60 60 00 0A 00 00 00") == h("60 60 60 00 00 00 00 00")
    rig.start()
    enable(rig)
    assert rig.sdo(1, "2B 71 60 00 C8 00 00 00") == h("60 71 60 00 00 00 00 00")  # 200
    rig.tick(3)
    assert _int16(rig, 0x6074) == 0  # waits for the SYNC
    rig.sync()
    rig.tick()
    assert _int16(rig, 0x6074) == 200  # at once, no ramp
    assert sw(rig) & 0x1000  # the target torque is used
    cw(rig, 0x010F)  # halt: zero torque at once
    rig.tick()
    assert _int16(rig, 0x6074) == 0 and not sw(rig) & 0x1000


def test_halt_ramps_the_torque_to_zero_and_quick_stop_brakes_with_speed_control() -> None:
    rig = _lifted()
    _tq(rig, 300)
    rig.run(0.1)
    cw(rig, 0x010F)
    rig.tick(10)
    assert _int16(rig, 0x6074) == 200  # down at the slope
    rig.tick(20)
    assert _int16(rig, 0x6074) == 0
    assert not sw(rig) & 0x0400  # halted, but the wheel still coasts
    spinning = float(rig.robots.motor_radps[0, 0])
    assert spinning > 50.0
    cw(rig, 0x000F)
    cw(rig, 0x0002)  # quick stop (option 2: quick stop deceleration, then disabled)
    assert rig.view.mode(0) == MODE_SPEED
    rig.run(0.5)
    assert sw(rig) & 0x6F == 0x40  # switch on disabled after the stop
    assert abs(float(rig.robots.motor_radps[0, 0])) < 0.05 * spinning


def test_each_wheel_converts_with_its_own_torque_constant() -> None:
    kt = (0.0300, 0.0302, 0.0330)
    rig = _booted(RobotParams().replace(**{"motor.torque_constant_nm_per_a": kt}))
    rated = [round(k * 5480) for k in kt]
    for node, mnm in zip((1, 2, 3), rated, strict=True):
        assert rig.sdo(node, "40 76 60 00 00 00 00 00") == h(
            f"43 76 60 00 {mnm.to_bytes(4, 'little').hex(' ')}"
        )
    for node in (1, 3):
        assert rig.sdo(node, "2F 60 60 00 04 00 00 00") == h("60 60 60 00 00 00 00 00")
        for value in (0x06, 0x07, 0x0F):
            assert rig.sdo(node, f"2B 40 60 00 {value:02X} 00 00 00")[0] == 0x60
        assert rig.sdo(node, "2B 71 60 00 64 00 00 00")[0] == 0x60  # 100 per mille
    rig.run(0.05)
    for wheel in (0, 2):
        amps = 0.1 * rated[wheel] * 1e-3 / kt[wheel]
        assert rig.robots.current_a[0, wheel] == pytest.approx(amps)
        torque = kt[wheel] * rig.robots.current_a[0, wheel]
        assert torque == pytest.approx(0.1 * rated[wheel] * 1e-3)
