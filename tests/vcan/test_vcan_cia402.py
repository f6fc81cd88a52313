"""The CANopen profile on a real vcan: the ``canopen`` library as master in the test process,
``omnid run --profile cia402 --lockstep`` as a child process (the plugin's --omnid-process), the
ground truth over zenoh; candump records the exchange (the README's capture comes from it)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from omnid.physics import RobotParams, body_to_motor_radps
from tests.support import progress
from tests.vcan.vcan_harness import Candump

pytestmark = pytest.mark.vcan

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = float(os.environ.get("OMNID_VCAN_CIA402_TIMEOUT_S", "1200"))
#: the library's tests run against the child daemon on vcan0: fault / EMCY / reset from fault,
#: and the robot's 2 m line in csp (NMT, SDO set-up, RPDO and TPDO over SYNC, the position
#: interpolated between SYNCs). The csp loop steps on the SYNCs it sends, so the VM's slowness
#: changes its wall time only. Each test starts its own child daemon (70 s in the emulated VM)
#: and the pv drive took 134 s more, so the other library tests (boot-up and heartbeat, pv,
#: pp, homing, the torque modes) run in the fast tier only; this capture still shows the
#: boot-up and heartbeats. (In one VM run the pp and homing tests' ground-truth queries, sent
#: while a thread sent SYNCs back to back, got no answer within 30 s.)
TESTS = (
    "test_cia402_master.py::test_fault_emcy_and_reset_from_fault",
    "test_cia402_position_master.py::test_drive_the_robot_2_m_in_csp",
)


def test_canopen_master_drives_the_robot_on_vcan(
    vcan0: str, capture: Callable[[str], Candump], artifacts: Path, request: pytest.FixtureRequest
) -> None:
    pytest.importorskip("canopen")
    dump = capture(vcan0)
    argv = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "--rootdir",
        str(ROOT),
        "--omnid-interface",
        "socketcan",
        "--omnid-channel",
        vcan0,
        "--omnid-process",
        "--durations=0",
        *(str(ROOT / "tests" / "cia402" / name) for name in TESTS),
    ]
    env = {
        **os.environ,
        "OMNID_CIA402_DRIVE_TIMEOUT_S": "900",
        # the emulated VM handles about 8 SYNCs of 10 ms robot time per second when the host
        # is busy (a candump of a 20 Hz SYNC showed the backlog growing until SDO answers
        # took > 15 s): the library's SYNC producer at 5 Hz; the drive steps its own SYNCs
        "OMNID_CIA402_SYNC_PERIOD_S": "0.2",
        "OMNID_CIA402_CYCLE_US": "10000",
        "OMNID_CIA402_SDO_TIMEOUT_S": "15.0",
        "OMNID_CIA402_STATE_TIMEOUT_S": "30.0",
        "OMNID_CIA402_EMCY_TIMEOUT_S": "300",
        "OMNID_CIA402_QUIET_S": "2.0",
        "OMNID_CIA402_CYCLE_TIMEOUT_S": "60",
        "OMNID_CIA402_START_TIMEOUT_S": os.environ.get("OMNID_VCAN_START_TIMEOUT_S", "600"),
    }
    with progress.reporting(request, f"child pytest of {len(TESTS)} CiA 402 tests"):
        done = subprocess.run(argv, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    (artifacts / "pytest.log").write_text(done.stdout + done.stderr)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert f"{len(TESTS)} passed" in done.stdout, done.stdout[-2000:]
    frames = dump.stop()
    ids = {f.can_id for f in frames}
    # NMT, SYNC, RPDO2, TPDO1/2, SDO both ways, heartbeat and boot-up, EMCY of the fault test
    for can_id in (0x000, 0x080, 0x301, 0x181, 0x281, 0x601, 0x581, 0x701, 0x082):
        assert can_id in ids, hex(can_id)
    bootups = [f for f in frames if f.can_id == 0x701 and f.data == b"\x00"]
    assert bootups, "no boot-up message of node 1"
    # the csp drive: each node's target position in RPDO2 (bytes 0..3, counts) moves by its
    # wheel's share of the 2 m line (the two front wheels' several thousand counts, the rear one
    # stands still), as the inverse kinematics says
    params = RobotParams()
    rad_per_count = 2.0 * math.pi / (params.encoder.lines_per_rev * params.encoder.quadrature)
    for node, radps in enumerate(body_to_motor_radps(params, 2.0, 0.0, 0.0), start=1):
        targets = [
            int.from_bytes(f.data[0:4], "little", signed=True)
            for f in frames
            if f.can_id == 0x300 + node
        ]
        assert targets, f"no RPDO2 of node {node}"
        moved, expected = targets[-1] - targets[0], float(radps) / rad_per_count
        assert abs(moved - expected) <= 0.01 * abs(expected) + 2, (node, moved, expected)
