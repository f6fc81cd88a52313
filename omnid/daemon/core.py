"""The daemon: composes physics, nodes and the bus; runs the clock; supervises; tears down.

Its jobs live in collaborators: :class:`~omnid.daemon.channels.ChannelRouter` (a transport per
channel; frames to the node group owning their ID), :class:`~omnid.daemon.outbox.Outbox` (each
tick's frames in order; events and services after a tick), :class:`~omnid.daemon.realtime
.RealtimeClock` (a wake-up per tick at absolute deadlines) and :class:`~omnid.daemon.reporting
.Reporter` (counters, status line). Lockstep: nothing advances on its own; each received Sync
advances the batch by its robot's Sync period and sends at once, inline. A team is one batch
and one clock, a slot per robot on ``DriveView(robots, i)``; a single robot is the team of one.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import time
from collections.abc import Callable, Coroutine
from typing import Any

from omnid.daemon.channels import Channel, ChannelRouter
from omnid.daemon.clock import serial_kernel, set_realtime_priority
from omnid.daemon.composition import DaemonSetup, Notifier
from omnid.daemon.events import DaemonEvent, EventSink
from omnid.daemon.faults import FaultKnobs
from omnid.daemon.outbox import Outbox
from omnid.daemon.realtime import RealtimeClock
from omnid.daemon.report import start_line
from omnid.daemon.reporting import Reporter
from omnid.daemon.robot_slot import RobotSlot
from omnid.daemon.service import CountingService, RobotHandle, ServiceContext
from omnid.daemon.stats import Counters
from omnid.physics import Robots
from omnid.physics.sensors import Sensors
from omnid.physics.world import World
from omnid.schema import ParameterError
from omnid.sdnotify import SdNotifier

log = logging.getLogger("omnid.daemon")

_SERVICE_START_TIMEOUT_S = 10.0


class Daemon:
    """The robots' controllers on their buses. ``await run(stop)`` until ``stop`` is set."""

    def __init__(self, setup: DaemonSetup) -> None:
        self.setup = setup
        p = self.params = setup.daemon
        self.counters = Counters()
        self.faults = FaultKnobs(p.fault_seed)
        self.events = EventSink(self.counters)
        self.named = setup.named
        self.robots = Robots([m.robot for m in setup.robots])
        self.world = build_world(setup, self.robots)
        self.sensors = build_sensors(setup, self.world)
        rate_hz = float(setup.robots[0].robot.controller.rate_hz)
        self.slots = [
            RobotSlot(m, self.robots, i, self.counters) for i, m in enumerate(setup.robots)
        ]
        if p.lockstep and not all(s.drive.has_sync for s in self.slots):
            raise ParameterError("daemon.lockstep", True, "false: the protocol maps no Sync frame")
        self.router = ChannelRouter(
            setup,
            self.slots,
            self.counters,
            self.faults,
            lambda: self.robots.t_s,
            self._on_sync,
            self._on_bus_state,
        )
        self.transports = self.router.transports
        self.notifier: Notifier = setup.notifier or SdNotifier(None)
        self.services = list(setup.services)
        self.outbox = Outbox(
            self.slots,
            self.router.of_slot,
            self.robots,
            p,
            self.counters,
            self.events,
            self.services,
            self._mark_ready,
            self.world,
            self.sensors,
        )
        self.clock = RealtimeClock(
            self.robots,
            self.outbox,
            self.router,
            p,
            rate_hz,
            self.counters,
            self.events,
            self.notifier,
            lambda: self._ready,
        )
        counting = [s for s in self.services if isinstance(s, CountingService)]
        self.reporter = Reporter(
            self.slots,
            self.router,
            self.robots,
            self.counters,
            self.outbox.jitters,
            counting,
            p.lockstep,
            self.named,
        )
        self._ready = False

    def handles(self) -> tuple[RobotHandle, ...]:
        """What services see of each robot (name, batch row, bank, its events, channel)."""
        return tuple(
            RobotHandle(s.name, s.index, s.bank, s.events, s.channel, s.auxiliary)
            for s in self.slots
        )

    def snapshot(self) -> dict[str, float]:
        """Daemon, transport and node counters plus time and jitter figures."""
        return self.reporter.snapshot()

    # -- lifecycle ---------------------------------------------------------------------------

    async def run(self, stop: asyncio.Event | None = None) -> dict[str, float]:
        """Attach, boot, tick until ``stop`` is set, tear down; returns the final counters.

        Raises :class:`omnid.daemon.transport.BusAttachError` when the bus cannot be opened.
        """
        stop = stop if stop is not None else asyncio.Event()
        loop = asyncio.get_running_loop()
        self.outbox.loop = self.reporter.loop = loop
        async with contextlib.AsyncExitStack() as stack:
            stack.enter_context(serial_kernel())
            self._warm_up()
            set_realtime_priority(self.params.rt_priority)
            self.reporter.wall_start_s = loop.time()
            self.clock.late.restart(self.reporter.wall_start_s)
            for transport in self.transports:
                await transport.attach()
                stack.push_async_callback(self._bounded, "bus", transport.aclose)
            ctx = ServiceContext(
                loop,
                self.setup.config,
                self.robots,
                self.events,
                self.faults,
                self.snapshot,
                self.params.lockstep,
                self.handles(),
                self.world,
                self.sensors,
            )
            for svc in self.services:
                await asyncio.wait_for(svc.start(ctx), _SERVICE_START_TIMEOUT_S)
                stack.push_async_callback(self._bounded, svc.name, svc.close)
            self._boot()
            try:
                async with asyncio.TaskGroup() as tg:
                    tg.create_task(self._control(stop), name="omnid-control")
                    tg.create_task(self._status(stop), name="omnid-status")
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
        scratch = Robots([m.robot for m in self.setup.robots])
        build_world(self.setup, scratch)
        scratch.tick()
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
        self.outbox.boot(t_s)
        log.info("%s", self.start_line())
        detail: dict[str, object] = {"bus": self.transports[0].spec.describe()}
        if self.named:
            detail["robots"] = {
                s.name: t.spec.describe()
                for s, t in zip(self.slots, self.router.of_slot, strict=True)
            }
        self.events.emit(DaemonEvent(t_s, "started", detail))
        if self.params.lockstep:
            self._mark_ready()

    def start_line(self) -> str:
        """The one start line: bus, nodes, protocol and rates."""
        rate_hz = self.clock.rate_hz
        mode = (
            f"lockstep ({self.slots[0].drive.ticks_per_sync(rate_hz)} tick(s) per Sync)"
            if self.params.lockstep
            else f"realtime x{self.params.time_scale:g}"
        )
        buses = [t.spec.describe() for t in self.router.of_slot]
        return start_line(self.slots, buses, self.named, rate_hz, mode)

    def _mark_ready(self) -> None:
        if not self._ready:
            self._ready = True
            self.notifier.ready()
            log.debug("READY: bus attached, first frames out")

    # -- time --------------------------------------------------------------------------------

    async def _control(self, stop: asyncio.Event) -> None:
        if not self.params.lockstep:
            await self.clock.run(stop)
            return
        # lockstep: time moves in _on_sync; this task only feeds the watchdog
        loop = asyncio.get_running_loop()
        interval = self.notifier.watchdog_interval_s or 0.5
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), interval / 2.0)
            self.notifier.watchdog_if_due(loop.time())

    def _on_sync(self, slot: RobotSlot) -> None:
        self.counters.inc("syncs")
        self.outbox.advance_lockstep(slot.drive.ticks_per_sync(self.clock.rate_hz))

    def _on_bus_state(self, channel: Channel, kind: str, reason: str) -> None:
        for slot in channel.slots:
            self.outbox.jitters[slot.index].restart()
        detail: dict[str, object] = {"reason": reason}
        if self.named:
            detail["channel"] = channel.name
            detail["robots"] = [s.name for s in channel.slots]
        self.events.emit(DaemonEvent(self.robots.t_s, kind, detail))

    async def _status(self, stop: asyncio.Event) -> None:
        interval = self.params.status_interval_s
        await self.reporter.status_loop(stop, interval, self.notifier, self.clock.tick_done)


__all__ = ["Daemon", "DaemonSetup"]  # DaemonSetup re-exported


def build_world(setup: DaemonSetup, robots: Robots) -> World | None:
    """The world of ``setup`` around ``robots`` (None without one); a
    :class:`~omnid.physics.world.WorldError` (exit 2) names bodies placed overlapping."""
    if setup.world is None:
        return None
    w = setup.world
    single = str(setup.config.value("telemetry.robot_name")) if setup.config else "robot1"
    names = [m.name or single for m in setup.robots]
    return World(robots, w.field, w.ball, w.kicker, names=names)


def build_sensors(setup: DaemonSetup, world: World | None) -> tuple[Sensors, ...]:
    """Each robot's vision and self-localisation on a field (its own ``sensors`` keys)."""
    if world is None:
        return ()
    from omnid.physics.sensors import SensorParams, Sensors

    out = []
    for i, member in enumerate(setup.robots):
        config = member.config or setup.config
        params = config.build(SensorParams) if config is not None else SensorParams()
        out.append(Sensors(world, i, params))
    return tuple(out)
