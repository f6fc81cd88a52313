"""The realtime clock: one ``call_at`` wake-up per controller tick at absolute deadlines.

Per tick: send the frames computed for this instant at the previous tick, take the frames a
polled bus received, ``robots.tick()``, then keep the frames due at the new simulation time for
the next wake-up (a frame leaves when the wall clock reaches its simulation time). After an
overrun the clock catches up at most ``daemon.max_catchup_ticks`` ticks and skips to the next
deadline (it never drifts); late wake-ups are summed into one warning line per interval.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

from omnid.daemon.events import DaemonEvent
from omnid.daemon.report import late_line
from omnid.daemon.stats import LateTicks

if TYPE_CHECKING:
    from omnid.daemon.channels import ChannelRouter
    from omnid.daemon.composition import Notifier
    from omnid.daemon.events import EventSink
    from omnid.daemon.outbox import Outbox
    from omnid.daemon.params import DaemonParams
    from omnid.daemon.stats import Counters
    from omnid.physics import Robots

log = logging.getLogger("omnid.daemon")


class RealtimeClock:
    """Ticks ``robots`` against the wall clock until stopped; a failing tick ends the run."""

    def __init__(
        self,
        robots: Robots,
        outbox: Outbox,
        router: ChannelRouter,
        params: DaemonParams,
        rate_hz: float,
        counters: Counters,
        events: EventSink,
        notifier: Notifier,
        ready: Callable[[], bool],
    ) -> None:
        self._robots, self._outbox, self._router = robots, outbox, router
        self._params, self._counters, self._events = params, counters, events
        self._notifier = notifier
        self._ready = ready
        self._watchdog = notifier.watchdog_interval_s is not None
        self.rate_hz = rate_hz
        self.wall_tick_s = 1.0 / (rate_hz * params.time_scale)
        self.late = LateTicks(params.overrun_log_interval_s, rate_hz * params.time_scale)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._deadline_s = 0.0
        self._handle: asyncio.TimerHandle | None = None
        self._failed: asyncio.Future[None] | None = None
        self._waiter: asyncio.Future[None] | None = None

    async def run(self, stop: asyncio.Event) -> None:
        """Tick until ``stop``; raises what a tick raised."""
        loop = self._loop = asyncio.get_running_loop()
        failed: asyncio.Future[None] = loop.create_future()
        self._failed = failed
        self._deadline_s = loop.time() + self.wall_tick_s
        self._handle = loop.call_at(self._deadline_s, self._tick)
        stopped = loop.create_task(stop.wait())
        try:
            await asyncio.wait((stopped, failed), return_when=asyncio.FIRST_COMPLETED)
        finally:
            if self._handle is not None:
                self._handle.cancel()
            self._handle = None
            stopped.cancel()
            waiter, self._waiter = self._waiter, None
            if waiter is not None and not waiter.done():
                waiter.set_result(None)  # no more ticks: release a waiting status line
        if failed.done():
            raise failed.exception() or RuntimeError("control tick failed")

    def _tick(self) -> None:
        """One realtime tick; after an overrun skip to the next deadline (never drift)."""
        assert self._loop is not None
        loop, outbox = self._loop, self._outbox
        try:
            now = loop.time()
            period = self.wall_tick_s
            deadline = self._deadline_s
            behind = int((now - deadline) / period)
            outbox.send_due()  # right at the wake-up: the tick's work adds no send jitter
            self._router.poll()  # frames received since the last tick, before it uses them
            if behind > 0:
                catchup = self._params.max_catchup_ticks
                self._overrun(behind, now, now - deadline, catchup)
                deadline += behind * period
                self._robots.tick(1 + min(behind, catchup))
            else:
                self._robots.tick()
            # frames for simulation time t_s go out when the wall clock reaches it: next tick
            outbox.due[:] = outbox.collect(self._robots.t_s)
            outbox.after_tick()
            self._counters.inc("ticks")
            if self._watchdog and self._ready():
                self._notifier.watchdog_if_due(now)
        except Exception as exc:
            failed = self._failed
            if failed is not None and not failed.done():
                failed.set_exception(exc)
            return
        self._deadline_s = deadline = deadline + period
        self._handle = loop.call_at(deadline, self._tick)
        waiter = self._waiter
        if waiter is not None:
            self._waiter = None
            if not waiter.done():
                waiter.set_result(None)

    def _overrun(self, behind: int, now: float, late_s: float, catchup: int) -> None:
        c = self._counters
        c.inc("overruns")
        c.inc("missed_ticks", behind)
        if behind > catchup:
            c.inc("slipped_ticks", behind - catchup)
        if self.late.add(now, late_s, behind):
            self._warn_late(now)

    def _warn_late(self, now: float) -> None:
        """The summary of the late wake-ups since the last one: a warning the first time and
        when the missed fraction got worse, else a debug line (``LateTicks.take``)."""
        late = self.late.take(now)
        text = late_line(
            late, self._counters.get("overruns"), self.late.ticks_per_s, self.late.worse_factor
        )
        log.log(logging.WARNING if late.warn else logging.DEBUG, "%s", text)
        self._events.emit(DaemonEvent(self._robots.t_s, "overrun", late.detail()))

    async def tick_done(self) -> None:
        """Return right after the next tick (at once when not ticking)."""
        if self._handle is None or self._loop is None:
            return
        if self._waiter is None:
            self._waiter = self._loop.create_future()
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(asyncio.shield(self._waiter), 0.1)
