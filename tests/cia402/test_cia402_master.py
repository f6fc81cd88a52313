"""The ``canopen`` library as the master, against the emulator in lockstep on a virtual bus.

Time advances by 0x1006 (1 ms) per SYNC; the master's own SYNC producer drives it, as a CANopen
application does. Ground truth comes from telemetry (zenoh), as in every HIL test.
"""

from __future__ import annotations

import concurrent.futures
import os
import time

import pytest

canopen = pytest.importorskip("canopen")

from canopen.sdo import SdoAbortedError  # noqa: E402

from omnid.protocol.canopen.datatypes import DataType, size_bytes  # noqa: E402
from omnid.testing import Emulator  # noqa: E402
from tests.cia402.canopen_master import Master  # noqa: E402

#: objects whose value is live (measured, computed, or changed by the node): not the EDS default
LIVE = {0x1001, 0x1003, 0x6041, 0x603F, 0x6064, 0x606B, 0x606C, 0x6077, 0x6078, 0x2003}
LIVE |= {0x2004, 0x6079, 0x1010, 0x1011}
#: writable objects a write-back of the current value would change the behaviour of
SKIP_WRITE = {0x1010, 0x1011, 0x1003}


#: wall-time bounds of a whole drive and of the start (a slow VM runs the robot in slow motion)
DRIVE_TIMEOUT_S = float(os.environ.get("OMNID_CIA402_DRIVE_TIMEOUT_S", "60"))
from tests.cia402.conftest import START_TIMEOUT_S  # noqa: E402, F401 (re-exported)

#: how long the master waits for an EMCY (the VM's fault request over zenoh takes seconds)
EMCY_TIMEOUT_S = float(os.environ.get("OMNID_CIA402_EMCY_TIMEOUT_S", "10"))


def wait_sim(emu: Emulator, seconds: float) -> None:
    """Let ``seconds`` of simulated time pass (the master's SYNCs advance it)."""
    target = emu.ground_truth().t_s + seconds
    deadline = time.monotonic() + DRIVE_TIMEOUT_S
    while emu.ground_truth().t_s < target:
        assert time.monotonic() < deadline, "simulated time does not advance"
        time.sleep(0.02)


def test_bootup_nmt_and_heartbeat(master: Master) -> None:
    master.boot()
    master.start_sync()  # lockstep: heartbeats need time to pass
    node = master.nodes[1]
    assert node.nmt.wait_for_heartbeat(10) == "PRE-OPERATIONAL"
    node.nmt.state = "OPERATIONAL"
    assert master.wait_for_nmt(node, "OPERATIONAL") == "OPERATIONAL"
    node.nmt.state = "STOPPED"
    assert master.wait_for_nmt(node, "STOPPED") == "STOPPED"


def test_every_eds_object_over_sdo(master: Master) -> None:
    node = master.nodes[0]
    checked = 0
    for obj in node.object_dictionary.values():
        variables = [obj] if isinstance(obj, canopen.objectdictionary.ODVariable) else obj.values()
        for var in variables:
            raw = node.sdo.upload(var.index, var.subindex)
            checked += 1
            dt = DataType(var.data_type)
            if dt not in (DataType.VISIBLE_STRING, DataType.OCTET_STRING, DataType.DOMAIN):
                assert len(raw) == size_bytes(dt), (hex(var.index), var.subindex)
            if var.index not in LIVE and var.index not in (0x2000, 0x2001, 0x2002):
                assert var.decode_raw(raw) == var.default, (hex(var.index), var.subindex)
            if var.writable and var.index not in SKIP_WRITE:
                try:
                    node.sdo.download(var.index, var.subindex, raw)
                except SdoAbortedError as exc:  # the mapping of a valid PDO is locked
                    assert 0x1400 <= var.index < 0x1C00 and exc.code == 0x08000022
            elif not var.writable:
                with pytest.raises(SdoAbortedError) as err:
                    node.sdo.download(var.index, var.subindex, raw)
                assert err.value.code == 0x06010002
    assert checked > 150
    with pytest.raises(SdoAbortedError) as err:
        node.sdo.upload(0x5000, 0)
    assert err.value.code == 0x06020000


def test_segmented_transfers(master: Master) -> None:
    node = master.nodes[2]
    assert node.sdo[0x1008].raw == "omnid CiA 402 drive"
    node.sdo.download(0x1017, 0, (250).to_bytes(2, "little"), force_segment=True)
    assert node.sdo[0x1017].raw == 250


def test_tpdo_remap_save_and_store(master: Master) -> None:
    node = master.nodes[0]
    node.tpdo.read()
    assert [v.index for v in node.tpdo[1]] == [0x6041, 0x606C]
    tpdo3 = node.tpdo[3]
    tpdo3.clear()
    tpdo3.add_variable(0x6061)
    tpdo3.add_variable(0x2004)
    tpdo3.trans_type = 1
    tpdo3.enabled = True
    tpdo3.save()
    node.sdo[0x1010][1].raw = 0x65766173  # "save"
    master.boot()  # NMT reset node: the saved mapping comes back
    node.tpdo.read()
    assert [v.index for v in node.tpdo[3]] == [0x6061, 0x2004]
    node.nmt.state = "OPERATIONAL"
    master.start_sync()
    assert tpdo3.wait_for_reception(5) is not None
    assert tpdo3["Modes of operation display"].raw == 3


def test_drive_the_robot_to_2_0_0(emu: Emulator, master: Master) -> None:
    master.enable()
    assert all(n.state == "OPERATION ENABLED" for n in master.nodes)
    # the control loop runs on the SYNCs it sends: 10 ms cycles (0x1006), 100 Hz control
    master.start_stepping(cycle_us=10_000)
    t0_s = emu.ground_truth().t_s
    odo = master.drive_to_x(2.0, timeout_s=30.0)
    master.step(50)  # stand still for 0.5 s
    odo.update(master.positions())
    truth = emu.ground_truth()
    assert truth.pose.distance_to_m(2.0, 0.0) < 0.05, truth.summary()
    assert abs(truth.pose.heading_rad) < 0.05, truth.summary()
    assert truth.pose.distance_to_m(odo.x_m, odo.y_m) < 0.05, (odo.x_m, odo.y_m)
    assert [w.state for w in truth.wheels] == ["enabled"] * 3
    assert all(abs(w.motor_radps) < 1.0 for w in truth.wheels), truth.summary()
    # 2 m at 0.5 m/s with 0.3 m/s^2 ramps: about 5.7 s of robot time, not the 30 s timeout
    assert 4.0 < truth.t_s - t0_s < 15.0, truth.t_s - t0_s
    counters = emu.counters()
    assert counters["node.rx_sync"] > 400
    assert counters.get("node.rpdo_ignored", 0) == 0


def test_fault_emcy_and_reset_from_fault(emu: Emulator, master: Master) -> None:
    master.enable()
    node = master.nodes[1]
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        waiting = pool.submit(node.emcy.wait, 0x7305, EMCY_TIMEOUT_S)
        time.sleep(0.05)
        emu.fault("encoder_stuck", wheel=2)
        emcy = waiting.result()
    assert emcy is not None and emcy.register & 0x01
    node.check_statusword()
    assert node.state == "FAULT"
    assert node.sdo[0x603F].raw == 0x7305
    assert emu.ground_truth().wheels[1].state == "fault"
    emu.clear_fault("encoder_stuck", wheel=2)
    node.reset_from_fault()
    assert node.state == "OPERATION ENABLED"
    assert node.sdo[0x1003][1].raw == 0x7305


def test_cyclic_synchronous_velocity(emu: Emulator, master: Master) -> None:
    master.enable("CYCLIC SYNCHRONOUS VELOCITY")
    assert master.nodes[0].op_mode == "CYCLIC SYNCHRONOUS VELOCITY"
    master.set_rpm(master.body_rpm(0.0, 0.0, 1.0))  # turn on the spot at 1 rad/s
    wait_sim(emu, 1.5)
    truth = emu.ground_truth()
    assert truth.twist.omega_radps == pytest.approx(1.0, abs=0.1), truth.summary()
