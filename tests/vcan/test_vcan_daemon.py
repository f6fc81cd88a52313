"""``omnid run`` on a real kernel bus, as candump, cansend, cantools and python-can see it.

One daemon serves the whole module (a start costs about a minute in the software-emulated VM):
the boot is captured before the first test and read by the boot and cantools tests; each other
test captures from its own start and works on nodes the earlier ones leave alone (encoder: node
1, command timeout: node 2, parameters: node 3, bad frame: node 1 after its command timed out).
The daemon runs at TIME_SCALE (slow motion): expected wall-clock figures are the simulated ones
divided by it, and the bounds are generous where the VM's emulated timing shows through.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from omnid.config import load_config
from omnid.nodes import FirmwareParams
from tests.vcan.conftest import (
    BASE_ARGS,
    TIME_SCALE,
    Robot,
    _require,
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
    LoggedFrame,
    cansend,
    command,
    decode_frames,
    named,
    request,
    shipped_dbc_path,
    wait_until,
)

pytestmark = pytest.mark.vcan

FW = FirmwareParams()
STATE_BOOT, STATE_DISABLED, STATE_ENABLED = 0, 1, 2
FLAG_TIMEOUT, FLAG_BAD_FRAME = 1 << 1, 1 << 3
OP_READ, OP_WRITE, OP_READ_OK, OP_WRITE_OK, OP_ERROR = 0x40, 0x23, 0x43, 0x60, 0x80
INDEX_KP, INDEX_MOTOR_SPEED, INDEX_ERRORS = 0x01, 0x10, 0x20


def after(decoded: list[Decoded], t_s: float) -> list[Decoded]:
    return [d for d in decoded if d.timestamp_s > t_s]


def wait_decoded(dump: Candump, name: str, count: int, timeout_s: float = 30.0) -> list[Decoded]:
    """Wait until ``count`` frames of message ``name`` are in the capture; all of them."""
    wait_until(lambda: len(named(decode_frames(dump.frames()), name)) >= count, timeout_s, 0.05)
    found = named(decode_frames(dump.frames()), name)
    assert len(found) >= count, f"{len(found)} {name} frames within {timeout_s} s, want {count}"
    return found


def float32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


@dataclass
class Shared:
    """The module's daemon and the capture of its first second (boot included)."""

    proc: Daemon
    boot: Candump


@pytest.fixture(scope="module")
def shared(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Shared]:
    """``omnid run`` on vcan0 for the module; its boot captured for ``wall_s(1.2)``."""
    iface = _require("vcan0")
    root = os.environ.get("OMNID_VCAN_ARTIFACTS")
    logs = Path(root) / "test_vcan_daemon" if root else tmp_path_factory.mktemp("daemon")
    logs.mkdir(parents=True, exist_ok=True)
    boot = Candump(iface, logs / "candump-boot.log").start()
    proc = Daemon(iface, BASE_ARGS, logs / "omnid.log").start()
    try:
        wait_for_feedback(boot, proc)
        time.sleep(wall_s(1.2))
        boot.stop()
        yield Shared(proc, boot)
        assert proc.alive(), proc.log_text()
    finally:
        boot.stop()
        if proc.alive():
            rc, _ = proc.terminate()
            assert rc == 0, proc.log_text()


@pytest.fixture
def r(shared: Shared, vcan0: str, capture: Callable[[str], Candump]) -> Robot:
    """The shared daemon with a capture started for this test (after its first feedback)."""
    dump = capture(vcan0)
    wait_for_feedback(dump, shared.proc, timeout_s=60.0)
    return Robot(vcan0, shared.proc, dump)


def test_boot_heartbeats_and_frame_rates(shared: Shared) -> None:
    decoded = decode_frames(shared.boot.frames())

    for node in (1, 2, 3):
        beats = named(decoded, f"MC{node}_Heartbeat")
        assert beats[0].signals["State"] == STATE_BOOT  # sent once at boot
        assert {b.signals["State"] for b in beats[1:]} == {STATE_DISABLED}
        assert {s.signals["State"] for s in named(decoded, f"MC{node}_Status")} == {STATE_DISABLED}
    # rates over the steady part of the capture, on the kernel's receive timestamps
    t0 = named(decoded, "MC1_Feedback")[0].timestamp_s + wall_s(0.2)
    steady = after(decoded, t0)
    span_s = steady[-1].timestamp_s - t0
    # A daemon that falls behind in the slow VM lets its time slip: every rate drops, none
    # rises, so each kind's rate is bounded below loosely and above tightly by its nominal rate.
    # A tick that catches up after a late wake-up advances several controller periods and sends
    # one feedback frame, so feedback can fall behind the status and heartbeat rates (a clean-
    # clone VM run: feedback 0.86, status 0.996 of nominal); it never runs ahead of them.
    for node in (1, 2, 3):
        rates = {}
        for name, period_s in (
            ("Feedback", FW.feedback_period_s),
            ("Status", FW.status_period_s),
            ("Heartbeat", FW.heartbeat_period_s),
        ):
            rates[name] = len(named(steady, f"MC{node}_{name}")) / span_s
            nominal_hz = TIME_SCALE / period_s
            assert 0.7 * nominal_hz <= rates[name] <= 1.15 * nominal_hz, (name, node, rates)
        feedback_in_status_periods = rates["Feedback"] * FW.feedback_period_s / FW.status_period_s
        assert feedback_in_status_periods <= 1.05 * rates["Status"], (node, rates)


def test_encoder_progress_matches_commanded_speed(vcan0: str, r: Robot) -> None:
    rpm = 1000.0
    counts_per_rev = load_config(preset=None, env={}).robot_params().encoder.counts_per_rev
    client = Client(
        vcan0,
        "--send",
        command(1, rpm, 1, 0),
        "--counter-byte",
        "5",
        "--period",
        f"{wall_s(0.02):.4f}",
        "--duration",
        f"{wall_s(1.2):.3f}",
    )
    summary = client.result(timeout_s=wall_s(1.2) + 60)
    decoded = decode_frames(r.dump.stop())

    assert summary["sent"] > 40 and summary["send_errors"] == 0
    settled = settled_feedback(decoded, 1)
    assert len(settled) > 100
    # the encoder's progress per feedback frame, whose frames are one feedback period of
    # simulated time apart; not the wall clock (a daemon that falls behind in the slow VM lets
    # wall time slip), nor the frame count over the run (a catch-up tick advances several
    # periods and sends the frames of its last one only): the median step between consecutive
    # frames is that of a frame that follows its predecessor by one period
    counts = [d.signals["EncoderCount"] for d in settled]
    steps = [b - a for a, b in zip(counts, counts[1:], strict=False)]
    per_period = rpm / 60.0 * counts_per_rev * FW.feedback_period_s
    # every step is a whole number of periods at the commanded speed (one, or several after a
    # catch-up tick, however far behind the slow VM falls), and single periods are among them
    periods = [step / per_period for step in steps]
    assert all(round(k) >= 1 and abs(k - round(k)) <= 0.1 for k in periods), steps[:20]
    assert sum(round(k) == 1 for k in periods) >= 10, steps[:20]
    # frames may be missing under catch-up, never extra: the whole run moved no less
    assert counts[-1] - counts[0] >= 0.9 * per_period * (len(counts) - 1)
    assert all(abs(d.signals["ActualSpeed"] - rpm) <= speed_tolerance_rpm(rpm) for d in settled)
    # the second process saw the same feedback, through python-can and its own socket
    seen = named(
        decode_frames(
            LoggedFrame(t, vcan0, can_id, bytes.fromhex(h), ext)
            for t, can_id, ext, h in summary["frames"]
        ),
        "MC1_Feedback",
    )
    assert abs(seen[-1].signals["ActualSpeed"] - rpm) <= speed_tolerance_rpm(rpm)


def test_command_timeout_disables_and_flags(vcan0: str, r: Robot) -> None:
    cansend(vcan0, command(2, 500.0, 1, 1))
    time.sleep(wall_s(3 * FW.command_timeout_s) + 0.5)
    decoded = decode_frames(r.dump.stop())

    t_cmd = named(decoded, "MC2_Command")[0].timestamp_s
    status = after(named(decoded, "MC2_Status"), t_cmd)
    enabled = [s for s in status if s.signals["State"] == STATE_ENABLED]
    timed_out = [
        s
        for s in status
        if s.signals["State"] == STATE_DISABLED and s.signals["Errors"] & FLAG_TIMEOUT
    ]
    assert enabled and timed_out, [s.signals for s in status[:5]]
    delay_s = timed_out[0].timestamp_s - t_cmd
    lo = wall_s(FW.command_timeout_s) * 0.9
    hi = wall_s(FW.command_timeout_s + 2 * FW.status_period_s) * 1.5
    assert lo <= delay_s <= hi
    assert enabled[-1].timestamp_s < timed_out[0].timestamp_s
    # the node no command went to never enabled and never timed out
    other = named(decoded, "MC3_Status")
    assert all(
        s.signals["State"] == STATE_DISABLED and not s.signals["Errors"] & FLAG_TIMEOUT
        for s in other
    )


def test_parameter_read_and_write(vcan0: str, r: Robot) -> None:
    cansend(vcan0, request(3, OP_READ, INDEX_KP))
    first = wait_decoded(r.dump, "MC3_Response", 1)[0].signals
    assert (first["Op"], first["Index"], first["ErrorCode"]) == (OP_READ_OK, INDEX_KP, 0)
    kp = float32(first["Value"] * 0.5)
    assert kp > 0.0

    for frame in (
        request(3, OP_WRITE, INDEX_KP, kp),
        request(3, OP_READ, INDEX_KP),
        request(3, OP_WRITE, INDEX_MOTOR_SPEED, 1.0),
        request(3, OP_READ, 0x7E),
    ):
        cansend(vcan0, frame)
    cansend(vcan0, request(1, OP_READ, INDEX_KP))
    replies = [d.signals for d in wait_decoded(r.dump, "MC3_Response", 5)]
    other = wait_decoded(r.dump, "MC1_Response", 1)[0].signals

    got = [(s["Op"], s["Index"], s["ErrorCode"]) for s in replies[1:]]
    assert got == [
        (OP_WRITE_OK, INDEX_KP, 0),
        (OP_READ_OK, INDEX_KP, 0),
        (OP_ERROR, INDEX_MOTOR_SPEED, 2),
        (OP_ERROR, 0x7E, 1),
    ]
    assert replies[1]["Value"] == replies[2]["Value"] == kp
    assert other["Value"] == first["Value"]  # each node keeps its own parameters


def test_bad_frame_flag_latches_until_cleared(vcan0: str, r: Robot) -> None:
    wait_decoded(r.dump, "MC1_Status", 1)  # a status before the bad frame (a fast cansend beat it)
    cansend(vcan0, "201#0102")  # MC1_Command with 2 data bytes instead of 8
    time.sleep(wall_s(5 * FW.status_period_s) + 0.5)
    cansend(vcan0, request(1, OP_WRITE, INDEX_ERRORS, 0.0))
    reply = wait_decoded(r.dump, "MC1_Response", 1)[0]
    time.sleep(wall_s(5 * FW.status_period_s) + 0.5)
    decoded = decode_frames(r.dump.stop())

    t_bad = next(f.timestamp_s for f in r.dump.frames() if f.can_id == 0x201)
    assert (reply.signals["Op"], reply.signals["ErrorCode"]) == (OP_WRITE_OK, 0)
    status = named(decoded, "MC1_Status")
    before = [s.signals["Errors"] & FLAG_BAD_FRAME for s in status if s.timestamp_s < t_bad]
    flagged = [
        s.signals["Errors"] & FLAG_BAD_FRAME
        for s in status
        if t_bad + wall_s(2 * FW.status_period_s) < s.timestamp_s < reply.timestamp_s
    ]
    cleared = [
        s.signals["Errors"] & FLAG_BAD_FRAME
        for s in status
        if s.timestamp_s > reply.timestamp_s + wall_s(2 * FW.status_period_s)
    ]
    assert before and not any(before)
    assert len(flagged) >= 3 and all(flagged)  # latched, not a one-status blip
    assert cleared and not any(cleared)
    assert not any(s.signals["Errors"] & FLAG_BAD_FRAME for s in named(decoded, "MC2_Status"))


#: ``python -m cantools`` with matplotlib hidden, as on a machine without it: cantools' CLI
#: imports it for its plot command (3.1 s of a start on the host, 0.5 s without; 89 s in the
#: emulated VM). The decode command is the same code either way.
CANTOOLS = (
    "import runpy, sys; sys.modules['matplotlib'] = None; "
    "runpy.run_module('cantools', run_name='__main__', alter_sys=True)"
)


def test_cantools_decode_cli_reads_the_capture(shared: Shared) -> None:
    with shared.boot.path.open("rb") as log, shipped_dbc_path() as dbc:
        out = subprocess.run(
            [sys.executable, "-c", CANTOOLS, "decode", "--single-line", str(dbc)],
            stdin=log,
            capture_output=True,
            text=True,
            timeout=300,
        )
    (shared.boot.path.parent / "cantools-decode.txt").write_text(out.stdout)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    for name in ("Feedback", "Status", "Heartbeat"):
        for node in (1, 2, 3):
            assert any(f":: MC{node}_{name}(" in line for line in lines), (name, node)
    assert any("ActualSpeed: 0 rpm" in line for line in lines)
    assert not any("Unknown frame id" in line for line in lines)
