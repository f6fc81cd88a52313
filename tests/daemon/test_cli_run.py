"""``omnid run`` as users start it: a real process and signals, and the missing-vcan0 message."""

from __future__ import annotations

import errno
import os
import signal
import socket
import subprocess
import sys
import time

import can
import pytest

from omnid.cli import exit_code, main
from omnid.daemon.busio import BusAttachError
from omnid.daemon.runner import run_daemon
from tests.daemon.daemon_harness import make_setup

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
def test_signal_stops_gracefully_within_1_s(sig: signal.Signals, channel: str) -> None:
    proc = start(["--interface", "virtual", "--channel", channel])
    try:
        head = wait_for_line(proc, f"omnid run: bus virtual:{channel}")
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


def kernel_has_socketcan() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except OSError as exc:
        if exc.errno == errno.EAFNOSUPPORT:
            return False
    return True


@pytest.mark.skipif(kernel_has_socketcan(), reason="this kernel has SocketCAN (the VM tier)")
def test_socketcan_without_kernel_can_names_the_alternatives() -> None:
    """For real: on a kernel without AF_CAN, advice that can work there, exit 1, no traceback."""
    proc = start(["--interface", "socketcan", "--channel", "vcan0"])
    _, err = proc.communicate(timeout=START_TIMEOUT_S)
    assert proc.returncode == 1, err
    assert "omnid run: error: " in err
    assert "this kernel has no SocketCAN support ([Errno 97]" in err
    assert "--interface virtual --channel vcan0" in err
    assert "omnid simulate" in err and "scripts/vm-test" in err
    assert "setup-vcan" not in err and "Traceback" not in err


def test_missing_interface_names_setup_vcan(channel: str) -> None:
    """A kernel with CAN but no such interface (python-can raises ENODEV): create it."""

    def open_bus() -> can.BusABC:
        raise OSError(errno.ENODEV, "No such device")

    setup = make_setup(channel, ['bus.interface="socketcan"'], bus_factory=open_bus)
    with pytest.raises(BusAttachError) as caught:
        run_daemon(setup, install_signals=False)
    err = str(caught.value)
    assert exit_code(caught.value) == 1
    assert f"cannot open SocketCAN interface {channel!r} ([Errno 19] No such device)" in err
    assert f"sudo scripts/setup-vcan {channel}" in err and "--interface virtual" in err


def test_bad_bus_arg_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["run", "--preset", "none", "--no-telemetry", "--interface", "virtual"]
        + ["--bus-arg", "no-equals-sign"]
    )
    assert code == 2
    assert "--bus-arg" in capsys.readouterr().err
