"""Event loop with microsecond timer resolution, and the tick arithmetic of the daemon's clock.

asyncio's default ``EpollSelector`` rounds every timeout up to a whole millisecond, which turns
a 1 ms tick into 1-2 ms. ``select()`` takes a microsecond timeout; with the thread's timer slack
lowered from the default 50 us to 1 us the wake-up lands within tens of microseconds.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import ctypes.util
import logging
import os
import selectors
import sys
from collections.abc import Iterator

log = logging.getLogger(__name__)

_PR_SET_TIMERSLACK = 29


def set_timer_slack_ns(slack_ns: int) -> bool:
    """Set this thread's timer slack (Linux ``prctl``); returns False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return int(libc.prctl(_PR_SET_TIMERSLACK, int(slack_ns), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def new_event_loop(precise: bool = True) -> asyncio.AbstractEventLoop:
    """A new event loop; ``precise`` selects ``select()`` (us timeouts) and 1 us timer slack.

    Call from the thread that will run the loop: the timer slack is per thread.
    """
    if not precise:
        return asyncio.new_event_loop()
    if not set_timer_slack_ns(1000):
        log.debug("could not lower the timer slack; wake-ups may be up to 50 us late")
    return asyncio.SelectorEventLoop(selectors.SelectSelector())


def set_realtime_priority(priority: int) -> bool:
    """SCHED_FIFO at ``priority`` for the calling thread (0: leave as is); False on refusal."""
    if priority <= 0:
        return True
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        log.warning(
            "cannot use SCHED_FIFO priority %d (%s); running with normal scheduling", priority, exc
        )
        return False
    log.info("control thread runs SCHED_FIFO priority %d", priority)
    return True


@contextlib.contextmanager
def serial_kernel() -> Iterator[None]:
    """This thread ticks the physics serially (numba's thread count 1 here, restored after).

    A team is a few robots: microseconds of serial work per tick, where waking numba's
    threads costs milliseconds on a busy machine (measured: 7 ms per catch-up tick of five
    robots, which then overran the next tick, and so on).
    """
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)
