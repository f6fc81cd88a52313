"""One socketcand client connection: its mode, its bounded queue, its answers to commands.

Runs on the server's event loop. Frames for the client go straight to the transport while it
keeps up; while the transport is paused (the kernel buffers are full) they wait in a queue of
at most ``queue_frames`` frames, beyond which the client is dropped. Reads are taken in small
slices so one client's flood never holds the interpreter for long.
"""

from __future__ import annotations

import asyncio
import logging
import socket
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.protocol import CanFrame
from omnid.socketcand import lines
from omnid.socketcand.stream import ElementReader, StreamError

if TYPE_CHECKING:
    from omnid.socketcand.server import SocketcandServer

log = logging.getLogger("omnid.socketcand")

#: after the ``< ok >`` of ``< rawmode >``, frames wait this long, so that the ok reaches the
#: client in a read of its own (python-can's client compares that read with "< ok >")
RAWMODE_SETTLE_S = 0.2
#: bytes read from a client per loop iteration
READ_SLICE_BYTES = 2048
#: kernel send buffer of a client socket (bounds what hides from the queue's count)
SEND_BUFFER_BYTES = 65536
#: transport buffer above which frames wait in the queue
WRITE_HIGH_BYTES = 16384
#: shortest period of a BCM send job, and the most jobs / subscriptions per client
MIN_JOB_INTERVAL_S = 0.001
MAX_JOBS = 64
MAX_SUBSCRIPTIONS = 256

FrameKey = tuple[int, bool]


@dataclass
class _Subscription:
    interval_s: float
    mask: bytes | None  #: a content filter: deliver when the masked data changes
    last_s: float = float("-inf")
    last_masked: bytes | None = None

    def wants(self, data: bytes, now_s: float) -> bool:
        if now_s - self.last_s < self.interval_s:
            return False
        if self.mask is not None:
            masked = bytes(a & b for a, b in zip(data, self.mask, strict=False))
            if masked == self.last_masked:
                return False
            self.last_masked = masked
        self.last_s = now_s
        return True


class Connection(asyncio.BufferedProtocol):
    """The server side of one client (socketcand modes NO_BUS, BCM and RAW)."""

    def __init__(self, server: SocketcandServer) -> None:
        self.server = server
        self.peer = "?"
        self.mode = "nobus"
        self.channel: str | None = None  #: the bus this client opened
        self._reader = ElementReader(server.params.max_line_bytes)
        self._buffer = bytearray(READ_SLICE_BYTES)
        self._transport: asyncio.Transport | None = None
        self._queue: deque[bytes] = deque()
        self._queued_frames = 0
        self._paused = False
        self._holdoff = False
        self._closed = False
        self._subs: dict[FrameKey, _Subscription] = {}
        self._jobs: dict[FrameKey, tuple[asyncio.TimerHandle, CanFrame]] = {}

    # -- transport callbacks -----------------------------------------------------------------

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        """Greet with ``< hi >``, or refuse when the server is full."""
        assert isinstance(transport, asyncio.Transport)
        self._transport = transport
        peer = transport.get_extra_info("peername")
        self.peer = f"{peer[0]}:{peer[1]}" if peer else "?"
        sock = transport.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
        transport.set_write_buffer_limits(high=WRITE_HIGH_BYTES)
        if not self.server.admit(self):
            transport.write(lines.format_error("too many clients"))
            self._closed = True
            transport.close()
            return
        log.info("socketcand: client %s connected", self.peer)
        self._emit(lines.HI)

    def get_buffer(self, sizehint: int) -> memoryview:
        """Read at most one small slice per loop iteration."""
        return memoryview(self._buffer)

    def buffer_updated(self, nbytes: int) -> None:
        """Handle every complete element in the slice just read."""
        for element in self._reader.feed(bytes(self._buffer[:nbytes])):
            if self._closed:
                return
            if isinstance(element, StreamError):
                self._stream_error(element)
            else:
                self._handle(lines.parse_command(element))

    def eof_received(self) -> bool:
        """The client closed its side: close ours too."""
        return False

    def connection_lost(self, exc: Exception | None) -> None:
        """Forget the client; cancel its send jobs."""
        self._closed = True
        for handle, _ in self._jobs.values():
            handle.cancel()
        self._jobs.clear()
        if self._reader.pending:
            self.server.count("half_sent_commands")
        self.server.release(self)
        log.info("socketcand: client %s disconnected", self.peer)

    def pause_writing(self) -> None:
        """The transport buffer is full: frames now wait in the bounded queue."""
        self._paused = True

    def resume_writing(self) -> None:
        """The client caught up: hand the queue to the transport."""
        self._paused = False
        self._flush()

    # -- output ------------------------------------------------------------------------------

    def _emit(self, data: bytes, frames: int = 0) -> None:
        """Send or queue ``data`` (``frames`` frame lines); drop the client past the bound."""
        if self._closed or self._transport is None:
            return
        if self._paused or self._holdoff:
            self._queue.append(data)
            self._queued_frames += frames
            # the settle time after rawmode is short and bounded: only a stall counts
            if self._paused and self._queued_frames > self.server.params.queue_frames:
                self._drop()
            return
        self._transport.write(data)
        self.server.count("frames_to_clients", frames)

    def _flush(self) -> None:
        if self._queue and not self._closed and self._transport is not None:
            self._transport.write(b"".join(self._queue))
            self.server.count("frames_to_clients", self._queued_frames)
            self._queue.clear()
            self._queued_frames = 0

    def _drop(self) -> None:
        self.server.count("clients_dropped")
        log.warning(
            "socketcand: client %s dropped: it stopped reading (%d frames waiting, "
            "socketcand.queue_frames = %d)",
            self.peer,
            self._queued_frames,
            self.server.params.queue_frames,
        )
        self._queue.clear()
        self._closed = True
        assert self._transport is not None
        self._transport.abort()

    def _error(self, reason: str) -> None:
        self.server.count("command_errors")
        self._emit(lines.format_error(reason))

    def close(self) -> None:
        """Close the connection now (server shutdown)."""
        if self._transport is not None and not self._transport.is_closing():
            self._transport.abort()

    # -- frames from the bus -----------------------------------------------------------------

    def on_bus(self, frames: list[tuple[CanFrame, float]], packed: bytes) -> None:
        """Frames seen on the bus: all of them in RAW mode, the subscribed ones in BCM mode."""
        if self.mode == "raw":
            self._emit(packed, len(frames))
        elif self._subs:
            for frame, ts in frames:
                sub = self._subs.get((frame.can_id, frame.is_extended))
                if sub is not None and sub.wants(frame.data, ts):
                    self._emit(lines.format_frame(frame, ts, spaced=True), 1)

    # -- commands ----------------------------------------------------------------------------

    def _stream_error(self, error: StreamError) -> None:
        self.server.count("malformed_lines")
        reason = {
            "garbage": "garbage outside elements skipped",
            "unterminated": "unterminated element before the next one",
            "too_long": f"line too long (max {self.server.params.max_line_bytes} bytes)",
        }[error.kind]
        self._error(reason)

    def _handle(self, cmd: lines.Command) -> None:
        handler = _HANDLERS.get(type(cmd))
        if isinstance(cmd, lines.Malformed):
            self.server.count("malformed_lines")
            self._error(cmd.reason)
        elif isinstance(cmd, lines.Unsupported):
            self._error(f"{cmd.name} not supported")
        elif self.mode == "nobus" and not isinstance(cmd, lines.Open | lines.Echo):
            self._error("no bus open: open CHANNEL first")
        elif handler is not None:
            handler(self, cmd)

    def _open(self, cmd: lines.Open) -> None:
        if self.mode != "nobus":
            self._error("a bus is already open")
        elif cmd.channel not in self.server.channels:
            # as socketcand: an error, then the connection ends
            has = ", ".join(self.server.channels)
            self._error(f"could not open bus {cmd.channel}: this server has {has}")
            self._closed = True
            assert self._transport is not None
            self._transport.close()
        else:
            self.mode, self.channel = "bcm", cmd.channel
            self._emit(lines.OK)

    def _switch(self, cmd: lines.SwitchMode) -> None:
        if cmd.mode not in ("rawmode", "bcmmode"):
            self._error(f"{cmd.mode} not supported")
            return
        self._clear_bcm()
        self._emit(lines.OK)
        if cmd.mode == "rawmode" and self.mode != "raw":
            self._holdoff = True
            asyncio.get_running_loop().call_later(RAWMODE_SETTLE_S, self._end_holdoff)
        self.mode = "raw" if cmd.mode == "rawmode" else "bcm"

    def _end_holdoff(self) -> None:
        self._holdoff = False
        if not self._paused:
            self._flush()

    def _clear_bcm(self) -> None:
        for handle, _ in self._jobs.values():
            handle.cancel()
        self._jobs.clear()
        self._subs.clear()

    def _echo(self, cmd: lines.Echo) -> None:
        self._emit(lines.ECHO)

    def _send(self, cmd: lines.Send) -> None:
        error = self.server.send(self, cmd.frame)
        if error:
            self._error(error)

    # -- BCM mode ----------------------------------------------------------------------------

    def _bcm_only(self, what: str) -> bool:
        if self.mode != "bcm":
            self._error(f"{what} needs BCM mode (bcmmode)")
            return False
        return True

    def _add(self, cmd: lines.AddJob) -> None:
        key = (cmd.frame.can_id, cmd.frame.is_extended)
        if not self._bcm_only("add"):
            return
        if cmd.interval_s < MIN_JOB_INTERVAL_S:
            self._error(f"interval below {MIN_JOB_INTERVAL_S * 1e3:g} ms")
        elif key not in self._jobs and len(self._jobs) >= MAX_JOBS:
            self._error(f"at most {MAX_JOBS} send jobs")
        else:
            if key in self._jobs:
                self._jobs[key][0].cancel()
            loop = asyncio.get_running_loop()
            self._schedule(key, cmd.frame, cmd.interval_s, loop.time())

    def _schedule(self, key: FrameKey, frame: CanFrame, interval_s: float, due_s: float) -> None:
        loop = asyncio.get_running_loop()
        fire: Callable[[], None] = lambda: self._fire(key, interval_s, due_s)  # noqa: E731
        self._jobs[key] = (loop.call_at(due_s, fire), frame)

    def _fire(self, key: FrameKey, interval_s: float, due_s: float) -> None:
        job = self._jobs.get(key)
        if job is None or self._closed:
            return
        frame = job[1]
        self.server.send(self, frame)
        now = asyncio.get_running_loop().time()
        nxt = due_s + interval_s
        if nxt < now:  # late: skip to the next deadline, never burst
            nxt += (int((now - nxt) / interval_s) + 1) * interval_s
        self._schedule(key, frame, interval_s, nxt)

    def _update(self, cmd: lines.UpdateJob) -> None:
        key = (cmd.frame.can_id, cmd.frame.is_extended)
        if not self._bcm_only("update"):
            return
        if key not in self._jobs:
            self._error(f"no send job for {cmd.frame.can_id:X}")
        else:
            self._jobs[key] = (self._jobs[key][0], cmd.frame)

    def _delete(self, cmd: lines.DeleteJob) -> None:
        if not self._bcm_only("delete"):
            return
        job = self._jobs.pop((cmd.can_id, cmd.is_extended), None)
        if job is None:
            self._error(f"no send job for {cmd.can_id:X}")
        else:
            job[0].cancel()

    def _subscribe(self, cmd: lines.Subscribe | lines.Filter) -> None:
        if not self._bcm_only(type(cmd).__name__.lower()):
            return
        key = (cmd.can_id, cmd.is_extended)
        if key not in self._subs and len(self._subs) >= MAX_SUBSCRIPTIONS:
            self._error(f"at most {MAX_SUBSCRIPTIONS} subscriptions")
            return
        mask = cmd.mask if isinstance(cmd, lines.Filter) else None
        self._subs[key] = _Subscription(cmd.interval_s, mask)

    def _unsubscribe(self, cmd: lines.Unsubscribe) -> None:
        if not self._bcm_only("unsubscribe"):
            return
        if self._subs.pop((cmd.can_id, cmd.is_extended), None) is None:
            self._error(f"no subscription for {cmd.can_id:X}")


_HANDLERS: dict[type, Callable[[Connection, lines.Command], None]] = {
    lines.Open: Connection._open,  # type: ignore[dict-item]
    lines.SwitchMode: Connection._switch,  # type: ignore[dict-item]
    lines.Echo: Connection._echo,  # type: ignore[dict-item]
    lines.Send: Connection._send,  # type: ignore[dict-item]
    lines.AddJob: Connection._add,  # type: ignore[dict-item]
    lines.UpdateJob: Connection._update,  # type: ignore[dict-item]
    lines.DeleteJob: Connection._delete,  # type: ignore[dict-item]
    lines.Subscribe: Connection._subscribe,  # type: ignore[dict-item]
    lines.Filter: Connection._subscribe,  # type: ignore[dict-item]
    lines.Unsubscribe: Connection._unsubscribe,  # type: ignore[dict-item]
}
