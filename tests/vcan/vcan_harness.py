"""Helpers for the real-kernel vcan tier: interface checks, candump captures, the daemon process.

The clients here are the real tools (``cansend``, ``candump -L``) and the shipped DBC decoded with
cantools, so a test sees the bus exactly as a user's own tooling does.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shlex
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import IO, Any

import cantools

#: ARPHRD_CAN, the value of /sys/class/net/<iface>/type for a CAN interface
ARPHRD_CAN = 280
CAN_ERR_FLAG = 0x20000000
CAN_EFF_MASK = 0x1FFFFFFF

_LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})(##?)(\S*)\s*$")


@dataclass(frozen=True)
class LoggedFrame:
    """One frame of a ``candump -L`` log, with its kernel receive timestamp."""

    timestamp_s: float
    channel: str
    can_id: int
    data: bytes
    is_extended: bool = False
    is_remote: bool = False
    is_error: bool = False
    is_fd: bool = False


def parse_candump_line(line: str) -> LoggedFrame | None:
    """Parse one ``candump -L`` line (``(sec.usec) iface ID#DATA``); None for other lines.

    >>> parse_candump_line("(1700000000.000100) vcan0 123#DEADBEEF")
    LoggedFrame(timestamp_s=1700000000.0001, channel='vcan0', can_id=291, data=b'\\xde\\xad\\xbe\\xef', is_extended=False, is_remote=False, is_error=False, is_fd=False)
    """  # noqa: E501
    match = _LINE.match(line.strip())
    if match is None:
        return None
    stamp, channel, ident, sep, payload = match.groups()
    raw_id = int(ident, 16)
    is_fd = sep == "##"
    is_remote = not is_fd and payload.upper().startswith("R")
    if is_fd:
        payload = payload[1:]  # the FD flags nibble
    hexdata = "" if is_remote else payload.replace(".", "")
    if len(hexdata) % 2:
        return None
    return LoggedFrame(
        timestamp_s=float(stamp),
        channel=channel,
        can_id=raw_id & CAN_EFF_MASK,
        data=bytes.fromhex(hexdata),
        is_extended=len(ident) == 8 and not raw_id & CAN_ERR_FLAG,
        is_remote=is_remote,
        is_error=bool(len(ident) == 8 and raw_id & CAN_ERR_FLAG),
        is_fd=is_fd,
    )


def read_candump_log(path: Path) -> list[LoggedFrame]:
    """Every frame line of a ``candump -L`` log (DROPCOUNT and other lines are skipped)."""
    text = path.read_text(encoding="ascii", errors="replace")
    return [f for f in map(parse_candump_line, text.splitlines()) if f is not None]


def vcan_unavailable(iface: str) -> str | None:
    """Why a raw CAN socket cannot be bound to ``iface`` here, or None when it can."""
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no AF_CAN support (not Linux)"
    try:
        sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        return f"kernel {os.uname().release} has no SocketCAN ({exc.strerror}): run scripts/vm-test"
    with sock:
        try:
            sock.bind((iface,))
        except OSError as exc:
            if exc.errno == errno.ENODEV:
                return f"no interface {iface}: create it with scripts/setup-vcan {iface}"
            return f"cannot bind a CAN socket to {iface}: {exc.strerror}"
    kind = Path(f"/sys/class/net/{iface}/type")
    if kind.exists() and int(kind.read_text()) != ARPHRD_CAN:
        return f"{iface} is not a CAN interface"
    return None


def missing_tools(names: Iterable[str]) -> list[str]:
    """The names in ``names`` that are not executables on PATH."""
    return [n for n in names if shutil.which(n) is None]


def wait_until(predicate: Callable[[], bool], timeout_s: float, poll_s: float = 0.02) -> bool:
    """Poll ``predicate`` until it is true or ``timeout_s`` passes; its final value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return predicate()


def _raw_receivers(iface: str) -> int:
    """How many raw-socket receive filters the kernel lists for ``iface`` (-1 if unknown)."""
    try:
        text = Path("/proc/net/can/rcvlist_all").read_text()
    except OSError:
        return -1
    return sum(1 for line in text.splitlines() if line.split()[:1] == [iface])


def cansend(iface: str, frame: str) -> None:
    """Send one frame with can-utils' ``cansend`` (``ID#DATA`` syntax); raise on failure."""
    subprocess.run(["cansend", iface, frame], check=True, timeout=30, capture_output=True)


class Candump:
    """A ``candump -L`` process writing one interface's traffic to a log file."""

    def __init__(self, iface: str, path: Path) -> None:
        self.iface = iface
        self.path = path
        self._out: IO[bytes] | None = None
        self._proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout_s: float = 30.0) -> Candump:
        """Start candump and return once the kernel lists its receive filter on the interface."""
        before = _raw_receivers(self.iface)
        self._out = self.path.open("wb")
        # -D: keep running while the interface is down; -d: log DROPCOUNT lines on overflow
        self._proc = subprocess.Popen(
            ["candump", "-L", "-D", "-d", "-r", str(4 << 20), self.iface], stdout=self._out
        )
        if before < 0:
            time.sleep(0.5)
        elif not wait_until(lambda: _raw_receivers(self.iface) > before, timeout_s):
            raise RuntimeError(f"candump did not attach to {self.iface} within {timeout_s} s")
        return self

    def frames(self) -> list[LoggedFrame]:
        """The frames logged so far."""
        if self._out is not None:
            self._out.flush()
        return read_candump_log(self.path)

    def stop(self) -> list[LoggedFrame]:
        """Stop candump (SIGTERM lets it finish its last line) and return the whole log."""
        if self._proc is not None and self._proc.poll() is None:
            self._proc.send_signal(signal.SIGTERM)
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._out is not None:
            self._out.close()
            self._out = None
        return read_candump_log(self.path)


def shipped_dbc_path() -> contextlib.AbstractContextManager[Path]:
    """The shipped DBC as a file path (context manager), for command-line tools."""
    return resources.as_file(resources.files("omnid.protocol").joinpath("omnid.dbc"))


@cache
def shipped_dbc() -> cantools.database.can.Database:
    """The DBC that ships in the omnid package, loaded by cantools."""
    text = resources.files("omnid.protocol").joinpath("omnid.dbc").read_text(encoding="utf-8")
    db = cantools.database.load_string(text, database_format="dbc", strict=True)
    assert isinstance(db, cantools.database.can.Database)
    return db


@dataclass(frozen=True)
class Decoded:
    """A logged frame decoded with the shipped DBC."""

    timestamp_s: float
    name: str
    signals: dict[str, Any]
    frame: LoggedFrame


def decode_frames(frames: Iterable[LoggedFrame]) -> list[Decoded]:
    """Decode the standard data frames the DBC knows; others are left out."""
    db = shipped_dbc()
    known = {m.frame_id: m for m in db.messages}
    out = []
    for f in frames:
        msg = known.get(f.can_id)
        if msg is None or f.is_extended or f.is_remote or f.is_error or f.is_fd:
            continue
        if len(f.data) != msg.length:
            continue
        signals = msg.decode(f.data, decode_choices=False)
        assert isinstance(signals, dict)
        out.append(Decoded(f.timestamp_s, msg.name, signals, f))
    return out


def command(node: int, rpm: float, mode: int, counter: int) -> str:
    """``MCn_Command`` in cansend syntax, laid out by hand from the protocol table.

    >>> command(1, 100.0, 1, 7)
    '201#E803000001070000'
    """
    data = struct.pack("<iBBxx", round(rpm * 10), mode, counter)
    return f"{0x200 + node:03X}#{data.hex().upper()}"


def request(node: int, op: int, index: int, value: float = 0.0) -> str:
    """``MCn_Request`` in cansend syntax (op 0x40 read, 0x23 write; value float32).

    >>> request(2, 0x23, 0x01, 0.5)
    '602#230100000000003F'
    """
    data = struct.pack("<BBxxf", op, index, value)
    return f"{0x600 + node:03X}#{data.hex().upper()}"


def named(decoded: Iterable[Decoded], name: str) -> list[Decoded]:
    """The decoded frames of one message name, in order."""
    return [d for d in decoded if d.name == name]


def omnid_command() -> list[str]:
    """The ``omnid`` command: ``$OMNID_VCAN_COMMAND`` (split like a shell would) if set, else
    the console script of the running venv, else the one on PATH."""
    override = os.environ.get("OMNID_VCAN_COMMAND")
    if override:
        return shlex.split(override)
    beside = Path(sys.executable).with_name("omnid")
    if beside.exists():
        return [str(beside)]
    found = shutil.which("omnid")
    if found is None:
        raise RuntimeError("the omnid command is not installed: pip install -e .")
    return [found]


class Daemon:
    """``omnid run --channel IFACE ...`` as a subprocess, its output in a log file."""

    def __init__(self, iface: str, args: Sequence[str], log_path: Path) -> None:
        self.iface = iface
        self.argv = [*omnid_command(), "run", "--channel", iface, *args]
        self.log_path = log_path
        self._log: IO[bytes] | None = None
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> Daemon:
        """Start the process (in its own session, so a stray signal cannot reach pytest)."""
        self._log = self.log_path.open("wb")
        self._log.write(("$ " + " ".join(self.argv) + "\n").encode())
        self._log.flush()
        self.proc = subprocess.Popen(
            self.argv,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        return self

    def alive(self) -> bool:
        """True while the process runs."""
        return self.proc is not None and self.proc.poll() is None

    def log_text(self) -> str:
        """What the daemon printed so far."""
        if self._log is not None:
            self._log.flush()
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def terminate(self, timeout_s: float = 10.0) -> tuple[int | None, float]:
        """SIGTERM; (exit code or None if it had to be killed, seconds until it exited)."""
        assert self.proc is not None
        start = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            rc: int | None = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            rc = None
        elapsed = time.monotonic() - start
        if self._log is not None:
            self._log.close()
            self._log = None
        return rc, elapsed


class Client:
    """The python-can SocketCAN client (vcan_client.py) in a second process."""

    def __init__(self, iface: str, *args: str) -> None:
        script = Path(__file__).with_name("vcan_client.py")
        self.proc = subprocess.Popen(
            [sys.executable, str(script), iface, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if line.strip() != "ready":
            _, err = self.proc.communicate(timeout=30)
            raise RuntimeError(f"client did not start: {line!r} {err}")

    def result(self, timeout_s: float = 120.0) -> dict[str, Any]:
        """Wait for the client to finish; its JSON summary."""
        out, err = self.proc.communicate(timeout=timeout_s)
        if self.proc.returncode != 0:
            raise RuntimeError(f"client failed ({self.proc.returncode}): {err}")
        summary: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
        return summary
