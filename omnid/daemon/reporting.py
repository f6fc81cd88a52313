"""What the daemon reports: its counters snapshot, and the status line about once per interval."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Awaitable, Callable, Sequence
from typing import TYPE_CHECKING

from omnid.daemon.report import status_line

if TYPE_CHECKING:
    from omnid.daemon.channels import ChannelRouter
    from omnid.daemon.composition import Notifier
    from omnid.daemon.robot_slot import RobotSlot
    from omnid.daemon.service import CountingService
    from omnid.daemon.stats import Counters, JitterStats
    from omnid.physics import Robots

log = logging.getLogger("omnid.daemon")


class Reporter:
    """Daemon, transport, node and service counters, with time and jitter figures."""

    def __init__(
        self,
        slots: Sequence[RobotSlot],
        router: ChannelRouter,
        robots: Robots,
        counters: Counters,
        jitters: Sequence[JitterStats],
        counting: Sequence[CountingService],
        lockstep: bool,
        named: bool,
    ) -> None:
        self._slots, self._router, self._robots = tuple(slots), router, robots
        self._counters, self._jitters, self._counting = counters, tuple(jitters), tuple(counting)
        self._lockstep, self._named = lockstep, named
        self.loop: asyncio.AbstractEventLoop | None = None
        self.wall_start_s = 0.0

    def snapshot(self) -> dict[str, float]:
        """``node.<k>`` sums every robot's drive counters (and ``<name>.node.<k>`` each named
        robot's); an auxiliary group's are ``<group>.<k>``; a team's jitter figures are the
        worst robot's (each robot's own under its name)."""
        out: dict[str, float] = dict(self._counters.snapshot())
        out["rx_overflow"] = self._router.rx_overflow
        sums: dict[str, dict[str, float]] = {}
        for slot in self._slots:
            for prefix, counters in slot.counters().items():
                total = sums.setdefault(prefix, {})
                for k, v in counters.items():
                    total[k] = total.get(k, 0) + v
                    if self._named:
                        out[f"{slot.name}.{prefix}.{k}"] = v
        for prefix, total in sums.items():
            out.update({f"{prefix}.{k}": v for k, v in sorted(total.items())})
        for svc in self._counting:
            out.update({f"{svc.name}.{k}": v for k, v in svc.service_counters().items()})
        out["sim_time_s"] = round(float(self._robots.t_s), 6)
        if self.loop is not None:
            out["wall_time_s"] = round(self.loop.time() - self.wall_start_s, 3)
        if not self._lockstep:
            summaries = [j.summary_us() for j in self._jitters]
            for k in summaries[0]:
                out[f"jitter_{k}"] = max(s[k] for s in summaries)
            if self._named:
                for slot, summary in zip(self._slots, summaries, strict=True):
                    out.update({f"{slot.name}.jitter_{k}": v for k, v in summary.items()})
        return out

    async def status_loop(
        self,
        stop: asyncio.Event,
        interval_s: float,
        notifier: Notifier,
        tick_done: Callable[[], Awaitable[None]],
    ) -> None:
        """About once per interval: STATUS= line (sd_notify) and a debug line.

        Skipped while neither has a reader (no notify socket, no debug log); otherwise done
        right after a tick, in the slack before the next one (the percentiles take ~0.1 ms).
        """
        last = self.snapshot()
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), interval_s)
            if not notifier.enabled and not log.isEnabledFor(logging.DEBUG):
                continue
            await tick_done()
            now = self.snapshot()
            text = status_line(last, now, interval_s, self._router.attached)
            last = now
            notifier.status(text)
            log.debug("%s", text)
