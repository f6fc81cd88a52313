"""The bus edge: python-can bus attach and re-attach, bounded receive, non-blocking send with retry.

``can.Message`` exists only here and in :mod:`omnid.daemon.busio` (spec, conversion, error
classification, re-exported here): frames cross into the daemon as :class:`CanFrame`.
Receive is bounded: buses with a file descriptor are read from the event loop with at most
``rx_batch_frames`` per wake-up (the kernel socket buffer is the bound). The in-process
``virtual`` bus is polled by the owner's :meth:`BusTransport.poll` (once per control tick) when
``poll_rx`` is set: no thread, no cross-thread wake-up per frame. Other buses (most USB
adapters, ``virtual`` without ``poll_rx``) are read by one thread into a buffer of
``rx_queue_frames``. Frames beyond ``rx_queue_frames`` are dropped and counted. Sends never
block: ENOBUFS / "Transmit buffer full" puts the frame in a bounded backlog retried with
doubling delays, dropped (counted) after ``tx_retries``.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections import deque
from collections.abc import Callable

import can
from can.interfaces.virtual import VirtualBus

from omnid.daemon.busio import (
    BusAttachError,
    BusSpec,
    VirtualQueueFull,
    VirtualSender,
    attach_hint,
    from_message,
    is_transient,
    to_message,
)
from omnid.daemon.faults import FaultKnobs
from omnid.daemon.params import DaemonParams
from omnid.daemon.stats import Counters, RateLimiter
from omnid.protocol import CanFrame

__all__ = [
    "BusAttachError",
    "BusSpec",
    "BusTransport",
    "attach_hint",
    "from_message",
    "is_transient",
    "to_message",
]

log = logging.getLogger(__name__)

_READER_POLL_S = 0.05


class BusTransport:
    """One python-can bus, attached at start and re-attached whenever it goes away."""

    def __init__(
        self,
        spec: BusSpec,
        params: DaemonParams,
        counters: Counters,
        faults: FaultKnobs,
        on_frame: Callable[[CanFrame], None],
        on_state: Callable[[str, str], None],
        bus_factory: Callable[[], can.BusABC] | None = None,
        poll_rx: bool = False,
    ) -> None:
        self.spec = spec
        self.params = params
        self.counters = counters
        self.faults = faults
        self._on_frame = on_frame
        self._on_state = on_state  # (kind "bus_down" | "bus_up", reason)
        self._factory = bus_factory or spec.open
        self.poll_rx = poll_rx  # the owner calls poll() regularly: read virtual buses there
        self._polled: VirtualBus | None = None
        self._virtual: VirtualSender | None = None  # daemon.fast_path on a virtual bus
        self._loop: asyncio.AbstractEventLoop | None = None
        self.bus: can.BusABC | None = None
        self._fd: int | None = None
        self._thread: threading.Thread | None = None
        self._thread_stop = threading.Event()
        self._rxq: deque[can.Message] = deque()
        self._rx_overflow = 0  # written only by the reader thread
        self._wake_pending = False
        self._backlog: deque[CanFrame] = deque()
        self._retries = 0
        self._retry_handle: asyncio.TimerHandle | None = None
        self._reattach_task: asyncio.Task[None] | None = None
        self._down_logged = False
        self._closed = False
        self._err_log = RateLimiter(params.overrun_log_interval_s)

    @property
    def attached(self) -> bool:
        """Whether a bus is open."""
        return self.bus is not None

    async def attach(self) -> None:
        """First attach; raises :class:`BusAttachError` with a hint when the bus cannot open."""
        self._loop = asyncio.get_running_loop()
        try:
            bus = self._factory()
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            raise BusAttachError(attach_hint(self.spec, exc)) from exc
        self._start(bus)

    # -- receive -----------------------------------------------------------------------------

    def _start(self, bus: can.BusABC) -> None:
        assert self._loop is not None
        self.bus = bus
        # python-can's own VirtualBus.send only: a subclass's send (a test double) stays in use
        fast = self.params.fast_path and type(bus).send is VirtualBus.send
        self._virtual = VirtualSender(bus) if fast else None  # type: ignore[arg-type]
        fd = -1
        try:
            fd = int(bus.fileno())
        except (NotImplementedError, OSError, ValueError, AttributeError):
            fd = -1
        if fd >= 0:
            self._fd = fd
            self._loop.add_reader(fd, self._on_readable, bus)
            return
        if self.poll_rx and isinstance(bus, VirtualBus):
            self._polled = bus
            return
        self._thread_stop = threading.Event()
        self._thread = threading.Thread(
            target=self._reader,
            args=(bus, self._thread_stop, self._loop),
            name="omnid-can-rx",
            daemon=True,
        )
        self._thread.start()

    def _on_readable(self, bus: can.BusABC) -> None:
        n = 0
        try:
            while n < self.params.rx_batch_frames:
                msg = bus.recv(0.0)
                if msg is None:
                    break
                n += 1
                self._deliver(msg)
        except (can.CanError, OSError) as exc:
            self._failed(bus, exc)
        finally:
            if n:
                self.counters.inc("rx_frames", n)

    @property
    def polling(self) -> bool:
        """Whether received frames wait for :meth:`poll` (a polled ``virtual`` bus)."""
        return self._polled is not None

    def poll(self) -> None:
        """Handle the frames a polled bus holds: at most ``rx_batch_frames`` now, the rest on
        the next call; beyond ``rx_queue_frames`` waiting, the oldest are dropped and counted."""
        bus = self._polled
        if bus is None:
            return
        pending = bus.queue.qsize()
        if not pending:
            return
        p = self.params
        try:
            for _ in range(pending - min(pending, p.rx_batch_frames) - p.rx_queue_frames):
                bus.recv(0.0)
                self._rx_overflow += 1
        except (can.CanError, OSError) as exc:
            self._failed(bus, exc)
            return
        self._on_readable(bus)

    def _reader(
        self, bus: can.BusABC, stop: threading.Event, loop: asyncio.AbstractEventLoop
    ) -> None:
        bound = self.params.rx_queue_frames
        while not stop.is_set():
            try:
                msg = bus.recv(_READER_POLL_S)
            except Exception as exc:  # any bus failure ends this reader
                if not stop.is_set():
                    loop.call_soon_threadsafe(self._failed, bus, exc)
                return
            if msg is None:
                continue
            if len(self._rxq) >= bound:
                self._rx_overflow += 1
                continue
            self._rxq.append(msg)
            if not self._wake_pending:
                self._wake_pending = True
                try:
                    loop.call_soon_threadsafe(self._drain)
                except RuntimeError:  # loop closed during shutdown
                    return

    def _drain(self) -> None:
        self._wake_pending = False
        rxq = self._rxq
        n = 0
        while rxq and n < self.params.rx_batch_frames:
            n += 1
            self._deliver(rxq.popleft())
        if n:
            self.counters.inc("rx_frames", n)
        if rxq and not self._wake_pending and self._loop is not None:
            self._wake_pending = True
            self._loop.call_soon(self._drain)

    def _deliver(self, msg: can.Message) -> None:
        """Convert and hand on one received frame (the caller counts ``rx_frames``)."""
        try:
            frame = from_message(msg)
        except (ValueError, TypeError):
            self.counters.inc("rx_unconvertible")
            return
        self._via_faults(frame, "rx_fault_dropped", self._handle)

    def _via_faults(self, frame: CanFrame, dropped: str, then: Callable[[CanFrame], None]) -> None:
        """Hand ``frame`` to ``then`` through the fault knobs: dropped (counted) or delayed."""
        faults = self.faults
        if faults.active:
            if faults.drop():
                self.counters.inc(dropped)
                return
            if faults.delay_s > 0.0 and self._loop is not None:
                self._loop.call_later(faults.delay_s, then, frame)
                return
        then(frame)

    def _handle(self, frame: CanFrame) -> None:
        try:
            self._on_frame(frame)
        except Exception:
            self.counters.inc("rx_handler_errors")
            if self._loop is not None and self._err_log.ready(self._loop.time()):
                log.exception("error handling received frame %r", frame)

    @property
    def rx_overflow(self) -> int:
        """Frames dropped because the receive buffer was full."""
        return self._rx_overflow

    # -- send --------------------------------------------------------------------------------

    def send_many(self, frames: list[CanFrame]) -> None:
        """Send a tick's frames in order, as :meth:`send` each; one fast pass while all is well
        (bus attached, no backlog or fault knobs), the careful path from the first error on."""
        bus = self.bus
        if bus is None or self._backlog or self._down_logged or self.faults.active:
            for frame in frames:
                self.send(frame)
            return
        sent = 0
        try:
            if self._virtual is not None:
                sent = self._virtual.send(frames)
            else:
                for frame in frames:
                    bus.send(to_message(frame), timeout=0.0)
                    sent += 1
        except Exception as exc:
            if isinstance(exc, VirtualQueueFull):
                sent = exc.sent
            if sent:
                self.counters.inc("tx_frames", sent)
            if not self._send_failed(bus, frames[sent], exc):
                self._backlog.append(frames[sent])
                self._schedule_retry()
            for frame in frames[sent + 1 :]:
                self.send(frame)
            return
        if sent:
            self.counters.inc("tx_frames", sent)

    def send(self, frame: CanFrame) -> None:
        """Send without blocking: now, or after the backlog, or dropped and counted."""
        self._via_faults(frame, "tx_fault_dropped", self._send)

    def _send(self, frame: CanFrame) -> None:
        if self.bus is None:
            self.counters.inc("tx_dropped_detached")
            return
        if self._backlog:
            if len(self._backlog) >= self.params.tx_queue_frames:
                self.counters.inc("tx_dropped_backlog_full")
            else:
                self._backlog.append(frame)
            return
        if not self._try(frame):
            self._backlog.append(frame)
            self._schedule_retry()

    def _try(self, frame: CanFrame) -> bool:
        """Send one frame; False on a transient error (caller keeps it); bus errors detach."""
        bus = self.bus
        if bus is None:
            self.counters.inc("tx_dropped_detached")
            return True
        try:
            if self._virtual is not None:
                self._virtual.send((frame,))
            else:
                bus.send(to_message(frame), timeout=0.0)
        except Exception as exc:
            return self._send_failed(bus, frame, exc)
        self.counters.inc("tx_frames")
        if self._down_logged:
            self._down_logged = False
            log.warning("CAN bus %s is back; sending again", self.spec.describe())
            self._on_state("bus_up", "sending again")
        return True

    def _send_failed(self, bus: can.BusABC, frame: CanFrame, exc: Exception) -> bool:
        """Sort out a failed send: False keeps the frame for a retry (transient error); a bus
        error detaches; an unsendable frame is counted. Anything else is raised."""
        if isinstance(exc, (can.CanError, OSError)):
            if is_transient(exc):
                self.counters.inc("tx_busy")
                return False
            self._failed(bus, exc)
            return True
        if isinstance(exc, (ValueError, TypeError)):
            self.counters.inc("tx_invalid")
            log.error("frame %r could not be sent: %s", frame, exc)
            return True
        raise exc

    def _schedule_retry(self) -> None:
        if self._loop is None or self._retry_handle is not None:
            return
        p = self.params
        delay = min(p.tx_backoff_initial_s * (2**self._retries), p.tx_backoff_max_s)
        self._retry_handle = self._loop.call_later(delay, self._flush)

    def _flush(self) -> None:
        self._retry_handle = None
        while self._backlog and self.bus is not None:
            if self._try(self._backlog[0]):
                if self._backlog:
                    self._backlog.popleft()
                self._retries = 0
                continue
            self._retries += 1
            self.counters.inc("tx_retries")
            if self._retries > self.params.tx_retries:
                self._backlog.popleft()
                self._retries = 0
                self.counters.inc("tx_dropped_retries")
            self._schedule_retry()
            return

    # -- failure and re-attach ---------------------------------------------------------------

    def _failed(self, bus: can.BusABC, exc: BaseException) -> None:
        """The bus errored on send or receive: detach, log once, re-attach in the background."""
        if bus is not self.bus or self._closed:
            return
        self.counters.inc("bus_down")
        if not self._down_logged:
            self._down_logged = True
            log.warning(
                "CAN bus %s went away (%s); running on, re-attaching in the background",
                self.spec.describe(),
                exc,
            )
            self._on_state("bus_down", str(exc))
        else:
            log.debug("CAN bus %s failed again: %s", self.spec.describe(), exc)
        self._detach()
        if self._loop is not None:
            self._reattach_task = self._loop.create_task(self._reattach())

    def _detach(self) -> None:
        bus, self.bus = self.bus, None
        dropped = len(self._backlog)
        if dropped:
            self.counters.inc("tx_dropped_detached", dropped)
        self._backlog.clear()
        self._retries = 0
        if self._retry_handle is not None:
            self._retry_handle.cancel()
            self._retry_handle = None
        if self._fd is not None and self._loop is not None:
            self._loop.remove_reader(self._fd)
            self._fd = None
        self._thread_stop.set()
        self._thread = None
        self._polled = None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as exc:  # shutting down a broken bus may fail; nothing to do
                log.debug("bus shutdown failed: %s", exc)

    async def _reattach(self) -> None:
        delay = self.params.reattach_initial_s
        while not self._closed:
            await asyncio.sleep(delay)
            try:
                bus = self._factory()
            except Exception as exc:  # any failure: try again later
                self.counters.inc("reattach_failures")
                log.debug("re-attach to %s failed: %s", self.spec.describe(), exc)
                delay = min(delay * 2.0, self.params.reattach_max_s)
                continue
            if self._closed:
                bus.shutdown()
                return
            self.counters.inc("reattached")
            log.info("re-attached to CAN bus %s", self.spec.describe())
            self._start(bus)
            return

    async def aclose(self) -> None:
        """Stop receiving, cancel retries and re-attach, close the bus; bounded (< 0.1 s)."""
        self._closed = True
        if self._reattach_task is not None:
            self._reattach_task.cancel()
        thread = self._thread
        self._detach()
        if thread is not None:
            await asyncio.to_thread(thread.join, 2 * _READER_POLL_S)
