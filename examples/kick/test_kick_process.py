"""The striker as the robot runs it: its own process and clock, vision and localisation over
zenoh from a child ``omnid run`` in real time (on vcan with ``--omnid-interface socketcan``,
over socketcand where the kernel has no CAN); the test asks the emulator where the ball went.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from test_kick_hil import FIELD

from omnid.testing import Emulator

HERE = Path(__file__).resolve().parent


def test_the_striker_in_its_own_process_scores_against_omnid_run(omnid_emulator) -> None:
    emu: Emulator = omnid_emulator(
        preset="paper",
        process=True,
        lockstep=False,
        sets=(*FIELD, "ball.start_x_m=8.0", "ball.start_y_m=0.5"),
    )
    kwargs = dict(emu.bus_kwargs)
    argv = [sys.executable, str(HERE / "kick.py"), "--seconds", "30"]
    argv += ["--interface", str(kwargs.pop("interface")), "--channel", str(kwargs.pop("channel"))]
    argv += ["--zenoh", f"tcp/127.0.0.1:{emu.zenoh_port}"]  # type: ignore[attr-defined]
    for key, value in kwargs.items():
        argv += ["--bus-arg", f"{key}={value}"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert json.loads(done.stdout.splitlines()[-1])["kicked"] is True
    emu.advance(2.0)  # the ball's flight
    goals = [e for e in emu.events() if e["kind"] == "goal"]
    assert [g["value"] for g in goals] == [1.0], emu.world()["ball"]
