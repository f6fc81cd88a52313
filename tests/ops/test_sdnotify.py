"""sd_notify client against real AF_UNIX datagram sockets."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from omnid.sdnotify import SdNotifier


@pytest.fixture
def path_socket(tmp_path: Path) -> Iterator[tuple[socket.socket, str]]:
    """A datagram socket bound to a path, like systemd's /run/systemd/notify."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    path = str(tmp_path / "notify")
    sock.bind(path)
    sock.settimeout(1.0)
    yield sock, path
    sock.close()


@pytest.fixture
def abstract_socket() -> Iterator[tuple[socket.socket, str]]:
    """A datagram socket in the abstract namespace; NOTIFY_SOCKET spells it with '@'."""
    name = f"omnid-test-{uuid.uuid4().hex}"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(b"\0" + name.encode())
    sock.settimeout(1.0)
    yield sock, "@" + name
    sock.close()


def _pending(sock: socket.socket) -> list[bytes]:
    """All datagrams already queued on sock, without waiting."""
    out = []
    sock.setblocking(False)
    try:
        while True:
            out.append(sock.recv(4096))
    except BlockingIOError:
        return out
    finally:
        sock.settimeout(1.0)


def test_unset_notify_socket_is_a_noop() -> None:
    n = SdNotifier.from_env({})
    assert not n.enabled
    assert n.watchdog_interval_s is None
    assert n.ready() is False
    assert n.status("x") is False
    assert n.watchdog() is False
    assert n.stopping() is False
    assert n.watchdog_if_due(0.0) is False
    assert n.counters == {"sent": 0, "failed": 0}


def test_ready_status_stopping_bytes_on_path_socket(path_socket: tuple[socket.socket, str]) -> None:
    sock, path = path_socket
    with SdNotifier.from_env({"NOTIFY_SOCKET": path}) as n:
        assert n.enabled
        assert n.ready() is True
        assert sock.recv(4096) == b"READY=1"
        assert n.status("tick 1000 Hz, tx 3300/s") is True
        assert sock.recv(4096) == b"STATUS=tick 1000 Hz, tx 3300/s"
        assert n.ready("attached vcan0") is True
        assert sock.recv(4096) == b"READY=1\nSTATUS=attached vcan0"
        assert n.stopping() is True
        assert sock.recv(4096) == b"STOPPING=1"
        assert n.counters == {"sent": 4, "failed": 0}


def test_abstract_namespace_address(abstract_socket: tuple[socket.socket, str]) -> None:
    sock, name = abstract_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": name})
    assert n.ready()
    assert sock.recv(4096) == b"READY=1"
    n.close()


def test_status_newlines_are_flattened(path_socket: tuple[socket.socket, str]) -> None:
    sock, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path})
    n.status("line one\nline two")
    assert sock.recv(4096) == b"STATUS=line one line two"
    n.close()


def test_notify_fields_and_raw_text(path_socket: tuple[socket.socket, str]) -> None:
    sock, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path})
    assert n.notify(status="x", errno=5)
    assert sock.recv(4096) == b"STATUS=x\nERRNO=5"
    assert n.notify("RELOADING=1")
    assert sock.recv(4096) == b"RELOADING=1"
    assert n.notify("MAINPID=1", ready=True)
    assert sock.recv(4096) == b"MAINPID=1\nREADY=1"
    with pytest.raises(ValueError, match="newline"):
        n.notify(STATUS="a\nb")
    with pytest.raises(ValueError, match="field name"):
        n.notify(**{"bad key": 1})
    with pytest.raises(ValueError, match="empty"):
        n.notify()
    n.close()


def test_send_failure_is_counted_not_raised(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    n = SdNotifier.from_env({"NOTIFY_SOCKET": str(tmp_path / "nobody-listens")})
    assert n.enabled
    assert n.ready() is False
    assert n.watchdog() is False
    assert n.counters == {"sent": 0, "failed": 2}
    assert sum("sd_notify send failed" in r.message for r in caplog.records) == 1
    n.close()


def test_full_receive_queue_does_not_block(path_socket: tuple[socket.socket, str]) -> None:
    sock, path = path_socket
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path})
    results = [n.status("x" * 200) for _ in range(2000)]
    assert results[0] is True
    assert False in results  # queue filled: counted failures, no hang
    assert n.counters["failed"] == results.count(False)
    n.close()


@pytest.mark.parametrize("raw", ["relative/path", "vsock:2:1234", "@"])
def test_unsupported_address_disables(raw: str) -> None:
    n = SdNotifier.from_env({"NOTIFY_SOCKET": raw, "WATCHDOG_USEC": "1000000"})
    assert not n.enabled
    assert n.watchdog_interval_s is None
    assert n.ready() is False


@pytest.mark.parametrize(
    ("env", "expected_s"),
    [
        ({"WATCHDOG_USEC": "10000000"}, 5.0),
        ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": str(os.getpid())}, 1.5),
        ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": str(os.getpid() + 1)}, None),
        ({"WATCHDOG_USEC": "0"}, None),
        ({"WATCHDOG_USEC": "-5"}, None),
        ({"WATCHDOG_USEC": "soon"}, None),
        ({"WATCHDOG_USEC": "1000000", "WATCHDOG_PID": "me"}, None),
        ({}, None),
    ],
)
def test_watchdog_interval(
    path_socket: tuple[socket.socket, str], env: dict[str, str], expected_s: float | None
) -> None:
    _, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path, **env})
    assert n.watchdog_interval_s == expected_s


def test_watchdog_pid_argument_overrides_own_pid(path_socket: tuple[socket.socket, str]) -> None:
    _, path = path_socket
    env = {"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000", "WATCHDOG_PID": "4242"}
    assert SdNotifier.from_env(env, pid=4242).watchdog_interval_s == 1.0
    assert SdNotifier.from_env(env, pid=4243).watchdog_interval_s is None


def test_watchdog_cadence_half_of_usec(path_socket: tuple[socket.socket, str]) -> None:
    """Called at 1 kHz for 10 s with WATCHDOG_USEC=2 s: one ping per second, on time."""
    sock, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000"})
    assert n.watchdog_interval_s == 1.0
    sent_at = [k / 1000 for k in range(10_001) if n.watchdog_if_due(k / 1000)]
    assert sent_at == [float(s) for s in range(11)]
    assert _pending(sock) == [b"WATCHDOG=1"] * 11
    n.close()


def test_watchdog_cadence_does_not_drift_with_jitter(
    path_socket: tuple[socket.socket, str],
) -> None:
    """Calls arriving 0.3 s late still keep deadlines on the 1 s grid."""
    _, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000"})
    times = [0.0, 0.5, 1.3, 1.9, 2.0, 3.2, 3.99, 4.0]
    sent = [t for t in times if n.watchdog_if_due(t)]
    assert sent == [0.0, 1.3, 2.0, 3.2, 4.0]
    n.close()


def test_watchdog_after_stall_restarts_schedule(path_socket: tuple[socket.socket, str]) -> None:
    _, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000"})
    assert n.watchdog_if_due(0.0)
    assert n.watchdog_if_due(5.5)  # stalled: one ping, not a burst of catch-up pings
    assert not n.watchdog_if_due(6.0)
    assert n.watchdog_if_due(6.5)
    n.close()


def test_watchdog_if_due_noop_without_watchdog(path_socket: tuple[socket.socket, str]) -> None:
    sock, path = path_socket
    n = SdNotifier.from_env({"NOTIFY_SOCKET": path})
    assert [n.watchdog_if_due(float(t)) for t in range(5)] == [False] * 5
    assert _pending(sock) == []
    n.close()


SERVICE_MAIN = """
import sys
from omnid.sdnotify import SdNotifier
n = SdNotifier.from_env()
print(n.watchdog_interval_s)
n.ready("attached")
n.watchdog()
n.stopping()
sys.exit(0 if n.counters == {"sent": 3, "failed": 0} else 1)
"""


@pytest.mark.parametrize(("pid_expr", "expected"), [("$$", "1.5"), ("1", "None")])
def test_service_main_process_with_watchdog_pid(
    path_socket: tuple[socket.socket, str], pid_expr: str, expected: str
) -> None:
    """As under systemd: WATCHDOG_PID names the main pid (the shell execs python, same pid)."""
    sock, path = path_socket
    env = {**os.environ, "NOTIFY_SOCKET": path, "WATCHDOG_USEC": "3000000"}
    script = f'WATCHDOG_PID={pid_expr} exec "$0" -c "$1"'
    result = subprocess.run(
        ["sh", "-c", script, sys.executable, SERVICE_MAIN],
        env=env,
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == expected
    assert _pending(sock) == [b"READY=1\nSTATUS=attached", b"WATCHDOG=1", b"STOPPING=1"]
