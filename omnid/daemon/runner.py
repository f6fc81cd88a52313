"""Running the daemon as a process: event loop, signals, exit codes.

SIGINT and SIGTERM only set the stop event; the daemon then winds down within its shutdown
timeout. A second SIGINT forces an immediate exit (code 130).
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import sys

from omnid.daemon.clock import new_event_loop
from omnid.daemon.composition import DaemonSetup
from omnid.daemon.core import Daemon
from omnid.daemon.from_config import setup_from_config

log = logging.getLogger("omnid.daemon")

EXIT_FORCED = 130


def _install_signals(loop: asyncio.AbstractEventLoop, stop: asyncio.Event) -> list[int]:
    def on_signal(signum: int) -> None:
        if stop.is_set() and signum == signal.SIGINT:
            print("omnid: second interrupt, forced exit", file=sys.stderr, flush=True)
            os._exit(EXIT_FORCED)
        log.info("%s received, shutting down", signal.Signals(signum).name)
        stop.set()

    installed: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, on_signal, sig)
            installed.append(sig)
        except (NotImplementedError, RuntimeError, ValueError):  # not the main thread
            log.debug("cannot install a handler for %s", sig)
    return installed


def run_daemon(
    setup: DaemonSetup, stop: asyncio.Event | None = None, install_signals: bool = True
) -> int:
    """Run the daemon on a new (precise) event loop until a signal or ``stop``; returns 0.

    Raises :class:`~omnid.daemon.busio.BusAttachError` or
    :class:`~omnid.daemon.service.ServiceStartError` (``OperationError``s: the CLI prints them as
    ``omnid run: error: ...`` and exits 1).
    """
    loop = new_event_loop(setup.daemon.precise_timer)
    installed: list[int] = []
    try:
        asyncio.set_event_loop(loop)
        stop = stop if stop is not None else asyncio.Event()
        if install_signals:
            installed = _install_signals(loop, stop)
        daemon = Daemon(setup)
        loop.run_until_complete(daemon.run(stop))
        return 0
    finally:
        for sig in installed:
            loop.remove_signal_handler(sig)
        loop.run_until_complete(loop.shutdown_asyncgens())
        loop.run_until_complete(loop.shutdown_default_executor())
        asyncio.set_event_loop(None)
        loop.close()


__all__ = ["EXIT_FORCED", "run_daemon", "setup_from_config"]
