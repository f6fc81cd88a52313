"""Run the real daemon in a thread on its own (precise) event loop, with a host bus in the test."""

from __future__ import annotations

import asyncio
import struct
import threading
import time
from collections.abc import Iterable
from typing import Any

import can

from omnid.config import load_config
from omnid.daemon.clock import new_event_loop
from omnid.daemon.core import Daemon
from omnid.daemon.runner import setup_from_config

FEEDBACK_IDS = (0x181, 0x182, 0x183)
STATUS_IDS = (0x281, 0x282, 0x283)


def make_setup(channel: str, sets: Iterable[str] = (), **extra: Any) -> Any:
    """A DaemonSetup on virtual ``channel``: defaults (the paper robot) plus ``sets``."""
    base = ['bus.interface="virtual"', f'bus.channel="{channel}"']
    cfg = load_config(preset=None, files=[], env={}, sets=[*base, *sets])
    return setup_from_config(cfg, **extra)


class RunningDaemon:
    """Context manager: the daemon runs until exit; ``counters`` then holds its final counters."""

    def __init__(self, setup: Any) -> None:
        self.setup = setup
        self.daemon: Daemon | None = None
        self.counters: dict[str, float] = {}
        self.error: BaseException | None = None
        self.stopped_in_s = float("nan")
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._main, name="test-daemon")

    def _main(self) -> None:
        loop = self._loop = new_event_loop(self.setup.daemon.precise_timer)
        try:
            self._stop = asyncio.Event()
            self.daemon = Daemon(self.setup)
            self._started.set()
            self.counters = loop.run_until_complete(self.daemon.run(self._stop))
        except BaseException as exc:  # surfaced by stop()
            self.error = exc
        finally:
            self._started.set()
            loop.run_until_complete(loop.shutdown_default_executor())
            loop.close()

    def __enter__(self) -> RunningDaemon:
        self._thread.start()
        self._started.wait(60)
        deadline = time.monotonic() + 60
        while self.error is None and not (self.daemon and self.daemon.transports[0].attached):
            if time.monotonic() > deadline:
                raise TimeoutError("daemon did not attach")
            time.sleep(0.005)
        if self.error is not None:
            raise self.error
        return self

    def stop(self) -> dict[str, float]:
        """Set the stop event; wait for the daemon to finish; returns its counters."""
        if self._thread.is_alive():
            assert self._loop is not None and self._stop is not None
            t0 = time.monotonic()
            self._loop.call_soon_threadsafe(self._stop.set)
            self._thread.join(10)
            self.stopped_in_s = time.monotonic() - t0
        if self.error is not None:
            raise self.error
        return self.counters

    def __exit__(self, *exc: object) -> None:
        self.stop()


def command(node: int, rpm: float, mode: int = 1, counter: int = 0) -> can.Message:
    """MCn_Command: TargetSpeed int32 0.1 rpm, Mode, Counter, 2 reserved bytes."""
    data = struct.pack("<iBBxx", round(rpm * 10), mode, counter & 0xFF)
    return can.Message(arbitration_id=0x200 + node, data=data, is_extended_id=False)


def request(node: int, op: int, index: int, value: float = 0.0) -> can.Message:
    """MCn_Request: Op, Index, 2 reserved, Value float32."""
    data = struct.pack("<BBxxf", op, index, value)
    return can.Message(arbitration_id=0x600 + node, data=data, is_extended_id=False)


def sync(counter: int | None = None) -> can.Message:
    """Sync 0x080, DLC 0 or 1."""
    data = b"" if counter is None else bytes([counter & 0xFF])
    return can.Message(arbitration_id=0x080, data=data, is_extended_id=False)


def collect(host: can.BusABC, duration_s: float) -> list[can.Message]:
    """Everything the host receives during ``duration_s``."""
    out = []
    end = time.monotonic() + duration_s
    while (left := end - time.monotonic()) > 0:
        msg = host.recv(left)
        if msg is not None:
            out.append(msg)
    return out


def collect_until_quiet(
    host: can.BusABC, quiet_s: float = 0.3, limit_s: float = 30.0
) -> list[can.Message]:
    """Everything the host receives until nothing came for ``quiet_s``."""
    out = []
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        msg = host.recv(quiet_s)
        if msg is None:
            break
        out.append(msg)
    return out


def feedback(msg: can.Message) -> tuple[int, int, int]:
    """(EncoderCount, ActualSpeed rpm, Current mA) of an MCn_Feedback frame."""
    return struct.unpack("<ihh", bytes(msg.data))
