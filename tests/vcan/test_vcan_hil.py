"""The worked HIL example (examples/drive) on a real vcan: the same tests, run by pytest with
the plugin's options, once with the emulator in the test process on socketcan and once with
``omnid run`` as a child process on vcan0 (lockstep, so the slow VM changes no result).

The child-process run takes the two-metre test and the drive program as its own process
(``test_drive_process.py``: program and ``omnid run`` as two processes on vcan0); the other three
tests cost minutes of the software-emulated VM and exercise nothing the in-process run does not.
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


@pytest.mark.parametrize("process", [False, True], ids=["in-process", "child-process"])
def test_drive_example_passes_on_vcan(
    vcan0: str, process: bool, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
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
        *(["--omnid-process", "-k", "two_metres or own_process"] if process else []),
        str(EXAMPLE if process else EXAMPLE / "test_drive_hil.py"),
    ]
    with progress.reporting(request, f"child pytest of {Path(argv[-1]).relative_to(ROOT)}"):
        done = subprocess.run(argv, capture_output=True, text=True, timeout=TIMEOUT_S)
    (tmp_path / "pytest.log").write_text(done.stdout + done.stderr)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert ("2 passed" if process else "4 passed") in done.stdout
