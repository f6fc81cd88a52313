"""The python-can edge of the bus: bus spec, frame conversion, error classification.

With :mod:`omnid.daemon.transport` the only place where ``can.Message`` exists: frames cross into
the daemon as :class:`~omnid.protocol.CanFrame`.
"""

from __future__ import annotations

import errno
import logging
import queue
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import can
from can.interfaces.virtual import VirtualBus

from omnid.errors import OperationError
from omnid.protocol import CanFrame
from omnid.protocol.fastpath import frame_builder

_TRANSIENT_ERRNOS = {errno.ENOBUFS, errno.EAGAIN, errno.EINTR}
_TRANSIENT_TEXT = ("buffer full", "one or more recipients", "timed out")
_new_frame = frame_builder(CanFrame)  # positional, skips the frozen __init__ (hot path)


#: the logger of python-can's socketcand client
SOCKETCAND_CLIENT_LOGGER = "can.interfaces.socketcand.socketcand"


class _NoIncompleteMessage(logging.Filter):
    """Drops python-can's socketcand client's ``Got incomplete message => waiting for more
    data``: a WARNING at every TCP read that ends inside a frame line, not an error (the client
    keeps the part and completes it with the next read); its other warnings pass."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Got incomplete message")


_NO_INCOMPLETE = _NoIncompleteMessage()


def quiet_socketcand_client() -> None:
    """Silence the socketcand client's ``Got incomplete message`` lines (idempotent)."""
    logging.getLogger(SOCKETCAND_CLIENT_LOGGER).addFilter(_NO_INCOMPLETE)


class BusAttachError(OperationError, RuntimeError):
    """The bus could not be opened at start; the message names the fix."""


@dataclass(frozen=True)
class BusSpec:
    """Arguments of ``can.Bus``; ``kwargs`` are passed through (``--bus-arg key=value``)."""

    interface: str
    channel: str
    kwargs: dict[str, object] = field(default_factory=dict)

    def open(self) -> can.BusABC:
        """Open the bus (raises whatever python-can raises); a socketcand client's
        ``Got incomplete message`` log lines are silenced (:func:`quiet_socketcand_client`)."""
        if self.interface == "socketcand":
            quiet_socketcand_client()
        extra: dict[str, Any] = dict(self.kwargs)
        return can.Bus(interface=self.interface, channel=self.channel, **extra)

    def describe(self) -> str:
        """``socketcan:vcan0`` plus extra arguments."""
        extra = "".join(f" {k}={v!r}" for k, v in self.kwargs.items())
        return f"{self.interface}:{self.channel}{extra}"


def to_message(frame: CanFrame) -> can.Message:
    """CanFrame -> can.Message (``is_extended_id`` always explicit)."""
    return can.Message(
        arbitration_id=frame.can_id,
        data=frame.data,
        dlc=len(frame.data),
        is_extended_id=frame.is_extended,
        is_remote_frame=frame.is_remote,
        is_error_frame=frame.is_error,
        is_fd=frame.is_fd,
        check=False,
    )


class VirtualSender:
    """Puts frames on a python-can ``virtual`` channel as ``VirtualBus.send`` does, without its
    per-receiver ``deepcopy``: one ``can.Message`` built per receiver straight from the frame.

    Each receiver gets its own message (its own ``data`` bytearray, ``is_rx`` True but for the
    sender's own queue, which gets one only with ``receive_own_messages``), stamped with
    ``time.time()`` (``0.0`` with ``preserve_timestamps``, as a CanFrame carries no stamp); a
    full queue raises ``CanOperationError`` after every other receiver got the frame, as
    python-can does.
    """

    def __init__(self, bus: VirtualBus) -> None:
        self.bus = bus

    def send(self, frames: Sequence[CanFrame]) -> int:
        """Put ``frames`` in order; returns how many went (all): :class:`VirtualQueueFull` says
        how many went before the frame a queue had no room for."""
        bus = self.bus
        bus._check_if_open()
        own, channel, own_too = bus.queue, bus.channel_id, bus.receive_own_messages
        stamp = _stamp_zero if bus.preserve_timestamps else time.time
        message = can.Message
        for k, frame in enumerate(frames):
            data, ts, full = frame.data, stamp(), False
            for q in bus.channel:
                if q is own and not own_too:
                    continue
                msg = message(
                    timestamp=ts,
                    arbitration_id=frame.can_id,
                    is_extended_id=frame.is_extended,
                    is_remote_frame=frame.is_remote,
                    is_error_frame=frame.is_error,
                    channel=channel,
                    dlc=len(data),
                    data=data,
                    is_fd=frame.is_fd,
                    is_rx=q is not own,
                    check=False,
                )
                try:
                    q.put_nowait(msg)
                except queue.Full:
                    full = True
            if full:
                raise VirtualQueueFull(k)
        return len(frames)


class VirtualQueueFull(OperationError, can.CanOperationError):
    """A receiver's queue was full for a frame (python-can's words); ``sent`` went before it."""

    def __init__(self, sent: int) -> None:
        super().__init__("Could not send message to one or more recipients")
        self.sent = sent


def _stamp_zero() -> float:
    return 0.0


def from_message(msg: can.Message) -> CanFrame:
    """can.Message -> CanFrame; an RTR frame keeps no data bytes."""
    remote, fd = bool(msg.is_remote_frame), bool(msg.is_fd)
    data = b"" if remote else bytes(msg.data if fd else msg.data[: msg.dlc])
    return _new_frame(
        msg.arbitration_id, data, bool(msg.is_extended_id), remote, bool(msg.is_error_frame), fd
    )


def is_transient(exc: BaseException) -> bool:
    """Whether a send error means "try again shortly" (ENOBUFS, a full transmit buffer)."""
    code = getattr(exc, "error_code", None) or getattr(exc, "errno", None)
    if code in _TRANSIENT_ERRNOS:
        return True
    text = str(exc).lower()
    return isinstance(exc, can.CanOperationError) and any(t in text for t in _TRANSIENT_TEXT)


def _errno(exc: BaseException) -> int | None:
    """The OS error number behind ``exc`` (python-can may wrap the ``OSError``)."""
    for err in (exc, exc.__cause__, exc.__context__):
        code = getattr(err, "errno", None) or getattr(err, "error_code", None)
        if isinstance(code, int):
            return code
    return None


def attach_hint(spec: BusSpec, exc: BaseException) -> str:
    """The message of a failed first attach, naming the fix that fits the cause."""
    if spec.interface != "socketcan":
        return f"cannot open python-can bus {spec.describe()} ({type(exc).__name__}: {exc})"
    if _errno(exc) == errno.EAFNOSUPPORT:
        return (
            f"cannot open SocketCAN interface {spec.channel!r}: this kernel has no SocketCAN "
            f"support ({exc}), so no CAN interface can exist here. Instead: the in-process bus "
            f"(omnid run --interface virtual --channel {spec.channel}), the offline model "
            "(omnid simulate --out out/), or a real vcan in a VM (scripts/vm-test, see "
            "docs/testing.md)"
        )
    return (
        f"cannot open SocketCAN interface {spec.channel!r} ({exc}). Create it with "
        f"'sudo scripts/setup-vcan {spec.channel}' (vcan), bring it up with "
        f"'ip link set {spec.channel} up', or choose another bus, e.g. --interface virtual"
    )
