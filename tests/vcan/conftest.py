"""Fixtures of the real-kernel vcan tier (marker ``vcan``; run by ``scripts/vm-test``).

Where no vcan exists the tests skip with the reason; with ``OMNID_VCAN_REQUIRED=1`` (set by
scripts/vm-test) a missing interface or tool fails them instead, so a broken VM cannot pass by
skipping. Logs (candump captures, daemon output) go to ``$OMNID_VCAN_ARTIFACTS/<test>/`` when
set, else to the test's tmp_path.

Knobs: OMNID_VCAN_TIME_SCALE (default 0.1), OMNID_VCAN_START_TIMEOUT_S (600),
OMNID_VCAN_DAEMON_ARGS (extra ``omnid run`` options), OMNID_VCAN_COMMAND (the omnid command).
"""

from __future__ import annotations

import os
import re
import shlex
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from omnid.config import load_config
from omnid.nodes import FirmwareParams
from tests.vcan.vcan_harness import (
    Candump,
    Daemon,
    Decoded,
    missing_tools,
    vcan_unavailable,
    wait_until,
)

TOOLS = ("candump", "cansend", "cangen", "ip")
#: simulated seconds per wall second for every daemon here: slow motion, so that a software-
#: emulated VM on a shared 2-core host keeps up with the 1 kHz controller
TIME_SCALE = float(os.environ.get("OMNID_VCAN_TIME_SCALE", "0.1"))
#: the daemon's options in every test: no zenoh session (telemetry is not what these test),
#: then any from $OMNID_VCAN_DAEMON_ARGS
BASE_ARGS = (
    "--no-telemetry",
    "--time-scale",
    f"{TIME_SCALE:g}",
    *shlex.split(os.environ.get("OMNID_VCAN_DAEMON_ARGS", "")),
)
#: seconds a daemon may take from exec to its first feedback frame (imports, JIT in a slow VM)
START_TIMEOUT_S = float(os.environ.get("OMNID_VCAN_START_TIMEOUT_S", "600"))
REQUIRED = os.environ.get("OMNID_VCAN_REQUIRED", "") == "1"


def _require(iface: str) -> str:
    reason = vcan_unavailable(iface)
    missing = missing_tools(TOOLS)
    if reason is None and missing:
        reason = f"missing {', '.join(missing)}: apt-get install can-utils iproute2"
    if reason is not None:
        if REQUIRED:
            pytest.fail(f"vcan tier required but unavailable: {reason}")
        pytest.skip(reason)
    return iface


@pytest.fixture
def vcan0() -> str:
    """The interface ``vcan0``, after checking it exists and can-utils is installed."""
    return _require("vcan0")


@pytest.fixture
def vcan1() -> str:
    """The interface ``vcan1``, likewise."""
    return _require("vcan1")


@pytest.fixture
def artifacts(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    """A directory for this test's logs, kept on the host after a VM run."""
    root = os.environ.get("OMNID_VCAN_ARTIFACTS")
    if not root:
        return tmp_path
    path = Path(root) / re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.name)
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture
def capture(artifacts: Path) -> Iterator[Callable[[str], Candump]]:
    """``capture(iface)`` starts ``candump -L iface`` into ``candump-<iface>.log``."""
    started: list[Candump] = []

    def start(iface: str) -> Candump:
        dump = Candump(iface, artifacts / f"candump-{iface}-{len(started)}.log").start()
        started.append(dump)
        return dump

    yield start
    for dump in started:
        dump.stop()


@pytest.fixture
def daemon(artifacts: Path) -> Iterator[Callable[..., Daemon]]:
    """``daemon(iface, *args)`` starts ``omnid run --channel iface *args``; killed at teardown."""
    started: list[Daemon] = []

    def start(iface: str, *args: str) -> Daemon:
        proc = Daemon(iface, args, artifacts / f"omnid-{iface}-{len(started)}.log").start()
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.alive():
            proc.terminate()


def wall_s(sim_s: float) -> float:
    """Wall-clock seconds that ``sim_s`` simulated seconds take at TIME_SCALE."""
    return sim_s / TIME_SCALE


def settled_feedback(decoded: list[Decoded], node: int, settle_sim_s: float = 0.5) -> list[Decoded]:
    """Node's feedback from ``settle_sim_s`` after its first command until its last command."""
    commands = [d.timestamp_s for d in decoded if d.name == f"MC{node}_Command"]
    assert commands, f"no MC{node}_Command in the capture"
    lo, hi = commands[0] + wall_s(settle_sim_s), commands[-1]
    return [d for d in decoded if d.name == f"MC{node}_Feedback" and lo < d.timestamp_s < hi]


def speed_tolerance_rpm(rpm: float) -> float:
    """How far a settled ActualSpeed may sit from ``rpm``: 2 % plus two encoder counts per
    feedback period (the measurement's quantum, 30 rpm at the defaults)."""
    counts_per_rev = load_config(preset=None, env={}).robot_params().encoder.counts_per_rev
    quantum_rpm = 60.0 / (counts_per_rev * FirmwareParams().feedback_period_s)
    return 0.02 * abs(rpm) + 2.0 * quantum_rpm


@dataclass
class Robot:
    """A running daemon and the candump capture of its interface, started before it."""

    iface: str
    proc: Daemon
    dump: Candump


@pytest.fixture
def robot(capture: Callable[[str], Candump], daemon: Callable[..., Daemon]) -> Callable[..., Robot]:
    """``robot(iface, *args)``: capture, start ``omnid run`` with BASE_ARGS, wait for feedback."""

    def start(iface: str, *args: str) -> Robot:
        dump = capture(iface)
        proc = daemon(iface, *BASE_ARGS, *args)
        wait_for_feedback(dump, proc)
        return Robot(iface, proc, dump)

    return start


def wait_for_feedback(dump: Candump, proc: Daemon, timeout_s: float = START_TIMEOUT_S) -> None:
    """Block until the daemon's first feedback frame (0x181) shows in the capture."""

    def seen() -> bool:
        if not proc.alive():
            return True
        return any(f.can_id == 0x181 for f in dump.frames())

    wait_until(seen, timeout_s, poll_s=0.2)
    assert proc.alive(), f"omnid exited early:\n{proc.log_text()}"
    assert any(f.can_id == 0x181 for f in dump.frames()), (
        f"no feedback within {timeout_s} s:\n{proc.log_text()}"
    )
