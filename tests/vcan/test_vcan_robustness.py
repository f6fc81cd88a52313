"""The daemon under what a real kernel bus does: links going down, floods, neighbours, signals."""

from __future__ import annotations

import statistics
import subprocess
import time
from collections.abc import Callable, Iterator

import pytest

from omnid.nodes import FirmwareParams
from tests.vcan.conftest import (
    BASE_ARGS,
    TIME_SCALE,
    Robot,
    settled_feedback,
    speed_tolerance_rpm,
    wait_for_feedback,
    wall_s,
)
from tests.vcan.vcan_harness import (
    Candump,
    Client,
    Daemon,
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
    # 500 frames if the daemon keeps up; a CI run of two daemons in the emulated VM sent 77
    assert len(speeds) > 20, len(speeds)
    assert all(abs(v - rpm) <= speed_tolerance_rpm(rpm) for v in speeds), speeds
    assert statistics.fmean(speeds) == pytest.approx(rpm, rel=0.02)
    states = {
        d.signals["State"]
        for d in named(decoded, f"MC{node}_Status")
        if fb[0].timestamp_s < d.timestamp_s < fb[-1].timestamp_s
    }
    assert states == {STATE_ENABLED}


def test_flood_then_link_down_and_up_still_obeys_commands(
    link_restored: str, robot: Callable[..., Robot], capture: Callable[[str], Candump]
) -> None:
    iface = link_restored
    r = robot(iface)
    r.dump.stop()  # the flood is not worth logging
    flood = subprocess.run(
        ["timeout", "5", "cangen", iface, "-g", "0", "-I", "r", "-L", "r", "-p", "100"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert flood.returncode == 124, flood.stderr  # ran its 5 s, ended by timeout
    assert r.proc.alive(), r.proc.log_text()
    dump = capture(iface)
    drive(iface, 1, 800.0, 1.0)
    assert_follows(decode_frames(dump.stop()), 1, 800.0)

    # the link goes away under the daemon and comes back: it says so once and resumes
    dump = capture(iface)
    ip_link(iface, "down")
    time.sleep(wall_s(0.2) + 1.0)
    ip_link(iface, "up")
    t_up = time.time()

    def resumed() -> bool:
        return any(f.can_id == 0x181 and f.timestamp_s > t_up for f in dump.frames())

    assert wait_until(resumed, 60.0, 0.1), r.proc.log_text()
    time.sleep(wall_s(0.2))
    assert r.proc.alive()
    log = r.proc.log_text()
    assert log.count("went away") == 1, log  # logged once, not once per frame
    assert "back" in log or "re-attached" in log, log
    rc, _ = r.proc.terminate()
    assert rc == 0, r.proc.log_text()


def test_two_daemons_on_two_interfaces_do_not_interfere_and_stop_on_sigterm(
    vcan0: str,
    vcan1: str,
    capture: Callable[[str], Candump],
    daemon: Callable[..., Daemon],
) -> None:
    """Robot a on vcan0 (defaults) and robot b on vcan1 (a 10 ms feedback period), started
    together; a is driven, b is not; then SIGTERM ends both."""
    period_b_s = 0.01
    dump_a, dump_b = capture(vcan0), capture(vcan1)
    proc_a = daemon(vcan0, *BASE_ARGS)
    proc_b = daemon(vcan1, *BASE_ARGS, "--set", f"controller.feedback_period_s={period_b_s}")
    wait_for_feedback(dump_a, proc_a)
    wait_for_feedback(dump_b, proc_b)
    drive(vcan0, 1, 1000.0, 1.0)
    time.sleep(0.2)
    da, db = decode_frames(dump_a.stop()), decode_frames(dump_b.stop())

    assert_follows(da, 1, 1000.0)
    # robot b got no command: its wheels stand still and its encoders do not move
    t0 = named(da, "MC1_Command")[0].timestamp_s
    fb_b = [d for d in named(db, "MC1_Feedback") if d.timestamp_s > t0]
    assert fb_b and all(d.signals["ActualSpeed"] == 0 for d in fb_b)
    assert len({d.signals["EncoderCount"] for d in fb_b}) == 1
    assert not named(db, "MC1_Command")
    # each bus carries exactly one daemon's frames: one feedback stream per node at its own
    # daemon's period, not two. Two daemons on one bus would double a rate; a daemon that
    # falls behind in the slow VM lets its time slip and lowers it (to 0.15 of nominal in one
    # CI run), so only the doubling is bounded tightly.
    for decoded, period_s in ((da, FW.feedback_period_s), (db, period_b_s)):
        nominal_hz = TIME_SCALE / period_s
        for node in (1, 2, 3):
            fb = named(decoded, f"MC{node}_Feedback")
            rate = (len(fb) - 1) / (fb[-1].timestamp_s - fb[0].timestamp_s)
            assert 0.05 * nominal_hz < rate < 1.3 * nominal_hz, (node, period_s, rate)
    # b's kernel receive timestamps show its configured period: most gaps are one period (a
    # catch-up tick after a late wake-up makes a longer one, so the median, not the mean)
    stamps = [d.timestamp_s for d in named(db, "MC1_Feedback")][5:]
    gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert len(gaps) > 50
    assert statistics.median(gaps) == pytest.approx(wall_s(period_b_s), rel=0.05)

    # SIGTERM: exit 0 with the counters logged, well inside systemd's TimeoutStopSec=15. The
    # 1 s figure is the host's (tests/daemon/test_cli_run.py); this VM is software-emulated
    # (1.8 s seen on a slow host)
    for proc in (proc_a, proc_b):
        assert proc.alive(), proc.log_text()
        rc, elapsed_s = proc.terminate()
        assert rc == 0, proc.log_text()
        assert elapsed_s < 10.0, elapsed_s
        assert "counters:" in proc.log_text()
