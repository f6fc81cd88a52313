"""HIL tests of the drive program against omnid: the program is unchanged, omnid is the robot.

Lockstep: the emulator owns time; each 10 ms control cycle of the program is followed by
``emu.advance(0.01)``, so every run gives the same frames and the same result. The program's
clock is the simulation's. Run against vcan with ``pytest --omnid-interface socketcan
--omnid-channel vcan0``.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from drive import CYCLE_S, MODE_BRAKE, DriveProgram

from omnid.testing import Emulator


@pytest.fixture
def emu(omnid_emulator) -> Emulator:
    return omnid_emulator(preset="paper")


@pytest.fixture
def drive(emu: Emulator) -> Iterator[DriveProgram]:
    with emu.open_bus() as bus:
        yield DriveProgram(bus, clock=lambda: emu.time_s)


def run(emu: Emulator, drive: DriveProgram, seconds: float, until=None) -> None:
    """The program's 10 ms cycle, ``seconds`` of simulated time (or until ``until()``)."""
    for _ in range(round(seconds / CYCLE_S)):
        drive.step()
        emu.advance(CYCLE_S)
        if until is not None and until():
            return


def test_drives_two_metres_and_stops(emu: Emulator, drive: DriveProgram) -> None:
    drive.drive_to(2.0)
    run(emu, drive, 8.0, until=drive.at_goal)
    run(emu, drive, 0.5)  # stand still a moment
    truth = emu.ground_truth()
    assert drive.stopped is None
    assert drive.at_goal(), drive.report()
    assert truth.pose.distance_to_m(drive.odometry.x_m, drive.odometry.y_m) < 0.05, truth.summary()
    assert truth.pose.distance_to_m(2.0, 0.0) < 0.05, truth.summary()
    assert truth.twist.speed_mps < 0.03


def test_low_friction_carpet_odometry_over_reads(emu: Emulator, drive: DriveProgram) -> None:
    emu.friction(mu_max=0.1)
    drive.max_accel_mps2 = 3.0  # far more than 0.1 g of grip gives: the wheels spin
    drive.max_decel_mps2 = 0.3  # braking within the grip: no slip to cancel it out
    drive.drive_to(2.0)
    run(emu, drive, 8.0, until=drive.at_goal)
    run(emu, drive, 0.5)
    truth = emu.ground_truth()
    over_read_m = drive.odometry.x_m - truth.pose.x_m
    print(f"mu_max 0.1: odometry {drive.odometry.x_m:.3f} m, true {truth.pose.x_m:.3f} m")
    assert drive.at_goal(), drive.report()
    # measured: the odometry reads 2.000 m, the robot went 1.897 m (10 cm, 5 %), and it
    # turned and drifted sideways (the wheel loads are unequal), which odometry misses too
    assert 0.05 < over_read_m < 0.2, truth.summary()
    assert abs(truth.pose.y_m) > 0.1 > abs(drive.odometry.y_m), truth.summary()


def test_encoder_fault_stops_the_robot_within_50_ms(emu: Emulator, drive: DriveProgram) -> None:
    drive.drive_to(2.0)
    run(emu, drive, 1.5)
    assert drive.stopped is None and emu.ground_truth().twist.vx_mps > 0.4
    with emu.capture() as cap:
        fault_s = emu.time_s
        emu.fault("encoder_stuck", wheel=2)
        run(emu, drive, 0.2)
    brake = cap.first("command", node=1, after_s=fault_s, where=lambda f: f.mode == MODE_BRAKE)
    assert brake.t_s - fault_s <= 0.050
    assert drive.stopped is not None and "controller 2" in drive.stopped
    status = cap.first("status", node=2, after_s=fault_s, where=lambda f: f.errors & (1 << 5))
    assert status.t_s <= brake.t_s
    events = [e for e in emu.events() if e["kind"] == "control"]
    assert events[-1]["change"]["kind"] == "encoder_stuck"


def test_command_timeout_disables_nodes_and_the_program_recovers(
    emu: Emulator, drive: DriveProgram
) -> None:
    drive.drive_to(2.0)
    run(emu, drive, 1.0)
    emu.advance(0.2)  # the program pauses (a GC stall, a blocked thread): no commands
    paused = emu.ground_truth()
    assert [w.state for w in paused.wheels] == ["disabled"] * 3, paused.summary()
    assert all("command_timeout" in w.flags for w in paused.wheels)
    run(emu, drive, 8.0, until=drive.at_goal)
    run(emu, drive, 0.5)
    truth = emu.ground_truth()
    assert drive.stopped is None
    assert [w.state for w in truth.wheels] == ["enabled"] * 3
    assert truth.pose.distance_to_m(2.0, 0.0) < 0.05, truth.summary()
