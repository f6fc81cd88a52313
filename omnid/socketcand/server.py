"""The socketcand TCP server: its own thread, event loop and python-can bus (one per channel).

The server never touches the daemon's loop or bus. It opens a second bus on the same
interface and channel (python-can ``virtual`` delivers between the buses of one channel; a
second SocketCAN socket sees every frame), a reader thread hands each batch of received
frames to the server's loop, and the loop fans them out to every client. A frame a client
sends goes onto the bus and to the other clients, as on a real bus (never back to itself).
A team's server serves every robot's channel: a client opens one by name (``< open vcan1 >``)
and sees and sends that bus's frames only.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections.abc import Callable, Sequence

import can

from omnid.daemon.busio import BusSpec, from_message, to_message
from omnid.protocol import CanFrame
from omnid.socketcand import lines
from omnid.socketcand.beacon import Beacon
from omnid.socketcand.connection import Connection
from omnid.socketcand.params import SocketcandParams

log = logging.getLogger("omnid.socketcand")

#: frames taken from the bus per hand-over to the loop
_BATCH_FRAMES = 256
_RECV_TIMEOUT_S = 0.1
_THREAD_JOIN_S = 5.0

COUNTERS = (
    "clients",
    "clients_total",
    "clients_refused",
    "clients_dropped",
    "frames_to_clients",
    "frames_from_clients",
    "bus_frames",
    "frames_skipped",
    "malformed_lines",
    "command_errors",
    "half_sent_commands",
    "send_errors",
)


def _resolve(future: asyncio.Future[None]) -> None:
    if not future.done():
        future.set_result(None)


class SocketcandServer:
    """Serve ``spec``'s bus over socketcand at ``params.listen``; :meth:`start`, then :meth:`close`.

    ``open_bus`` replaces ``spec.open()`` (tests); ``more`` are further buses served by
    channel name (a team's). :attr:`address` is the bound (host, port), so port 0 can be used
    and read back.
    """

    def __init__(
        self,
        params: SocketcandParams,
        spec: BusSpec,
        open_bus: Callable[[], can.BusABC] | None = None,
        more: Sequence[BusSpec] = (),
    ) -> None:
        self.params = params
        self.spec = spec
        self.channel = spec.channel
        self.specs = {spec.channel: spec, **{s.channel: s for s in more}}
        self.channels = tuple(self.specs)  #: the bus names a client may open
        self.address: tuple[str, int] = params.address
        self._open_bus = open_bus or spec.open
        self._counters = dict.fromkeys(COUNTERS, 0)
        self._connections: set[Connection] = set()
        self._buses: dict[str, can.BusABC] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Future[None] | None = None
        self._ready = threading.Event()
        self._start_error: BaseException | None = None
        self._stopping = threading.Event()
        self._threads: list[threading.Thread] = []

    # -- lifecycle (caller's thread) ---------------------------------------------------------

    def start(self, timeout_s: float = 10.0) -> tuple[str, int]:
        """Open the bus, bind, start the threads; the bound address. Raises OSError on bind."""
        self._buses[self.channel] = self._open_bus()
        for channel, spec in self.specs.items():
            if channel not in self._buses:
                self._buses[channel] = spec.open()
        loop_thread = threading.Thread(target=self._main, name="omnid-socketcand", daemon=True)
        self._threads = [loop_thread]
        loop_thread.start()
        if not self._ready.wait(timeout_s):
            self.close()
            raise TimeoutError("socketcand server did not start")
        if self._start_error is not None:
            error = self._start_error
            self.close()
            raise error
        for channel in self.channels:
            reader = threading.Thread(
                target=self._read_bus, args=(channel,), name="omnid-socketcand-rx", daemon=True
            )
            self._threads.append(reader)
            reader.start()
        return self.address

    def close(self) -> None:
        """Disconnect every client, stop the threads, shut the bus down (idempotent)."""
        self._stopping.set()
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # loop already closed
                loop.call_soon_threadsafe(_resolve, stop)
        for thread in self._threads:
            thread.join(_THREAD_JOIN_S)
        self._threads = []
        buses, self._buses = self._buses, {}
        for bus in buses.values():
            bus.shutdown()

    def wait_ready(self, timeout_s: float) -> bool:
        """Block until the server is bound (from any thread); False on timeout."""
        return self._ready.wait(timeout_s) and self._start_error is None

    def counters(self) -> dict[str, int]:
        """A snapshot of the counters (see :data:`COUNTERS`)."""
        return dict(self._counters)

    # -- the server's loop -------------------------------------------------------------------

    def _main(self) -> None:
        loop = self._loop = asyncio.new_event_loop()
        try:
            loop.run_until_complete(self._serve())
        except BaseException as exc:  # a bind error is reported by start()
            self._start_error = exc
        finally:
            self._ready.set()
            loop.run_until_complete(loop.shutdown_asyncgens())
            loop.close()

    async def _serve(self) -> None:
        loop = asyncio.get_running_loop()
        self._stop = loop.create_future()
        host, port = self.params.address
        server = await loop.create_server(
            lambda: Connection(self), host, port, reuse_address=True, start_serving=True
        )
        sock = server.sockets[0].getsockname()
        self.address = (str(sock[0]), int(sock[1]))
        beacon = Beacon(self.params, self.address, self.channels) if self.params.beacon else None
        if beacon is not None:
            beacon.start(loop)
        self._ready.set()
        try:
            await self._stop
        finally:
            if beacon is not None:
                beacon.close()
            server.close()
            for conn in list(self._connections):
                conn.close()
            await server.wait_closed()

    def admit(self, conn: Connection) -> bool:
        """Register a new connection unless ``max_clients`` are connected (loop thread)."""
        if len(self._connections) >= self.params.max_clients or self._stopping.is_set():
            self.count("clients_refused")
            return False
        self._connections.add(conn)
        self.count("clients_total")
        self._counters["clients"] = len(self._connections)
        return True

    def release(self, conn: Connection) -> None:
        """Forget a closed connection (loop thread)."""
        self._connections.discard(conn)
        self._counters["clients"] = len(self._connections)

    def count(self, key: str, n: int = 1) -> None:
        """Add ``n`` to counter ``key`` (loop thread)."""
        self._counters[key] += n

    # -- frames ------------------------------------------------------------------------------

    def _read_bus(self, channel: str) -> None:
        """Reader thread: block on ``channel``'s bus, hand each batch of frames to the loop."""
        bus, loop = self._buses.get(channel), self._loop
        assert bus is not None and loop is not None
        while not self._stopping.is_set():
            try:
                msg = bus.recv(_RECV_TIMEOUT_S)
                if msg is None:
                    continue
                batch = [msg]
                while len(batch) < _BATCH_FRAMES and (msg := bus.recv(0.0)) is not None:
                    batch.append(msg)
            except (can.CanError, OSError, ValueError) as exc:
                if self._stopping.is_set():
                    return
                log.warning("socketcand: reading the bus failed (%s); retrying", exc)
                self._stopping.wait(0.5)
                continue
            try:
                loop.call_soon_threadsafe(self._fan_out, batch, channel)
            except RuntimeError:  # loop closed: shutting down
                return

    def _fan_out(self, batch: list[can.Message], channel: str) -> None:
        """Loop thread: frames read from ``channel``'s bus, to every client of it."""
        frames: list[tuple[CanFrame, float]] = []
        out: list[bytes] = []
        for msg in batch:
            frame = from_message(msg)
            if frame.is_error:
                out.append(lines.format_error_frame(frame.can_id, msg.timestamp))
            elif frame.is_remote or frame.is_fd or len(frame.data) > 8:
                self._counters["frames_skipped"] += 1
            else:
                frames.append((frame, msg.timestamp))
                out.append(lines.format_frame(frame, msg.timestamp))
        self._counters["bus_frames"] += len(batch)
        self._deliver(frames, b"".join(out), None, channel)

    def _deliver(
        self,
        frames: list[tuple[CanFrame, float]],
        packed: bytes,
        source: Connection | None,
        channel: str | None,
    ) -> None:
        if not packed:
            return
        for conn in tuple(self._connections):
            if conn is not source and conn.channel == channel:
                conn.on_bus(frames, packed)

    def send(self, source: Connection, frame: CanFrame) -> str | None:
        """Loop thread: a client's frame onto the bus and to the other clients; an error text."""
        bus = self._buses.get(source.channel or "")
        if bus is None:
            return "bus closed"
        try:
            bus.send(to_message(frame), timeout=0.0)
        except (can.CanError, OSError, ValueError) as exc:
            self.count("send_errors")
            return f"send failed: {exc}"
        self.count("frames_from_clients")
        now = time.time()
        self._deliver([(frame, now)], lines.format_frame(frame, now), source, source.channel)
        return None
