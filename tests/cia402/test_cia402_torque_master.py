"""The ``canopen`` library's BaseNode402 drives profile torque and cyclic synchronous torque.

Against the in-process daemon in lockstep on python-can's virtual bus (as
test_cia402_master.py); the physics shows in the ground truth (zenoh): a torque step accelerates
a lifted wheel at the motor law's rate, 0x6077 reports the model's torque, a target above 0x6072
is clamped and counted, a cst torque beyond traction makes the wheel slip and one beyond the
bridge's current limit holds the current at it.
"""

from __future__ import annotations

import pytest

canopen = pytest.importorskip("canopen")

from omnid.physics import RobotParams  # noqa: E402
from tests.cia402.canopen_master import QUIET_S, Master  # noqa: E402
from tests.cia402.test_cia402_master import START_TIMEOUT_S, wait_sim  # noqa: E402

#: the paper motor: k_t 0.0302 N m/A; 0x6076 = 165 mN m, 0x6075 = 5480 mA
KT, RATED_NM, RATED_A = 0.0302, 0.165, 5.48


def _enable(master: Master, node: canopen.BaseNode402, op_mode: str) -> None:
    for n in master.nodes:
        n.nmt.state = "OPERATIONAL"
    master.start_sync()
    for n in master.nodes:  # reads every node's PDO configuration (the cycle's TPDOs)
        n.setup_402_state_machine()
    node.op_mode = op_mode  # checks 0x6502, writes 0x6060, waits for 0x6061
    node.state = "OPERATION ENABLED"


def test_profile_torque_step_clamp_and_the_model_behind_it(omnid_emulator) -> None:  # type: ignore[no-untyped-def]
    emu = omnid_emulator(
        profile="cia402",
        start_timeout_s=START_TIMEOUT_S,
        sets=["robot.normal_forces_n=[0.0, 55.0, 55.0]"],  # wheel 1 in the air
    )
    master = Master(emu.bus_kwargs)
    try:
        node = master.nodes[0]
        _enable(master, node, "PROFILED TORQUE")
        assert node.op_mode == "PROFILED TORQUE"
        node.sdo["Torque slope"].raw = 1_000_000  # a step: rated torque in 1 ms
        node.sdo["Target torque"].raw = 100  # 10 % of rated: 16.5 mN m
        wait_sim(emu, 0.02)
        a = emu.ground_truth()
        wait_sim(emu, 0.2)
        b = emu.ground_truth()
        # lockstep: no SYNC, no time; the reads below see the robot as it is (on a busy machine
        # the SDO round trips would otherwise let the free wheel run on towards its no-load speed)
        master.stop_sync()
        master.cycle_tpdos.wait_quiet(QUIET_S)
        p = RobotParams()
        g = p.drivetrain.total_ratio
        wa, wb = a.wheels[0].wheel_radps * g, b.wheels[0].wheel_radps * g
        friction = p.drivetrain.bearing_friction_nm / g
        friction += p.drivetrain.viscous_friction_nm_s_per_rad / g**2 * 0.5 * (wa + wb)
        law = (0.1 * RATED_NM - friction) / p.motor_side_inertia_kg_m2
        assert (wb - wa) / (b.t_s - a.t_s) == pytest.approx(law, rel=0.01)
        assert b.wheels[0].current_a == pytest.approx(0.1 * RATED_NM / KT)
        # what the drive reports is what the model computed
        assert node.sdo["Torque actual value"].raw == round(
            KT * emu.ground_truth().wheels[0].current_a * 1e3 / RATED_NM
        )
        assert node.sdo["Torque actual value"].raw == 100
        assert node.sdo["Current actual value"].raw == round(b.wheels[0].current_a / RATED_A * 1e3)
        assert node.sdo["Torque demand"].raw == 100
        assert node.statusword & 0x0C00 == 0x0400  # target reached, no internal limit
        # above max torque: clamped, flagged and counted
        node.sdo["Max torque"].raw = 50
        node.sdo["Target torque"].raw = 100
        master.start_sync()
        wait_sim(emu, 0.02)
        master.stop_sync()
        master.cycle_tpdos.wait_quiet(QUIET_S)
        assert node.sdo["Torque demand"].raw == 50
        assert node.sdo["Torque actual value"].raw == 50
        assert node.statusword & 0x0C00 == 0x0800
        assert emu.counters()["node.torque_clamped"] == 1
    finally:
        master.close()


def test_cyclic_synchronous_torque_beyond_traction_slips(omnid_emulator) -> None:  # type: ignore[no-untyped-def]
    emu = omnid_emulator(profile="cia402", start_timeout_s=START_TIMEOUT_S)
    master = Master(emu.bus_kwargs)
    try:
        node = master.nodes[0]
        node.rpdo.read()
        rpdo = node.rpdo[2]
        rpdo.clear()
        rpdo.add_variable("Target torque")
        rpdo.trans_type = 1  # synchronous: takes effect at the next SYNC
        rpdo.enabled = True
        rpdo.save()
        _enable(master, node, "CYCLIC SYNCHRONOUS TORQUE")
        master.start_stepping(cycle_us=1000)
        p = RobotParams()
        cap = p.friction.mu_max * p.robot.normal_forces_n[0]
        rho = p.wheels.radius_m / p.drivetrain.total_ratio
        carried = rho * cap / p.drivetrain.efficiency * 1e3 / RATED_NM  # per mille
        target = round(1.8 * carried)
        for _ in range(80):  # 80 ms, one target per SYNC
            rpdo["Target torque"].raw = target
            rpdo.transmit()
            master.step()
        truth = emu.ground_truth()
        assert node.sdo["Torque demand"].raw == target
        assert node.sdo["Torque actual value"].raw == target
        assert node.statusword & 0x1000  # cst: the target torque is used
        wheel = truth.wheels[0]
        assert wheel.slip_mps > 10 * p.friction.slip_velocity_mps, truth.summary()
        assert wheel.force_n == pytest.approx(cap, rel=1e-6)  # traction saturated at mu N
        # a step to max torque 0x6072 (2000 per mille, 11.0 A): the bridge's limit holds 10 A
        limit_a = p.controller.current_limit_a
        assert limit_a < 2.0 * RATED_NM / KT
        for _ in range(20):
            rpdo["Target torque"].raw = 2000
            rpdo.transmit()
            master.step()
        wheel = emu.ground_truth().wheels[0]
        assert wheel.current_a == pytest.approx(limit_a, rel=1e-6), wheel
        assert node.sdo["Torque demand"].raw == 2000
        assert node.sdo["Torque actual value"].raw == round(KT * limit_a * 1e3 / RATED_NM)
        assert emu.counters().get("node.rpdo_ignored", 0) == 0
    finally:
        master.close()
