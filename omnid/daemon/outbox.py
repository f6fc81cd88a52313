"""The tick/send path: each robot's frames of a tick, sent in order, and what follows a tick.

:meth:`Outbox.collect` asks every robot's node groups for the frames due at a simulation time
(drives first report their channel's receive-queue drops); :meth:`Outbox.send_due` sends the
frames kept for this wake-up, every robot's leading feedback first; a robot's feedback marks its
jitter and, the first time, READY. :meth:`Outbox.after_tick` hands out node events and runs the
services' ``after_tick``.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from omnid.daemon.events import DaemonEvent
from omnid.daemon.stats import JitterStats

if TYPE_CHECKING:
    from omnid.daemon.events import EventSink
    from omnid.daemon.params import DaemonParams
    from omnid.daemon.robot_slot import RobotSlot
    from omnid.daemon.service import Service
    from omnid.daemon.stats import Counters
    from omnid.daemon.transport import BusTransport
    from omnid.physics import Robots
    from omnid.physics.sensors import Sensors
    from omnid.physics.world import World
    from omnid.protocol import CanFrame

log = logging.getLogger("omnid.daemon")


class Outbox:
    """Frames out of the robots' node groups, onto their transports."""

    def __init__(
        self,
        slots: Sequence[RobotSlot],
        transports: Sequence[BusTransport],
        robots: Robots,
        params: DaemonParams,
        counters: Counters,
        events: EventSink,
        services: Sequence[Service],
        on_first_feedback: Callable[[], None],
        world: World | None = None,
        sensors: Sequence[Sensors] = (),
    ) -> None:
        self.slots = tuple(slots)
        self._transports = tuple(transports)
        self._robots = robots
        self._lockstep = params.lockstep
        self._counters = counters
        self._events = events
        self._services = tuple(services)
        self._world = world
        self._sensors = tuple(sensors)
        self._on_first_feedback: Callable[[], None] | None = on_first_feedback
        self.loop: asyncio.AbstractEventLoop | None = None  #: set when the daemon runs
        self.jitters = [
            JitterStats(s.drive.jitter_period_s / params.time_scale, params.jitter_window)
            for s in slots
        ]
        #: frames computed at the last tick, to leave at this wake-up, per robot
        self.due: list[list[CanFrame]] = [[] for _ in slots]

    def boot(self, t_s: float) -> None:
        """Every robot's boot frames."""
        for slot, transport in zip(self.slots, self._transports, strict=True):
            for frame in slot.boot(t_s):
                transport.send(frame)

    def collect(self, t_s: float) -> list[list[CanFrame]]:
        """Every robot's frames due at ``t_s``; drives first report their channel's
        receive-queue drops (CiA 402: EMCY 0x8110)."""
        for slot, transport in zip(self.slots, self._transports, strict=True):
            slot.drive.report_rx_overrun(t_s, transport.rx_overflow)
        return [slot.on_tick(t_s) for slot in self.slots]

    def send_due(self) -> None:
        """Send the frames due now. A team sends every robot's leading feedback frames first,
        then the rest: each robot's feedback leaves at the same offset from the wake-up every
        tick, whatever status or heartbeat frames the robots before it have due."""
        due = self.due
        if len(due) == 1:
            if due[0]:
                frames, due[0] = due[0], []
                self.send(0, frames)
            return
        rest: list[tuple[int, list[CanFrame]]] = []
        for i, frames in enumerate(due):
            if frames:
                due[i] = []
                keys, n = self.slots[i].drive.feedback_keys, 0
                while n < len(frames) and (frames[n].can_id, frames[n].is_extended) in keys:
                    n += 1
                self.send(i, frames[:n])
                rest.append((i, frames[n:]))
        for i, frames in rest:
            self.send(i, frames)

    def send(self, index: int, frames: list[CanFrame]) -> None:
        """Send robot ``index``'s frames; realtime: its feedback marks jitter (and READY)."""
        if not frames:
            return
        first = frames[0]
        if (
            not self._lockstep
            and (first.can_id, first.is_extended) in self.slots[index].drive.feedback_keys
        ):
            assert self.loop is not None
            self.jitters[index].mark(self.loop.time())
            if self._on_first_feedback is not None:
                self._on_first_feedback()
                self._on_first_feedback = None
        self._transports[index].send_many(frames)

    def advance_lockstep(self, ticks: int) -> None:
        """Lockstep: tick ``ticks`` times, sending each tick's frames at once."""
        robots = self._robots
        for _ in range(ticks):
            robots.tick()
            for i, frames in enumerate(self.collect(robots.t_s)):
                self.send(i, frames)
            self.after_tick()
            self._counters.inc("ticks")

    def after_tick(self) -> None:
        """Hand out the node groups' events, run the services' after_tick."""
        for slot in self.slots:
            for group in slot.groups:
                if group.has_events():
                    for event in group.drain_events():
                        log.debug("node event %s%s", f"{slot.name}: " if slot.name else "", event)
                        slot.events.emit(event)
                        self._events.emit(event)
        if self._world is not None and self._world.has_events():
            for w in self._world.drain_events():
                if w.kind == "contact":
                    log.debug("world: contact %s - %s at %.2f m/s", w.a, w.b, w.value)
                else:
                    side = "+x" if w.value > 0 else "-x"
                    what = f"goal in the {side} goal" if w.kind == "goal" else f"{w.a} kicks"
                    speed = "" if w.kind == "goal" else f" the ball at {w.value:.2f} m/s"
                    log.info("world: %s%s at t = %.3f s", what, speed, w.t_s)
                self._events.emit(
                    DaemonEvent(
                        w.t_s, w.kind, {"source": "world", "a": w.a, "b": w.b, "value": w.value}
                    )
                )
        t_s = self._robots.t_s
        for sensor in self._sensors:
            sensor.advance(t_s)
        if not self._services:
            return
        for svc in self._services:
            try:
                svc.after_tick(t_s)
            except Exception:
                self._counters.inc("service_errors")
                log.exception("service %s failed in after_tick", svc.name)
