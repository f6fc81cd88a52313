"""tests/support/progress.py: a long test's progress lines, every interval, past capture."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support import progress

ROOT = Path(__file__).resolve().parents[1]


def test_a_line_per_interval_with_the_current_phase(request: pytest.FixtureRequest) -> None:
    lines: list[str] = []
    with progress.reporting(request, "starting", every_s=0.05, write=lines.append) as report:
        time.sleep(0.18)
        report.phase = "driving"
        time.sleep(0.18)
    count = len(lines)
    time.sleep(0.12)
    assert len(lines) == count  # the block's end stops the lines
    assert 2 <= count <= 8, lines
    name = "test_a_line_per_interval_with_the_current_phase"
    pattern = re.compile(rf"progress: {name}: (starting|driving), 0 s")
    assert all(pattern.fullmatch(line) for line in lines), lines
    phases = [line.split(": ")[2].split(",")[0] for line in lines]
    switch = phases.index("driving")  # the phase as it is at each line
    assert switch >= 1 and phases == ["starting"] * switch + ["driving"] * (count - switch)


def test_no_line_for_a_step_shorter_than_the_interval(request: pytest.FixtureRequest) -> None:
    lines: list[str] = []
    with progress.reporting(request, "quick", every_s=30.0, write=lines.append):
        time.sleep(0.01)
    assert lines == []


def test_the_lines_reach_the_terminal_under_output_capture(tmp_path: Path) -> None:
    (tmp_path / "test_long.py").write_text(
        "import time\nfrom tests.support import progress\n"
        "def test_long(request):\n"
        "    print('captured, not shown')\n"
        "    with progress.reporting(request, 'waiting for the child', every_s=0.1) as r:\n"
        "        time.sleep(0.35)\n"
        "        r.phase = 'checking'\n"
        "        time.sleep(0.25)\n"
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:omnid"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    lines = [ln for ln in done.stdout.splitlines() if "progress:" in ln]
    assert "progress: test_long: waiting for the child, 0 s" in lines, done.stdout
    assert any(re.fullmatch(r"progress: test_long: checking, [01] s", ln) for ln in lines), lines
    assert "captured, not shown" not in done.stdout
