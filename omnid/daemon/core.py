"""The daemon: composes physics, nodes and the bus; runs the clock; supervises; tears down.

Per controller tick (realtime, one ``call_at`` wake-up at each absolute ``loop.time()``
deadline): first send the frames computed for this instant at the previous tick, then take the
frames a polled ``virtual`` bus received, then ``robots.tick()``, then keep ``bank.on_tick(t)``'s
frames for the next wake-up (a frame leaves when the wall clock reaches its simulation time).
Other buses hand received frames to ``bank.handle`` as they arrive. In lockstep mode nothing
advances on its own: each received Sync advances time by one feedback period and sends at once,
inline, so the same input frames give the same output frames.

A team (``[team]``, ``omnid run --robot``) is the same loop over several robots: one physics
batch and one clock, a bank per robot on ``DriveView(robots, i)``, one transport per distinct
channel whose received frames go to the banks on it (by frame ID when robots share a channel).
A single robot is the team of one. Lockstep: a Sync of any robot advances the whole batch.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import time
from collections.abc import Callable, Coroutine, Iterator
from functools import partial
from typing import Any

import numba

from omnid.daemon.clock import set_realtime_priority
from omnid.daemon.events import DaemonEvent, EventSink
from omnid.daemon.faults import FaultKnobs
from omnid.daemon.profile import DriveSlot, own_ids
from omnid.daemon.report import late_line, start_line, status_line
from omnid.daemon.service import CountingService, RobotHandle, ServiceContext
from omnid.daemon.setup import DaemonSetup, Notifier
from omnid.daemon.stats import Counters, JitterStats, LateTicks
from omnid.daemon.transport import BusTransport
from omnid.nodes.seam import DriveBank
from omnid.physics import Robots
from omnid.protocol import CanFrame
from omnid.schema import ParameterError
from omnid.sdnotify import SdNotifier

log = logging.getLogger("omnid.daemon")

_SERVICE_START_TIMEOUT_S = 10.0


@contextlib.contextmanager
def serial_kernel() -> Iterator[None]:
    """This thread ticks the physics serially (numba's thread count 1 here, restored after).

    A team is a few robots: microseconds of serial work per tick, where waking numba's
    threads costs milliseconds on a busy machine (measured: 7 ms per catch-up tick of five
    robots, which then overran the next tick, and so on).
    """
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


class _Channel:
    """The robots on one channel, its transport, and where a received frame ID goes."""

    def __init__(self, slots: list[DriveSlot]) -> None:
        self.slots = tuple(slots)
        self.transport: BusTransport | None = None
        #: frame ID -> the one robot that owns it; other IDs (broadcasts) go to every robot
        self.route: dict[int, tuple[DriveSlot, ...]] = {}
        if len(slots) > 1:
            self.route = {i: (s,) for s in slots for i in own_ids(s.setup)}


class Daemon:
    """The robots' controllers on their buses. ``await run(stop)`` until ``stop`` is set."""

    def __init__(self, setup: DaemonSetup) -> None:
        self.setup = setup
        p = self.params = setup.daemon
        self.counters = Counters()
        self.faults = FaultKnobs(p.fault_seed)
        self.events = EventSink(self.counters)
        members = setup.members()
        self.named = bool(setup.team)
        self.robots = Robots([m.robot for m in members])
        self.rate_hz = float(members[0].robot.controller.rate_hz)
        self.wall_tick_s = 1.0 / (self.rate_hz * p.time_scale)
        self.slots = [DriveSlot(m, self.robots, i, self.counters) for i, m in enumerate(members)]
        self._jitters = [
            JitterStats(s.jitter_period_s / p.time_scale, p.jitter_window) for s in self.slots
        ]
        self._due: list[list[CanFrame]] = [[] for _ in self.slots]
        first = self.slots[0]
        self.bank: DriveBank = first.bank
        self.feedback_keys = first.feedback_keys
        self.sync_key = first.sync_key
        self.jitter = self._jitters[0]
        if p.lockstep and any(s.sync_key is None for s in self.slots):
            raise ParameterError("daemon.lockstep", True, "false: the protocol maps no Sync frame")
        self.channels = self._group_channels()
        self.transports = [self._open_channel(c) for c in self.channels]
        self._slot_transport = [self._transport_of(s) for s in self.slots]
        #: CiA 402 robots report their channel's receive-queue drops as EMCY 0x8110 (CAN overrun)
        self._overrun_watch = [
            (s.canopen, self._slot_transport[i])
            for i, s in enumerate(self.slots)
            if s.canopen is not None
        ]
        self.transport = self.transports[0]
        self.notifier: Notifier = setup.notifier or SdNotifier(None)
        self._watchdog = self.notifier.watchdog_interval_s is not None
        self.services = list(setup.services)
        self._counting = [s for s in self.services if isinstance(s, CountingService)]
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = False
        self._late = LateTicks(p.overrun_log_interval_s, self.rate_hz * p.time_scale)
        self._wall_start_s = 0.0
        self._deadline_s = 0.0
        self._tick_handle: asyncio.TimerHandle | None = None
        self._tick_failed: asyncio.Future[None] | None = None
        self._after_tick_waiter: asyncio.Future[None] | None = None

    def _group_channels(self) -> list[_Channel]:
        by_name: dict[str, list[DriveSlot]] = {}
        for slot in self.slots:
            by_name.setdefault(slot.channel, []).append(slot)
        return [_Channel(group) for group in by_name.values()]

    def _open_channel(self, channel: _Channel) -> BusTransport:
        """The transport of ``channel``; its frames go to :meth:`_on_frame` for its robots."""
        setup, p = self.setup, self.params
        if setup.bus_factory is not None and len(self.channels) > 1:
            raise ValueError("DaemonSetup.bus_factory serves one channel; the team has several")
        # realtime: a virtual bus is read once per tick (BusTransport.poll), not by a thread;
        # but CANopen answers a SYNC with its TPDOs at once, so a channel with CiA 402 drives
        # is read by the transport's thread (SYNC to TPDO p99 0.66 ms instead of 1.35 ms, for
        # about 11 % of a core more: docs/cia402.md)
        syncs_answered = any(slot.canopen is not None for slot in channel.slots)
        channel.transport = BusTransport(
            setup.spec_for(channel.slots[0].channel),
            p,
            self.counters,
            self.faults,
            partial(self._on_frame, channel),
            partial(self._on_bus_state, channel),
            setup.bus_factory,
            poll_rx=not p.lockstep and not syncs_answered,
        )
        return channel.transport

    def _transport_of(self, slot: DriveSlot) -> BusTransport:
        channel = next(c for c in self.channels if slot in c.slots)
        assert channel.transport is not None
        return channel.transport

    def handles(self) -> tuple[RobotHandle, ...]:
        """What services see of each robot (name, batch row, bank, its events, channel)."""
        return tuple(RobotHandle(s.name, s.index, s.bank, s.events, s.channel) for s in self.slots)

    # -- lifecycle ---------------------------------------------------------------------------

    async def run(self, stop: asyncio.Event | None = None) -> dict[str, float]:
        """Attach, boot, tick until ``stop`` is set, tear down; returns the final counters.

        Raises :class:`omnid.daemon.transport.BusAttachError` when the bus cannot be opened.
        """
        stop = stop if stop is not None else asyncio.Event()
        loop = self._loop = asyncio.get_running_loop()
        async with contextlib.AsyncExitStack() as stack:
            stack.enter_context(serial_kernel())
            self._warm_up()
            set_realtime_priority(self.params.rt_priority)
            self._wall_start_s = loop.time()
            self._late.restart(self._wall_start_s)
            for transport in self.transports:
                await transport.attach()
                stack.push_async_callback(self._bounded, "bus", transport.aclose)
            ctx = ServiceContext(
                loop,
                self.setup.config,
                self.robots,
                self.bank,
                self.events,
                self.faults,
                self.snapshot,
                self.params.lockstep,
                self.handles(),
            )
            for svc in self.services:
                await asyncio.wait_for(svc.start(ctx), _SERVICE_START_TIMEOUT_S)
                stack.push_async_callback(self._bounded, svc.name, svc.close)
            self._boot()
            try:
                async with asyncio.TaskGroup() as tg:
                    tg.create_task(self._control(stop), name="omnid-control")
                    tg.create_task(self._status_loop(stop), name="omnid-status")
            finally:
                self.notifier.stopping()
                self.events.emit(DaemonEvent(self.robots.t_s, "stopping"))
                log.info("stopping")
        counters = self.snapshot()
        log.info("counters: %s", " ".join(f"{k}={v:g}" for k, v in counters.items()))
        return counters

    def _warm_up(self) -> None:
        """Compile the physics kernel on a scratch robot so the first real tick is on time."""
        t0 = time.perf_counter()
        Robots([m.robot for m in self.setup.members()]).tick()
        # Everything loaded so far (numpy, numba, cantools) is long-lived: keep it out of the
        # cyclic GC, whose full collections would otherwise stall a tick for tens of ms.
        gc.collect()
        gc.freeze()
        log.debug("physics kernel ready in %.2f s", time.perf_counter() - t0)

    async def _bounded(self, what: str, close: Callable[[], Coroutine[Any, Any, None]]) -> None:
        try:
            await asyncio.wait_for(close(), self.params.shutdown_timeout_s)
        except TimeoutError:
            self.counters.inc("teardown_timeouts")
            log.warning(
                "closing %s took longer than %.1f s; abandoned",
                what,
                self.params.shutdown_timeout_s,
            )
        except Exception:
            self.counters.inc("teardown_errors")
            log.exception("closing %s failed", what)

    def _boot(self) -> None:
        t_s = self.robots.t_s
        for slot, transport in zip(self.slots, self._slot_transport, strict=True):
            for frame in slot.bank.boot(t_s):
                transport.send(frame)
        log.info("%s", self.start_line())
        detail: dict[str, object] = {"bus": self.transport.spec.describe()}
        if self.named:
            detail["robots"] = {
                s.name: t.spec.describe()
                for s, t in zip(self.slots, self._slot_transport, strict=True)
            }
        self.events.emit(DaemonEvent(t_s, "started", detail))
        if self.params.lockstep:
            self._mark_ready()

    def start_line(self) -> str:
        """The one start line: bus, nodes, protocol and rates."""
        mode = (
            f"lockstep ({self._ticks_per_sync()} tick(s) per Sync)"
            if self.params.lockstep
            else f"realtime x{self.params.time_scale:g}"
        )
        buses = [t.spec.describe() for t in self._slot_transport]
        return start_line(self.slots, buses, self.named, self.rate_hz, mode)

    def _mark_ready(self) -> None:
        if not self._ready:
            self._ready = True
            self.notifier.ready()
            log.debug("READY: bus attached, first frames out")

    # -- time --------------------------------------------------------------------------------

    async def _control(self, stop: asyncio.Event) -> None:
        if self.params.lockstep:
            await self._lockstep_idle(stop)
        else:
            await self._realtime(stop)

    async def _realtime(self, stop: asyncio.Event) -> None:
        """Tick against absolute deadlines until ``stop``; a failing tick ends the daemon.

        Each tick is a plain ``call_at`` callback (:meth:`_tick`): one loop iteration and one
        wake-up per tick, no task switch or future in between.
        """
        loop = asyncio.get_running_loop()
        failed: asyncio.Future[None] = loop.create_future()
        self._tick_failed = failed
        self._deadline_s = loop.time() + self.wall_tick_s
        self._tick_handle = loop.call_at(self._deadline_s, self._tick)
        stopped = loop.create_task(stop.wait())
        try:
            await asyncio.wait((stopped, failed), return_when=asyncio.FIRST_COMPLETED)
        finally:
            if self._tick_handle is not None:
                self._tick_handle.cancel()
            self._tick_handle = None
            stopped.cancel()
            waiter, self._after_tick_waiter = self._after_tick_waiter, None
            if waiter is not None and not waiter.done():
                waiter.set_result(None)  # no more ticks: release a waiting status line
        if failed.done():
            raise failed.exception() or RuntimeError("control tick failed")

    def _tick(self) -> None:
        """One realtime tick; after an overrun skip to the next deadline (never drift)."""
        assert self._loop is not None
        loop = self._loop
        try:
            now = loop.time()
            period = self.wall_tick_s
            deadline = self._deadline_s
            behind = int((now - deadline) / period)
            due = self._due
            self._send_due()  # right at the wake-up: the tick's work adds no send jitter
            for transport in self.transports:
                transport.poll()  # frames received since the last tick, before it uses them
            if behind > 0:
                catchup = self.params.max_catchup_ticks
                self._overrun(behind, now, now - deadline, catchup)
                deadline += behind * period
                self.robots.tick(1 + min(behind, catchup))
            else:
                self.robots.tick()
            # frames for simulation time t_s go out when the wall clock reaches it: next tick
            due[:] = self._bank_frames(self.robots.t_s)
            self._after_tick()
            self.counters.inc("ticks")
            if self._watchdog and self._ready:
                self.notifier.watchdog_if_due(now)
        except Exception as exc:
            failed = self._tick_failed
            if failed is not None and not failed.done():
                failed.set_exception(exc)
            return
        self._deadline_s = deadline = deadline + period
        self._tick_handle = loop.call_at(deadline, self._tick)
        waiter = self._after_tick_waiter
        if waiter is not None:
            self._after_tick_waiter = None
            if not waiter.done():
                waiter.set_result(None)

    def _send_due(self) -> None:
        """Send the frames due now. A team sends every robot's leading feedback frames first,
        then the rest: each robot's feedback leaves at the same offset from the wake-up every
        tick, whatever status or heartbeat frames the robots before it have due."""
        due = self._due
        if len(due) == 1:
            if due[0]:
                frames, due[0] = due[0], []
                self._send(0, frames)
            return
        rest: list[tuple[int, list[CanFrame]]] = []
        for i, frames in enumerate(due):
            if frames:
                due[i] = []
                keys, n = self.slots[i].feedback_keys, 0
                while n < len(frames) and (frames[n].can_id, frames[n].is_extended) in keys:
                    n += 1
                self._send(i, frames[:n])
                rest.append((i, frames[n:]))
        for i, frames in rest:
            self._send(i, frames)

    def _overrun(self, behind: int, now: float, late_s: float, catchup: int) -> None:
        c = self.counters
        c.inc("overruns")
        c.inc("missed_ticks", behind)
        if behind > catchup:
            c.inc("slipped_ticks", behind - catchup)
        if self._late.add(now, late_s, behind):
            self._warn_late(now)

    def _warn_late(self, now: float) -> None:
        """The summary of the late wake-ups since the last one: a warning the first time and
        when the missed fraction got worse, else a debug line (``LateTicks.take``)."""
        late = self._late.take(now)
        text = late_line(
            late, self.counters.get("overruns"), self._late.ticks_per_s, self._late.worse_factor
        )
        log.log(logging.WARNING if late.warn else logging.DEBUG, "%s", text)
        self.events.emit(DaemonEvent(self.robots.t_s, "overrun", late.detail()))

    async def _lockstep_idle(self, stop: asyncio.Event) -> None:
        """Lockstep: time moves in :meth:`_on_frame`; this task only feeds the watchdog."""
        loop = asyncio.get_running_loop()
        interval = self.notifier.watchdog_interval_s or 0.5
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), interval / 2.0)
            self.notifier.watchdog_if_due(loop.time())

    def _ticks_per_sync(self) -> int:
        """Lockstep ticks per Sync of the first robot (see :meth:`DriveSlot.ticks_per_sync`)."""
        return self.slots[0].ticks_per_sync()

    def _advance_lockstep(self, ticks: int) -> None:
        for _ in range(ticks):
            self.robots.tick()
            for i, frames in enumerate(self._bank_frames(self.robots.t_s)):
                self._send(i, frames)
            self._after_tick()
            self.counters.inc("ticks")

    def _bank_frames(self, t_s: float) -> list[list[CanFrame]]:
        """Every robot's frames due at ``t_s``; CiA 402 banks first report their channel's
        receive-queue drops (EMCY 0x8110)."""
        for bank, transport in self._overrun_watch:
            bank.report_rx_overrun(t_s, transport.rx_overflow)
        return [slot.bank.on_tick(t_s) for slot in self.slots]

    def _send(self, index: int, frames: list[CanFrame]) -> None:
        """Send robot ``index``'s frames; realtime: its feedback marks jitter (and READY)."""
        if not frames:
            return
        first = frames[0]
        if (
            not self.params.lockstep
            and (first.can_id, first.is_extended) in self.slots[index].feedback_keys
        ):
            assert self._loop is not None
            self._jitters[index].mark(self._loop.time())
            if not self._ready:
                self._mark_ready()
        self._slot_transport[index].send_many(frames)

    def _after_tick(self) -> None:
        """Hand out the firmware's events, run the services' after_tick."""
        for slot in self.slots:
            if slot.bank.has_events():
                for event in slot.bank.drain_events():
                    log.debug("node event %s%s", f"{slot.name}: " if slot.name else "", event)
                    slot.events.emit(event)
                    self.events.emit(event)
        if not self.services:
            return
        t_s = self.robots.t_s
        for svc in self.services:
            try:
                svc.after_tick(t_s)
            except Exception:
                self.counters.inc("service_errors")
                log.exception("service %s failed in after_tick", svc.name)

    # -- bus ---------------------------------------------------------------------------------

    def _on_frame(self, channel: _Channel, frame: CanFrame) -> None:
        t_s = self.robots.t_s
        transport = channel.transport
        assert transport is not None
        for slot in channel.route.get(frame.can_id, channel.slots):
            for out in slot.bank.handle(frame, t_s):
                transport.send(out)
        if self.params.lockstep:
            for slot in channel.slots:
                if slot.is_sync(frame):
                    self.counters.inc("syncs")
                    self._advance_lockstep(slot.ticks_per_sync())
                    break

    def _on_bus_state(self, channel: _Channel, kind: str, reason: str) -> None:
        for slot in channel.slots:
            self._jitters[slot.index].restart()
        detail: dict[str, object] = {"reason": reason}
        if self.named:
            assert channel.transport is not None
            detail["channel"] = channel.transport.spec.channel
            detail["robots"] = [s.name for s in channel.slots]
        self.events.emit(DaemonEvent(self.robots.t_s, kind, detail))

    # -- reporting ---------------------------------------------------------------------------

    def snapshot(self) -> dict[str, float]:
        """Daemon, transport and node counters plus time and jitter figures."""
        out: dict[str, float] = dict(self.counters.snapshot())
        out["rx_overflow"] = sum(t.rx_overflow for t in self.transports)
        nodes: dict[str, float] = {}
        for slot in self.slots:
            for k, v in slot.bank.counters.items():
                nodes[k] = nodes.get(k, 0) + v
                if self.named:
                    out[f"{slot.name}.node.{k}"] = v
        out.update({f"node.{k}": v for k, v in sorted(nodes.items())})
        for svc in self._counting:
            out.update({f"{svc.name}.{k}": v for k, v in svc.service_counters().items()})
        out["sim_time_s"] = round(float(self.robots.t_s), 6)
        if self._loop is not None:
            out["wall_time_s"] = round(self._loop.time() - self._wall_start_s, 3)
        if not self.params.lockstep:
            summaries = [j.summary_us() for j in self._jitters]
            # a team: each figure is the worst robot's (each robot's own under its name)
            for k in summaries[0]:
                out[f"jitter_{k}"] = max(s[k] for s in summaries)
            if self.named:
                for slot, summary in zip(self.slots, summaries, strict=True):
                    out.update({f"{slot.name}.jitter_{k}": v for k, v in summary.items()})
        return out

    async def _status_loop(self, stop: asyncio.Event) -> None:
        """About once per status interval: STATUS= line (sd_notify) and a debug line.

        Skipped while neither has a reader (no notify socket, no debug log); otherwise done
        right after a tick, in the slack before the next one (the percentiles take ~0.1 ms).
        """
        interval = self.params.status_interval_s
        last = self.snapshot()
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), interval)
            if not self.notifier.enabled and not log.isEnabledFor(logging.DEBUG):
                continue
            await self._tick_done()
            now = self.snapshot()
            text = status_line(last, now, interval, all(t.attached for t in self.transports))
            last = now
            self.notifier.status(text)
            log.debug("%s", text)

    async def _tick_done(self) -> None:
        """Return right after the next realtime tick (at once in lockstep or when stopped)."""
        if self.params.lockstep or self._tick_handle is None or self._loop is None:
            return
        if self._after_tick_waiter is None:
            self._after_tick_waiter = self._loop.create_future()
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(asyncio.shield(self._after_tick_waiter), 0.1)
