"""``omnid run --interface virtual --foxglove`` as a process: a Foxglove client sees the robot
move while ``omnid drive`` commands node 1 through the daemon's socketcand server."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import time

from omnid.testing.child import free_port
from tests.foxglove.foxglove_ws import FoxgloveClient

POSE, SIGNALS = "/omnid/robot1/pose", "/omnid/robot1/signals"


async def _wait_listening(port: int, proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1].decode()
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return
        except OSError:
            await asyncio.sleep(0.1)
    raise AssertionError(f"nothing listens on {port}")


async def test_run_foxglove_serves_a_client_that_sees_the_robot_move() -> None:
    # socketcand channel names are at most 16 characters
    fox, scd, channel = free_port(), free_port(), f"fgrun{os.getpid()}"
    run = [sys.executable, "-m", "omnid", "run", "--interface", "virtual"]
    run += ["--channel", channel, "--no-telemetry"]
    run += ["--foxglove", f"127.0.0.1:{fox}", "--socketcand", f"127.0.0.1:{scd}"]
    daemon = subprocess.Popen(run, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    drive = None
    try:
        await _wait_listening(fox, daemon, 60)
        await _wait_listening(scd, daemon, 10)
        client = await FoxgloveClient.connect(fox, {POSE, SIGNALS})
        try:
            await client.subscribe([POSE, SIGNALS])
            drive = subprocess.Popen(
                [sys.executable, "-m", "omnid", "drive", "--socketcand", f"127.0.0.1:{scd}"]
                + ["--channel", channel, "--node", "1", "--rpm", "1000", "--duration-s", "30"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )

            def moved(got: list) -> bool:
                poses = [m.content["pose"] for m in got if m.topic == POSE]
                enabled = any(
                    m.content["wheels"][0].get("state_name") == "enabled"
                    for m in got
                    if m.topic == SIGNALS
                )
                if len(poses) < 2 or not enabled:
                    return False
                first, last = poses[0], poses[-1]
                dz = abs(last["orientation"].get("z", 0.0) - first["orientation"].get("z", 0.0))
                dx = abs(last["position"].get("x", 0.0) - first["position"].get("x", 0.0))
                return dz > 1e-3 or dx > 1e-3

            got = await client.receive(moved, timeout_s=40)
        finally:
            await client.close()
        times = [m.log_time_ns for m in got if m.topic == POSE]
        assert times == sorted(times)
    finally:
        if drive is not None:
            drive.terminate()
            drive.wait(10)
        daemon.send_signal(signal.SIGINT)
        _, err = daemon.communicate(timeout=20)
    assert daemon.returncode == 0, err.decode()
    assert b"foxglove: serving robot1 on ws://127.0.0.1:" in err
