"""sd_notify client: tell systemd about readiness, status, watchdog and shutdown.

Pure Python, no dependency. One datagram per message to the AF_UNIX socket named by
``$NOTIFY_SOCKET`` (a leading ``@`` is the abstract namespace). When the variable is unset
every call is a no-op that returns False, so the daemon can call it unconditionally.
A send failure never raises into the caller: it is counted, logged once, and returns False.
"""

from __future__ import annotations

import logging
import os
import re
import socket
from collections.abc import Mapping
from types import TracebackType

__all__ = ["SdNotifier"]

_log = logging.getLogger(__name__)
_KEY_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")


def _socket_address(raw: str) -> str | bytes | None:
    """Turn ``$NOTIFY_SOCKET`` into a sendto() address, or None when unsupported."""
    if raw.startswith("@") and len(raw) > 1:
        return b"\0" + raw[1:].encode()
    if raw.startswith("/"):
        return raw
    return None


def _watchdog_interval(environ: Mapping[str, str], pid: int) -> float | None:
    """Half of ``$WATCHDOG_USEC`` in seconds, or None when the watchdog is not ours."""
    usec_text = environ.get("WATCHDOG_USEC")
    if not usec_text:
        return None
    try:
        usec = int(usec_text)
    except ValueError:
        _log.warning("ignoring WATCHDOG_USEC=%r: not an integer", usec_text)
        return None
    if usec <= 0:
        _log.warning("ignoring WATCHDOG_USEC=%r: must be > 0", usec_text)
        return None
    pid_text = environ.get("WATCHDOG_PID")
    if pid_text:
        try:
            watchdog_pid = int(pid_text)
        except ValueError:
            _log.warning("ignoring watchdog: WATCHDOG_PID=%r is not an integer", pid_text)
            return None
        if watchdog_pid != pid:
            return None
    return usec / 2e6


class SdNotifier:
    """Sends sd_notify messages; build one with :meth:`from_env`.

    ``counters`` holds ``sent`` and ``failed`` datagram counts.
    """

    def __init__(self, address: str | bytes | None, watchdog_interval_s: float | None = None):
        self._address = address
        self._watchdog_interval_s = watchdog_interval_s if address is not None else None
        self._socket: socket.socket | None = None
        self._next_watchdog_s: float | None = None
        self._failure_logged = False
        self.counters: dict[str, int] = {"sent": 0, "failed": 0}

    @classmethod
    def from_env(
        cls, environ: Mapping[str, str] = os.environ, *, pid: int | None = None
    ) -> SdNotifier:
        """Read ``NOTIFY_SOCKET``, ``WATCHDOG_USEC`` and ``WATCHDOG_PID`` from ``environ``.

        ``pid`` is the pid compared with ``WATCHDOG_PID`` (default: this process).
        """
        raw = environ.get("NOTIFY_SOCKET", "")
        if not raw:
            return cls(None)
        address = _socket_address(raw)
        if address is None:
            _log.warning("sd_notify disabled: unsupported NOTIFY_SOCKET=%r", raw)
            return cls(None)
        interval = _watchdog_interval(environ, os.getpid() if pid is None else pid)
        return cls(address, interval)

    @property
    def enabled(self) -> bool:
        """True when a notify socket is configured."""
        return self._address is not None

    @property
    def watchdog_interval_s(self) -> float | None:
        """Period at which to send WATCHDOG=1 (half of WATCHDOG_USEC), or None when off."""
        return self._watchdog_interval_s

    def notify(self, text: str | None = None, /, **fields: object) -> bool:
        """Send raw ``text`` and/or ``KEY=value`` fields in one datagram; True when sent.

        Field names are upper-cased (``notify(status="x")`` sends ``STATUS=x``); a value
        must not contain a newline. Raises ValueError on a malformed field, never on I/O.
        """
        lines = [text] if text else []
        for key, value in fields.items():
            name = key.upper()
            if not _KEY_RE.match(name):
                raise ValueError(f"sd_notify field name {key!r} must match {_KEY_RE.pattern}")
            value_text = "1" if value is True else "0" if value is False else str(value)
            if "\n" in value_text:
                raise ValueError(f"sd_notify field {name} must not contain a newline")
            lines.append(f"{name}={value_text}")
        if not lines:
            raise ValueError("sd_notify message is empty")
        return self._send("\n".join(lines).encode())

    def ready(self, status: str | None = None) -> bool:
        """READY=1 (plus STATUS= when given): startup finished."""
        if status is None:
            return self.notify(READY=1)
        return self.notify(READY=1, STATUS=_one_line(status))

    def status(self, text: str) -> bool:
        """STATUS=text, shown by ``systemctl status``; newlines become spaces."""
        return self.notify(STATUS=_one_line(text))

    def stopping(self) -> bool:
        """STOPPING=1: shutdown has begun."""
        return self.notify(STOPPING=1)

    def watchdog(self) -> bool:
        """WATCHDOG=1: the loop is alive. Sent even when no watchdog interval is known."""
        return self.notify(WATCHDOG=1)

    def watchdog_if_due(self, now_s: float) -> bool:
        """Send WATCHDOG=1 when ``now_s`` (a monotonic clock) reached the next deadline.

        Deadlines are absolute (previous deadline + interval), so a late call does not drift
        the cadence; after a stall longer than one interval the schedule restarts from now.
        Returns True when a datagram was sent. No-op when the watchdog is off.
        """
        interval = self._watchdog_interval_s
        if interval is None:
            return False
        due = self._next_watchdog_s
        if due is not None and now_s < due:
            return False
        nxt = now_s + interval if due is None else due + interval
        self._next_watchdog_s = nxt if nxt > now_s else now_s + interval
        return self.watchdog()

    def close(self) -> None:
        """Close the socket; later calls reopen it."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None

    def __enter__(self) -> SdNotifier:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _send(self, payload: bytes) -> bool:
        if self._address is None:
            return False
        try:
            if self._socket is None:
                sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
                sock.setblocking(False)  # never stall the control loop on a full queue
                self._socket = sock
            self._socket.sendto(payload, self._address)
        except OSError as exc:
            self.counters["failed"] += 1
            if not self._failure_logged:
                self._failure_logged = True
                _log.warning("sd_notify send failed (further failures only counted): %s", exc)
            return False
        self.counters["sent"] += 1
        return True


def _one_line(text: str) -> str:
    return " ".join(text.splitlines())
