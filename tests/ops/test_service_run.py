"""`omnid run` as systemd runs it: the sd_notify conversation, and the unit's sandbox.

The daemon runs as a subprocess on python-can's `virtual` bus (no kernel CAN here), with
`NOTIFY_SOCKET`, `WATCHDOG_USEC` and `WATCHDOG_PID` set the way systemd sets them for the
main process of a `Type=notify` unit. Its telemetry listens on a free loopback port of its
own, so another omnid holding the default port 7448 does not matter.
"""

from __future__ import annotations

import itertools
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from omnid.testing.child import free_port

WATCHDOG_USEC = 1_000_000
STARTUP_TIMEOUT_S = 90.0  # first run compiles the numba kernels
_ids = itertools.count()


@dataclass
class Conversation:
    """Datagrams received from the daemon, with their arrival times (monotonic s)."""

    messages: list[tuple[float, dict[str, str]]] = field(default_factory=list)

    def times_of(self, key: str, value: str | None = None) -> list[float]:
        return [t for t, m in self.messages if key in m and (value is None or m[key] == value)]


def _parse(datagram: bytes) -> dict[str, str]:
    return dict(line.split("=", 1) for line in datagram.decode().split("\n") if line)


def _receive_until(
    sock: socket.socket,
    talk: Conversation,
    key: str,
    deadline_s: float,
    proc: subprocess.Popen[str] | None = None,
) -> bool:
    """Collect datagrams until one carries `key`, the deadline passes or `proc` exits."""
    while time.monotonic() < deadline_s:
        sock.settimeout(min(0.2, max(0.01, deadline_s - time.monotonic())))
        try:
            data = sock.recv(4096)
        except TimeoutError:
            if proc is not None and proc.poll() is not None:
                return False
            continue
        message = _parse(data)
        talk.messages.append((time.monotonic(), message))
        if key in message:
            return True
    return False


def _daemon_cmd(config: Path, channel: str, zenoh_port: int) -> list[str]:
    # The shell execs python, so $$ is the daemon's pid: WATCHDOG_PID names the main process.
    return [
        "sh", "-c", 'WATCHDOG_PID=$$ exec "$0" "$@"',
        sys.executable, "-m", "omnid", "run",
        "--interface", "virtual", "--channel", channel, "--config", str(config),
        "--zenoh-listen", f"tcp/127.0.0.1:{zenoh_port}",
    ]  # fmt: skip


@pytest.fixture
def notify_socket(tmp_path: Path) -> Iterator[tuple[socket.socket, str]]:
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    path = str(tmp_path / "notify")
    sock.bind(path)
    yield sock, path
    sock.close()


def _start(
    tmp_path: Path, notify_path: str, prefix: list[str] | None = None
) -> subprocess.Popen[str]:
    config = tmp_path / "vcan0.toml"
    config.write_text("# empty: built-in defaults, as with `touch /etc/omnid/vcan0.toml`\n")
    channel = f"omnid-ops-{os.getpid()}-{next(_ids)}"
    env = {
        **os.environ,
        "NOTIFY_SOCKET": notify_path,
        "WATCHDOG_USEC": str(WATCHDOG_USEC),
        "PYTHONUNBUFFERED": "1",
    }
    return subprocess.Popen(
        [*(prefix or []), *_daemon_cmd(config, channel, free_port())],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _daemon_pid(proc: subprocess.Popen[str], traced: bool) -> int:
    """The daemon's pid: the process itself, or strace's only child."""
    if not traced or proc.poll() is not None:
        return proc.pid
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    assert len(children) == 1, children
    return int(children[0])


def _stop(proc: subprocess.Popen[str], pid: int | None = None) -> tuple[int, str]:
    """SIGTERM the daemon (strace exits with its status), collect the output."""
    if proc.poll() is None:
        os.kill(proc.pid if pid is None else pid, signal.SIGTERM)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out


def test_notify_conversation_ready_status_watchdog_stopping(
    tmp_path: Path, notify_socket: tuple[socket.socket, str]
) -> None:
    sock, path = notify_socket
    proc = _start(tmp_path, path)
    talk = Conversation()
    try:
        ready = _receive_until(sock, talk, "READY", time.monotonic() + STARTUP_TIMEOUT_S, proc)
        assert ready, f"no READY=1; got {talk.messages}; daemon said:\n{_stop(proc)[1]}"
        _receive_until(sock, talk, "never", time.monotonic() + 3.0)
        proc.send_signal(signal.SIGTERM)
        stopping = _receive_until(sock, talk, "STOPPING", time.monotonic() + 5.0)
    finally:
        code, output = _stop(proc)
    assert stopping, f"no STOPPING=1; got {talk.messages[-5:]}"
    assert code == 0, output

    ready_at = talk.times_of("READY", "1")[0]
    watchdog = [t for t in talk.times_of("WATCHDOG", "1") if t >= ready_at]
    # 3 s at a 0.5 s cadence gives about 6; what must never happen is a gap reaching
    # WATCHDOG_USEC, which is when systemd would kill the service.
    assert len(watchdog) >= 3, talk.messages
    gaps = [b - a for a, b in zip(watchdog, watchdog[1:], strict=False)]
    assert max(gaps) < WATCHDOG_USEC / 1e6, gaps
    statuses = [m["STATUS"] for t, m in talk.messages if "STATUS" in m and t > ready_at]
    assert len(statuses) >= 2, talk.messages
    assert all(s.strip() for s in statuses)
    assert talk.times_of("STOPPING", "1")[0] > watchdog[-1] - 1.0


# --- the unit's system call filter, checked against what the daemon really calls -------------

STRACE = shutil.which("strace")
ANALYZE = shutil.which("systemd-analyze")
UNIT = Path(__file__).resolve().parents[2] / "systemd" / "omnid@.service"


def _syscall_groups() -> dict[str, list[str]]:
    assert ANALYZE is not None
    out = subprocess.run(
        [ANALYZE, "syscall-filter", "--no-pager"], capture_output=True, text=True, check=True
    ).stdout
    groups: dict[str, list[str]] = {}
    current: list[str] | None = None
    for line in out.splitlines():
        item = line.strip()
        if line.startswith("@"):
            current = groups.setdefault(line.split()[0], [])
        elif item and not item.startswith("#") and current is not None:
            current.append(item)
    return groups


def _expand(name: str, groups: dict[str, list[str]]) -> set[str]:
    if not name.startswith("@"):
        return {name}
    return set().union(*(_expand(member, groups) for member in groups[name]))


def unit_allowed_syscalls() -> set[str]:
    """The allow-list the unit's SystemCallFilter= lines produce, applied in order."""
    groups = _syscall_groups()
    allowed: set[str] = set()
    for line in UNIT.read_text().splitlines():
        if not line.startswith("SystemCallFilter="):
            continue
        value = line.split("=", 1)[1]
        deny = value.startswith("~")
        names = set().union(*(_expand(n, groups) for n in value.lstrip("~").split()))
        allowed = allowed - names if deny else allowed | names
    return allowed


#: Denied by the filter and called anyway, harmlessly: the call gets EPERM
#: (SystemCallErrorNumber=EPERM) and the caller treats it as advisory.
#: mbind: OpenBLAS (numpy) NUMA placement hint for its buffers.
TOLERATED = {"mbind"}


@pytest.mark.slow
@pytest.mark.skipif(STRACE is None, reason="strace not installed (apt-get install strace)")
@pytest.mark.skipif(
    ANALYZE is None, reason="systemd-analyze not installed (apt-get install systemd)"
)
def test_daemon_syscalls_pass_the_unit_filter(
    tmp_path: Path, notify_socket: tuple[socket.socket, str]
) -> None:
    """Every system call of a start, 2 s of running and a stop is allowed by the unit,
    and the daemon still works when the tolerated ones fail."""
    assert STRACE is not None
    sock, path = notify_socket
    trace = tmp_path / "strace.out"
    # strace also plays the filter for the tolerated calls: they fail with EPERM, as in the unit.
    inject = f"inject={','.join(sorted(TOLERATED))}:error=EPERM"
    proc = _start(tmp_path, path, prefix=[STRACE, "-f", "-qq", "-e", inject, "-o", str(trace)])
    talk = Conversation()
    try:
        assert _receive_until(sock, talk, "READY", time.monotonic() + STARTUP_TIMEOUT_S, proc)
        _receive_until(sock, talk, "never", time.monotonic() + 2.0)
    finally:
        code, output = _stop(proc, _daemon_pid(proc, traced=True))
    assert code == 0, output
    used = set()
    for line in trace.read_text().splitlines():
        match = re.match(r"^\d+\s+([a-z_0-9]+)\(", line)
        if match:
            used.add(match.group(1))
    assert "sendto" in used or "sendmsg" in used  # the trace did capture the daemon
    assert talk.times_of("WATCHDOG", "1"), "no watchdog pings under the injected EPERMs"
    denied = used - unit_allowed_syscalls() - TOLERATED
    assert not denied, f"the unit's SystemCallFilter would deny: {sorted(denied)}"
