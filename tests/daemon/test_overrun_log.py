"""The overrun warning: at most one summary line per ``daemon.overrun_log_interval_s``, a
warning the first time and when the missed fraction got worse (tests/daemon/test_late_ticks.py
has the policy on its own)."""

from __future__ import annotations

import logging
import re
import time
from typing import Any

import can
import pytest

from omnid.daemon.core import Daemon
from omnid.daemon.events import DaemonEvent
from omnid.daemon.stats import LateTicks
from tests.daemon.daemon_harness import RunningDaemon, collect, make_setup

LINE = re.compile(
    r"control loop (?:further )?behind real time: (\d+) late wake-up\(s\), (\d+) tick\(s\) "
    r"missed in the last ([\d.]+) s \(([\d.]+) % of ticks[^)]*\), worst ([\d.]+) ms late "
    r"\((\d+) overruns in all"
)


def warnings_of(caplog: pytest.LogCaptureFixture, level: int = logging.WARNING) -> list[str]:
    return [
        r.getMessage() for r in caplog.records if r.name == "omnid.daemon" and r.levelno == level
    ]


def test_late_ticks_sums_a_window_and_limits_the_summaries() -> None:
    late = LateTicks(10.0, ticks_per_s=1000.0, start_s=0.0)
    assert late.add(2.0, 0.004, 3)  # the first one is reported at once
    first = late.take(2.0)
    assert (first.late_wakeups, first.missed_ticks, first.worst_late_s, first.window_s) == (
        1,
        3,
        0.004,
        2.0,
    )
    assert not late.add(5.0, 0.002, 2)
    assert not late.add(9.0, 0.009, 9)
    assert late.add(12.5, 0.001, 1)
    second = late.take(12.5)
    assert (second.late_wakeups, second.missed_ticks, second.worst_late_s) == (3, 12, 0.009)
    assert second.window_s == pytest.approx(10.5)
    empty = late.take(13.0)
    assert (empty.late_wakeups, empty.missed_ticks, empty.worst_late_s) == (0, 0, 0.0)
    assert empty.window_s == pytest.approx(0.5) and not empty.warn


def test_64_overruns_in_11_s_give_two_summary_lines(
    channel: str, caplog: pytest.LogCaptureFixture
) -> None:
    """The reported case, on a controlled clock: 64 late wake-ups over 11 s, interval 10 s."""
    caplog.set_level(logging.DEBUG, logger="omnid.daemon")
    daemon = Daemon(make_setup(channel, ["daemon.overrun_log_interval_s=10"]))
    events: list[Any] = []
    daemon.events.subscribe(events.append)
    times = [i * 11.0 / 63 for i in range(64)]
    for i, now in enumerate(times):
        late_s = 0.0011 + (0.006 if i == 40 else 0.0)  # one bad stall of 7.1 ms
        daemon.clock._overrun(1 + (i == 40) * 6, now, late_s, catchup=5)
    lines = warnings_of(caplog)
    assert len(lines) == 2, lines  # the first, then 0.01 % -> 0.63 % of ticks missed: worse
    first, second = (LINE.match(line) for line in lines)
    assert first is not None and second is not None, lines
    assert first.group(1, 2, 4, 6) == ("1", "1", "0.01", "1")
    in_second = [t for t in times if 0.0 < t <= 10.0 + 11.0 / 63]
    assert int(second.group(1)) == len(in_second)  # every late wake-up after the first line
    assert int(second.group(2)) == len(in_second) + 6  # the bad one missed 7 ticks
    assert float(second.group(3)) == pytest.approx(in_second[-1], abs=0.05)
    fraction = (len(in_second) + 6) / (in_second[-1] * 1000) * 100
    assert float(second.group(4)) == pytest.approx(fraction, abs=0.006)
    assert float(second.group(5)) == pytest.approx(7.1, abs=0.01)  # worst lateness, ms
    assert int(second.group(6)) == len(in_second) + 1
    # the remedies in full once; the worse one names the first of them
    assert "--time-scale 0.5" in lines[0] and "quieter machine" in lines[0]
    assert "--lockstep" in lines[0] and "1000 times per wall second" in lines[0]
    assert lines[1].startswith("control loop further behind real time")
    assert lines[1].endswith(
        "0.01 % at the last warning), worst 7.10 ms late (59 overruns in all); try --time-scale 0.5"
    )
    assert warnings_of(caplog, logging.DEBUG) == []  # no window was a debug line
    overruns = [e for e in events if isinstance(e, DaemonEvent) and e.kind == "overrun"]
    assert [e.detail["late_wakeups"] for e in overruns] == [1, len(in_second)]
    assert overruns[1].detail["missed_fraction"] == pytest.approx(fraction / 100, abs=1e-4)
    assert daemon.counters.get("overruns") == 64


class Stalls:
    """A service that blocks the loop for ``stall_s`` every ``every_s`` (overruns on purpose)."""

    name = "stalls"

    def __init__(self, every_s: float, stall_s: float) -> None:
        self.every_s, self.stall_s, self.next_s, self.count = every_s, stall_s, 0.1, 0

    async def start(self, ctx: Any) -> None:
        self.ctx = ctx

    def after_tick(self, t_s: float) -> None:
        if t_s >= self.next_s:
            self.next_s += self.every_s
            self.count += 1
            time.sleep(self.stall_s)

    async def close(self) -> None:
        pass


def test_repeated_overruns_in_a_real_run_log_one_line(
    channel: str, host: can.BusABC, caplog: pytest.LogCaptureFixture
) -> None:
    stalls = Stalls(every_s=0.1, stall_s=0.004)
    setup = make_setup(channel, ["daemon.overrun_log_interval_s=30"], services=[stalls])
    with RunningDaemon(setup):
        collect(host, 1.2)
    counters = stalls.ctx.counters()
    assert stalls.count >= 8 and counters["overruns"] >= stalls.count
    lines = warnings_of(caplog)
    assert len(lines) == 1, lines  # the first overrun; the rest wait for the next interval
    match = LINE.match(lines[0])
    assert match is not None, lines[0]
    assert int(match.group(1)) == 1 and float(match.group(5)) >= 1.0  # >= one 1 ms period
