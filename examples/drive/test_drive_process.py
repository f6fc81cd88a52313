"""The drive program as the robot runs it: its own process, against ``omnid run`` in another.

The program is started by its command line (``drive.py --sync``: it produces the lockstep Syncs
itself), the emulator is a child ``omnid run`` (on vcan with ``--omnid-interface socketcan``, over
socketcand where the kernel has no CAN), and the test only asks the emulator where the robot went.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from omnid.testing import Emulator

HERE = Path(__file__).resolve().parent
GOAL_M = 1.0


def test_drive_program_in_its_own_process_reaches_the_goal(omnid_emulator) -> None:
    emu: Emulator = omnid_emulator(preset="paper", process=True)
    kwargs = dict(emu.bus_kwargs)
    argv = [sys.executable, str(HERE / "drive.py"), "--sync", "--distance", str(GOAL_M)]
    argv += ["--interface", str(kwargs.pop("interface")), "--channel", str(kwargs.pop("channel"))]
    for key, value in kwargs.items():
        argv += ["--bus-arg", f"{key}={value}"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    report = json.loads(done.stdout.splitlines()[-1])
    truth = emu.ground_truth()
    assert report["stopped"] is None, report
    assert abs(report["x_m"] - GOAL_M) < 0.002, report  # the program's own idea of the goal
    assert abs(truth.pose.x_m - GOAL_M) < 0.05, truth.summary()
    assert abs(truth.pose.x_m - report["x_m"]) < 0.05, truth.summary()
