"""The worked HIL example (examples/drive) on a real vcan, run by pytest with the plugin's
options as a team's CI runs it: the drive program in its own process and ``omnid run`` as
another (``test_drive_process.py``, ``--omnid-process``), on vcan0, in lockstep (so the slow VM
changes no result), the goal checked against the ground truth over zenoh.

The example's other tests (the emulator in the test process) run in the fast tier on the
``virtual`` bus: in the software-emulated VM each costs minutes and exercises no kernel path
that this one does not.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support import progress

pytestmark = pytest.mark.vcan

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "drive"
TIMEOUT_S = float(os.environ.get("OMNID_VCAN_HIL_TIMEOUT_S", "900"))
#: a child ``omnid run`` boots in 50-70 s in the emulated VM (numpy, numba, can imports and the
#: cached kernel's load are each about 30 times slower than on the host): the default 60 s failed
START_TIMEOUT_S = os.environ.get("OMNID_VCAN_START_TIMEOUT_S", "600")


def test_drive_example_passes_on_vcan(
    vcan0: str, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    target = EXAMPLE / "test_drive_process.py"
    argv = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "--rootdir",
        str(EXAMPLE.parents[1]),
        "--omnid-interface",
        "socketcan",
        "--omnid-channel",
        vcan0,
        "--omnid-process",
        "--omnid-start-timeout",
        START_TIMEOUT_S,
        str(target),
    ]
    with progress.reporting(request, f"child pytest of {target.relative_to(ROOT)}"):
        done = subprocess.run(argv, capture_output=True, text=True, timeout=TIMEOUT_S)
    (tmp_path / "pytest.log").write_text(done.stdout + done.stderr)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "1 passed" in done.stdout
