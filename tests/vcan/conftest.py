"""Fixtures of the real-kernel vcan tier (marker ``vcan``; run by ``scripts/vm-test``).

Where no vcan exists the tests skip with the reason; with ``OMNID_VCAN_REQUIRED=1`` (set by
scripts/vm-test) a missing interface or tool fails them instead, so a broken VM cannot pass by
skipping. Logs (candump captures, daemon output) go to ``$OMNID_VCAN_ARTIFACTS/<test>/`` when
set, else to the test's tmp_path.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from vcan_harness import Candump, Daemon, missing_tools, vcan_unavailable, wait_until

TOOLS = ("candump", "cansend", "cangen", "ip")
#: seconds a daemon may take from exec to its first feedback frame (imports, JIT in a slow VM)
START_TIMEOUT_S = float(os.environ.get("OMNID_VCAN_START_TIMEOUT_S", "300"))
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
