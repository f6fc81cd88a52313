"""The daemon under what a real kernel bus does: links going down, floods, neighbours, signals."""

from __future__ import annotations

import statistics
import subprocess
import time
from collections.abc import Callable, Iterator

import pytest

from omnid.nodes import FirmwareParams
from tests.vcan.conftest import TIME_SCALE, Robot, settled_feedback, speed_tolerance_rpm, wall_s
from tests.vcan.vcan_harness import (
    Candump,
    Client,
    Decoded,
    command,
    decode_frames,
    named,
    wait_until,
)

pytestmark = pytest.mark.vcan

FW = FirmwareParams()
STATE_ENABLED = 2


def ip_link(iface: str, state: str) -> None:
    subprocess.run(["ip", "link", "set", iface, state], check=True, timeout=30)


@pytest.fixture
def link_restored(vcan0: str) -> Iterator[str]:
    """vcan0, brought back up after the test whatever happens."""
    yield vcan0
    ip_link(vcan0, "up")


def drive(iface: str, node: int, rpm: float, sim_s: float) -> dict[str, object]:
    """Command one node at ``rpm`` for ``sim_s`` from a python-can client process."""
    client = Client(
        iface,
        "--send",
        command(node, rpm, 1, 0),
        "--counter-byte",
        "5",
        "--period",
        f"{wall_s(0.02):.4f}",
        "--duration",
        f"{wall_s(sim_s):.3f}",
    )
    return client.result(timeout_s=wall_s(sim_s) + 60)


def assert_follows(decoded: list[Decoded], node: int, rpm: float) -> None:
    """Node ``node`` settled at ``rpm`` while commanded, and was enabled."""
    fb = settled_feedback(decoded, node)
    speeds = [d.signals["ActualSpeed"] for d in fb]
    assert len(speeds) > 100, len(speeds)
    assert all(abs(v - rpm) <= speed_tolerance_rpm(rpm) for v in speeds), speeds
    assert statistics.fmean(speeds) == pytest.approx(rpm, rel=0.02)
    states = {
        d.signals["State"]
        for d in named(decoded, f"MC{node}_Status")
        if fb[0].timestamp_s < d.timestamp_s < fb[-1].timestamp_s
    }
    assert states == {STATE_ENABLED}


def test_interface_down_and_up_mid_run(link_restored: str, robot: Callable[..., Robot]) -> None:
    iface = link_restored
    r = robot(iface)
    ip_link(iface, "down")
    time.sleep(wall_s(0.2) + 1.0)
    ip_link(iface, "up")
    t_up = time.time()

    def resumed() -> bool:
        return any(f.can_id == 0x181 and f.timestamp_s > t_up for f in r.dump.frames())

    assert wait_until(resumed, 60.0, 0.1), r.proc.log_text()
    time.sleep(wall_s(0.2))
    assert r.proc.alive()
    log = r.proc.log_text()
    assert log.count("went away") == 1, log  # logged once, not once per frame
    assert "back" in log or "re-attached" in log, log
    rc, _ = r.proc.terminate()
    assert rc == 0, r.proc.log_text()


def test_flood_then_still_obeys_commands(
    vcan0: str, robot: Callable[..., Robot], capture: Callable[[str], Candump]
) -> None:
    r = robot(vcan0)
    r.dump.stop()  # the flood is not worth logging
    flood = subprocess.run(
        ["timeout", "5", "cangen", vcan0, "-g", "0", "-I", "r", "-L", "r", "-p", "100"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert flood.returncode == 124, flood.stderr  # ran its 5 s, ended by timeout
    assert r.proc.alive(), r.proc.log_text()

    dump = capture(vcan0)
    drive(vcan0, 1, 800.0, 1.0)
    assert_follows(decode_frames(dump.stop()), 1, 800.0)
    rc, _ = r.proc.terminate()
    assert rc == 0, r.proc.log_text()


def test_two_daemons_on_two_interfaces_do_not_interfere(
    vcan0: str, vcan1: str, robot: Callable[..., Robot]
) -> None:
    a, b = robot(vcan0), robot(vcan1)
    drive(vcan0, 1, 1000.0, 1.0)
    time.sleep(0.2)
    da, db = decode_frames(a.dump.stop()), decode_frames(b.dump.stop())

    assert_follows(da, 1, 1000.0)
    # robot b got no command: its wheels stand still and its encoders do not move
    t0 = named(da, "MC1_Command")[0].timestamp_s
    fb_b = [d for d in named(db, "MC1_Feedback") if d.timestamp_s > t0]
    assert fb_b and all(d.signals["ActualSpeed"] == 0 for d in fb_b)
    assert len({d.signals["EncoderCount"] for d in fb_b}) == 1
    assert not named(db, "MC1_Command")
    # each bus carries exactly one daemon's frames: one feedback stream per node, not two. Two
    # daemons on one bus would double the rate; a daemon that falls behind in the slow VM (two
    # daemons on two emulated cores) lets its time slip and lowers it, so only the doubling is
    # bounded tightly.
    nominal_hz = TIME_SCALE / FW.feedback_period_s
    for decoded in (da, db):
        for node in (1, 2, 3):
            fb = named(decoded, f"MC{node}_Feedback")
            rate = (len(fb) - 1) / (fb[-1].timestamp_s - fb[0].timestamp_s)
            assert 0.5 * nominal_hz < rate < 1.3 * nominal_hz, (node, rate)
    assert a.proc.alive() and b.proc.alive()


def test_sigterm_exits_0_within_1_s(vcan0: str, robot: Callable[..., Robot]) -> None:
    r = robot(vcan0)
    time.sleep(wall_s(0.1))
    rc, elapsed_s = r.proc.terminate()
    assert rc == 0, r.proc.log_text()
    assert elapsed_s < 1.0
    assert "counters:" in r.proc.log_text()
