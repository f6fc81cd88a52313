"""The ``canopen`` library's BaseNode402 drives pp, csp and hm against the emulator (lockstep).

The library's own calls do the work (``op_mode``, ``state``, ``controlword``, PDO remapping
with ``save()``, ``homing()``); the ground truth from telemetry shows the wheel really went
where the drive says it is.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator

import pytest

canopen = pytest.importorskip("canopen")

from canopen.profiles.p402 import BaseNode402  # noqa: E402
from canopen.sdo import SdoAbortedError  # noqa: E402

from omnid.physics.geometry import body_to_motor_radps  # noqa: E402
from omnid.testing import Emulator  # noqa: E402
from tests.cia402.canopen_master import CYCLE_US, Master  # noqa: E402
from tests.cia402.test_cia402_master import (  # noqa: E402
    DRIVE_TIMEOUT_S,
    wait_sim,
)

COUNTS_PER_REV = 2000
WINDOW = 20  #: position window 0x6067 (EDS default), increments
RAD_PER_S_TO_RPM = 60.0 / 6.283185307179586


@contextlib.contextmanager
def stepping_sync(master: Master) -> Iterator[None]:
    """A SYNC producer that never outruns the daemon: each SYNC waits for the last one's TPDOs.

    The library's ``homing()`` reads the statusword from the next TPDOs after its controlword;
    a free-running producer ahead of a loaded machine's daemon would hand it stale ones.
    """
    stop = threading.Event()
    errors: list[BaseException] = []

    def run() -> None:
        try:
            while not stop.is_set():
                master.step()
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    thread = threading.Thread(target=run, name="stepping-sync", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
    assert not errors, errors


@contextlib.contextmanager
def enabled(master: Master, op_mode: str) -> Iterator[None]:
    """NMT operational, PDO set-up, then under :func:`stepping_sync` the library's 402 state
    machine to operation enabled in ``op_mode``; the SYNCs go on inside the block."""
    for node in master.nodes:
        node.nmt.state = "OPERATIONAL"
        node.setup_402_state_machine()  # reads the PDO configuration: the TPDOs are heard
    master.set_cycle(CYCLE_US)  # 1 ms; the VM tier sets 10 ms (fewer SYNCs, same motion)
    with stepping_sync(master):
        for node in master.nodes:
            node.op_mode = op_mode
            node.state = "OPERATION ENABLED"
        yield


def wait_status(node: object, mask: int, value: int) -> int:
    """Statusword from the node's TPDO1 until ``sw & mask == value`` (wall-time bound)."""
    deadline = time.monotonic() + DRIVE_TIMEOUT_S
    while True:
        sw = int(node.check_statusword())  # type: ignore[attr-defined]
        if sw & mask == value:
            return sw
        assert time.monotonic() < deadline, hex(sw)


def test_profile_position_set_point_handshake(emu: Emulator, master: Master) -> None:
    with enabled(master, "PROFILED POSITION"):
        profile_position_move(emu, master.nodes[0])


def profile_position_move(emu: Emulator, node: BaseNode402) -> None:
    assert node.op_mode == "PROFILED POSITION"
    start = int(node.sdo["Position actual value"].raw)
    assert start == emu.ground_truth().wheels[0].encoder_count
    node.sdo["Profile velocity"].raw = 1500
    node.sdo["Target position"].raw = start + 15000
    node.controlword = 0x1F  # new set-point
    wait_status(node, 0x1000, 0x1000)  # set-point acknowledge
    node.controlword = 0x0F
    peak_rpm = 0.0
    deadline = time.monotonic() + DRIVE_TIMEOUT_S
    while node.check_statusword() & 0x1400 != 0x0400:  # until ack low, target reached
        wheel = emu.ground_truth().wheels[0]
        peak_rpm = max(peak_rpm, abs(wheel.motor_radps) * RAD_PER_S_TO_RPM)
        assert time.monotonic() < deadline
    truth = emu.ground_truth().wheels[0]
    assert abs(truth.encoder_count - start - 15000) <= WINDOW, truth
    assert abs(int(node.sdo["Position actual value"].raw) - start - 15000) <= WINDOW
    # the trapezoid: up to the profile velocity, never beyond it (samples of the true speed)
    assert 500.0 < peak_rpm <= 1500 * 1.05, peak_rpm
    assert emu.counters().get("node.following_errors", 0) == 0
    with pytest.raises(SdoAbortedError) as err:  # a mode 0x6502 does not list: refused, counted
        node.sdo["Modes of operation"].raw = 2
    assert err.value.code == 0x06090030
    with pytest.raises(SdoAbortedError) as err:
        node.sdo["Homing method"].raw = 17
    assert err.value.code == 0x06090030
    counters = emu.counters()
    assert counters["node.rejected_op_mode"] == counters["node.rejected_homing_method"] == 1


def test_cyclic_synchronous_position_rpdo_per_sync(emu: Emulator, master: Master) -> None:
    node = master.nodes[1]
    node.rpdo.read()
    rpdo = node.rpdo[2]  # RPDO2: the target position, taken at each SYNC
    rpdo.clear()
    rpdo.add_variable(0x607A)
    rpdo.trans_type = 1
    rpdo.enabled = True
    rpdo.save()
    start = int(node.sdo["Position actual value"].raw)
    node.sdo["Target position"].raw = start
    with enabled(master, "CYCLIC SYNCHRONOUS POSITION"):
        assert node.op_mode == "CYCLIC SYNCHRONOUS POSITION"
    master.set_cycle(10_000)  # 10 ms cycles: the drive interpolates over 10 ticks
    worst = 0
    cycles = 100  # 1 s: a ramp of 12,000 increments (360 rpm), then hold
    for k in range(cycles + 30):
        goal = start + 12_000 * min(k, cycles) // cycles
        rpdo["Target position"].raw = goal
        rpdo.transmit()
        master.step()
        actual = int(node.tpdo[2]["Position actual value"].raw)
        worst = max(worst, abs(actual - goal))
    truth = emu.ground_truth().wheels[1]
    assert abs(truth.encoder_count - start - 12_000) <= WINDOW, truth
    assert worst < 2000  # within the following error window 0x6065 all along
    assert int(node.tpdo[1]["Statusword"].raw) & 0x3000 == 0x1000  # following, no error
    assert emu.counters().get("node.following_errors", 0) == 0


@pytest.mark.parametrize(("method", "direction"), [(34, 1), (33, -1), (37, 0)])
def test_homing_with_the_library(
    emu: Emulator, master: Master, method: int, direction: int
) -> None:
    node = master.nodes[2]
    node.TIMEOUT_HOMING_DEFAULT = DRIVE_TIMEOUT_S
    with enabled(master, "PROFILED VELOCITY"):
        node.rpdo[1]["Target velocity"].raw = 700  # somewhere off an index first
        node.rpdo[1].transmit()
        wait_sim(emu, 0.2)
        node.rpdo[1]["Target velocity"].raw = 0
        node.rpdo[1].transmit()
        wait_status(node, 0x1000, 0x1000)  # speed zero
        start = emu.ground_truth().wheels[2].encoder_count
        node.sdo["Homing method"].raw = method
        node.sdo["Home offset"].raw = 500
        node.sdo["Homing speeds"]["Speed during search for zero"].raw = 120
        assert node.homing() is True
        assert node.is_homed()
    time.sleep(0.1)  # lockstep: time stands while no SYNC comes
    truth = emu.ground_truth().wheels[2]
    if direction:
        index = (start // COUNTS_PER_REV + (1 if direction > 0 else 0)) * COUNTS_PER_REV
        assert abs(truth.encoder_count - index) <= WINDOW, (start, truth.encoder_count)
        assert int(node.sdo["Position actual value"].raw) == 500 + truth.encoder_count - index
    else:  # here: where the wheel stood at the start (it may creep before the start)
        assert abs(truth.encoder_count - start) <= WINDOW
        actual = int(node.sdo["Position actual value"].raw)
        assert abs(actual - 500 - (truth.encoder_count - start)) <= WINDOW


def test_drive_the_robot_2_m_in_csp(emu: Emulator, master: Master) -> None:
    """The robot's 2 m straight line as a csp master drives it: each 10 ms cycle the three
    wheels' target positions from the inverse kinematics of a trapezoid along x (0.5 m/s,
    0.3 m/s^2), sent in RPDO2 before the SYNC; the ground truth shows where the robot went."""
    per_m = [float(w) / master.rad_per_count for w in body_to_motor_radps(master.params, 1.0, 0, 0)]
    starts = []
    for node in master.nodes:
        node.rpdo.read()
        rpdo = node.rpdo[2]
        rpdo.clear()
        rpdo.add_variable(0x607A)
        rpdo.trans_type = 1
        rpdo.enabled = True
        rpdo.save()
        starts.append(int(node.sdo["Position actual value"].raw))
        node.sdo["Target position"].raw = starts[-1]
    with enabled(master, "CYCLIC SYNCHRONOUS POSITION"):
        pass
    master.set_cycle(10_000)
    t0_s = emu.ground_truth().t_s
    v_mps, a_mps2, goal_m, cycle_s = 0.5, 0.3, 2.0, 0.01
    ramp_s = v_mps / a_mps2
    total_s = ramp_s + goal_m / v_mps
    for k in range(1, round(total_s / cycle_s) + 50):
        t = min(k * cycle_s, total_s)
        x = trapezoid_m(t, v_mps, a_mps2, total_s)
        for node, start, counts in zip(master.nodes, starts, per_m, strict=True):
            node.rpdo[2]["Target position"].raw = start + round(x * counts)
            node.rpdo[2].transmit()
        master.step()
    truth = emu.ground_truth()
    assert truth.pose.distance_to_m(2.0, 0.0) < 0.05, truth.summary()
    assert abs(truth.pose.heading_rad) < 0.05, truth.summary()
    assert 5.0 < truth.t_s - t0_s < 7.0, truth.t_s - t0_s  # 5.67 s of motion, 0.5 s at rest
    assert all(abs(w.motor_radps) < 1.0 for w in truth.wheels), truth.summary()
    counters = emu.counters()
    assert counters.get("node.following_errors", 0) == 0
    assert counters.get("node.rpdo_ignored", 0) == 0


def trapezoid_m(t_s: float, v_mps: float, a_mps2: float, total_s: float) -> float:
    """Distance along a symmetric trapezoid at ``t_s`` (ramps of ``v/a``, ends at ``total_s``)."""
    ramp_s = v_mps / a_mps2
    if t_s < ramp_s:
        return 0.5 * a_mps2 * t_s**2
    if t_s <= total_s - ramp_s:
        return v_mps * (t_s - 0.5 * ramp_s)
    left_s = total_s - t_s
    return v_mps * (total_s - ramp_s) - 0.5 * a_mps2 * left_s**2
