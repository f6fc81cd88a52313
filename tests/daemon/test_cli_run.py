"""``omnid run`` as users start it: a real process and signals, and the missing-vcan0 message."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from omnid.cli import main

START_TIMEOUT_S = 120.0  # imports and the physics JIT on a loaded machine


def start(args: list[str]) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("NOTIFY_SOCKET", None)
    return subprocess.Popen(
        [sys.executable, "-m", "omnid", "run", "--preset", "none", "--no-telemetry", *args],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=env,
    )


def wait_for_line(proc: subprocess.Popen[str], needle: str) -> list[str]:
    assert proc.stderr is not None
    lines = []
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if needle in line:
            return lines
    proc.kill()
    raise AssertionError(f"no {needle!r} in output: {''.join(lines)}")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_gracefully_within_1_s(sig: signal.Signals) -> None:
    proc = start(["--interface", "virtual", "--channel", "cli-test"])
    try:
        head = wait_for_line(proc, "omnid run: bus virtual:cli-test")
        assert "nodes 1,2,3" in head[-1] and "controller 1000 Hz" in head[-1]
        time.sleep(0.3)
        t0 = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=5)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert elapsed < 1.0, elapsed
    assert "counters:" in err and "ticks=" in err


def test_missing_vcan0_names_the_fix(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", "--preset", "none", "--channel", "vcan-absent9"])
    err = capsys.readouterr().err
    assert code == 1
    assert "vcan-absent9" in err and "scripts/setup-vcan" in err and "--interface virtual" in err


def test_bad_bus_arg_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["run", "--preset", "none", "--interface", "virtual", "--bus-arg", "no-equals-sign"]
    )
    assert code == 2
    assert "--bus-arg" in capsys.readouterr().err
