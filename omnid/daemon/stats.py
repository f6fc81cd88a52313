"""Counters and feedback-period jitter statistics of the daemon."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class Counters:
    """Named integer counters (frames, drops, retries, overruns); cheap to bump on the hot path."""

    def __init__(self) -> None:
        self.values: dict[str, int] = {}

    def inc(self, name: str, n: int = 1) -> None:
        """Add ``n`` to counter ``name`` (created at 0)."""
        self.values[name] = self.values.get(name, 0) + n

    def get(self, name: str) -> int:
        """The value of ``name``, 0 if never bumped."""
        return self.values.get(name, 0)

    def snapshot(self) -> dict[str, int]:
        """A copy of all counters, sorted by name."""
        return dict(sorted(self.values.items()))


class JitterStats:
    """Deviation of measured periods from the nominal one, in a bounded window plus all-time max.

    ``mark(t_s)`` is called with the (wall-clock) time of each periodic event; the deviation
    ``|interval - nominal_s|`` of consecutive marks is kept in a ring buffer of ``window`` samples.
    """

    def __init__(self, nominal_s: float, window: int) -> None:
        self.nominal_s = nominal_s
        self._ring = np.zeros(window, dtype=np.float64)
        self._n = 0
        self._last_s: float | None = None
        self.max_s = 0.0

    def mark(self, t_s: float) -> None:
        """Record an event at ``t_s``; the first mark after :meth:`restart` only sets the origin."""
        last = self._last_s
        self._last_s = t_s
        if last is None:
            return
        dev = abs(t_s - last - self.nominal_s)
        self._ring[self._n % self._ring.shape[0]] = dev
        self._n += 1
        if dev > self.max_s:
            self.max_s = dev

    def restart(self) -> None:
        """Forget the last mark (after a pause such as a bus re-attach), keep the samples."""
        self._last_s = None

    @property
    def samples(self) -> int:
        """Number of periods measured so far (all time)."""
        return self._n

    def summary_us(self) -> dict[str, float]:
        """``{"p50_us", "p99_us", "max_us"}`` over the window (max over all time); 0 if empty."""
        count = min(self._n, self._ring.shape[0])
        if count == 0:
            return {"p50_us": 0.0, "p99_us": 0.0, "max_us": 0.0}
        p50, p99 = np.percentile(self._ring[:count], [50.0, 99.0])
        return {
            "p50_us": round(float(p50) * 1e6, 1),
            "p99_us": round(float(p99) * 1e6, 1),
            "max_us": round(self.max_s * 1e6, 1),
        }


class RateLimiter:
    """True at most once per ``interval_s`` (for rate-limited log lines)."""

    def __init__(self, interval_s: float) -> None:
        self.interval_s = interval_s
        self._next_s = float("-inf")
        self.suppressed = 0

    def ready(self, now_s: float) -> bool:
        """Whether a log line may go out at ``now_s``; counts the suppressed ones."""
        if now_s >= self._next_s:
            self._next_s = now_s + self.interval_s
            return True
        self.suppressed += 1
        return False


#: a later overrun summary is a warning only when its missed fraction is this many times the
#: last warned one (else a debug line)
WORSE_FACTOR = 2.0


@dataclass(frozen=True)
class LateSummary:
    """One reporting window of late wake-ups, and whether it is worth a warning."""

    late_wakeups: int
    missed_ticks: int
    worst_late_s: float
    window_s: float
    #: missed ticks / ticks due in the window (wall time x ticks per wall second), at most 1; a
    #: first window shorter than the interval counts as a whole one (one late wake-up soon
    #: after the start is not 100 %)
    missed_fraction: float
    #: the missed fraction of the last warning, None: this is the first summary
    warned_fraction: float | None
    #: True: log a warning (the first summary, or a missed fraction WORSE_FACTOR x the last
    #: warned one); False: a debug line
    warn: bool

    def detail(self) -> dict[str, float]:
        """The figures of the daemon's ``overrun`` event."""
        return {
            "late_wakeups": self.late_wakeups,
            "missed_ticks": self.missed_ticks,
            "worst_late_ms": self.worst_late_s * 1e3,
            "missed_fraction": self.missed_fraction,
        }


class LateTicks:
    """Late control wake-ups summed over a reporting window: one summary per interval.

    :meth:`add` records one late wake-up and says whether a summary is due: at the first one,
    then at the first one ``interval_s`` or more after the last summary. :meth:`take` returns
    the window's figures and starts the next window; it marks as a warning the first summary
    and then only those whose missed fraction is ``worse_factor`` times the last warned one.
    """

    def __init__(
        self,
        interval_s: float,
        ticks_per_s: float,
        start_s: float = 0.0,
        worse_factor: float = WORSE_FACTOR,
    ) -> None:
        self.interval_s = interval_s
        self.ticks_per_s = ticks_per_s
        self.worse_factor = worse_factor
        self._limit = RateLimiter(interval_s)
        self._window_start_s = start_s
        self._overruns = 0
        self._missed = 0
        self._worst_s = 0.0
        self._warned: float | None = None

    def restart(self, start_s: float) -> None:
        """Begin the first window at ``start_s`` (the daemon's start)."""
        self._window_start_s = start_s

    def add(self, now_s: float, late_s: float, missed: int) -> bool:
        """Record a wake-up ``late_s`` late that missed ``missed`` ticks; True: summary due."""
        self._overruns += 1
        self._missed += missed
        self._worst_s = max(self._worst_s, late_s)
        return self._limit.ready(now_s)

    def take(self, now_s: float) -> LateSummary:
        """The window's figures up to ``now_s``; starts the next window.

        >>> late = LateTicks(10.0, ticks_per_s=1000.0)
        >>> late.add(2.0, 0.004, 4)
        True
        >>> late.take(2.0)
        LateSummary(late_wakeups=1, missed_ticks=4, worst_late_s=0.004, window_s=2.0, \
missed_fraction=0.0004, warned_fraction=None, warn=True)
        """
        window_s = now_s - self._window_start_s
        due = max(window_s, self.interval_s) * self.ticks_per_s
        fraction = min(self._missed / due, 1.0) if due > 0 else 1.0
        warned = self._warned
        warn = self._missed > 0 and (warned is None or fraction >= warned * self.worse_factor)
        out = LateSummary(
            self._overruns, self._missed, self._worst_s, window_s, fraction, warned, warn
        )
        if warn:
            self._warned = fraction
        self._window_start_s = now_s
        self._overruns = self._missed = 0
        self._worst_s = 0.0
        return out
