"""Helpers of the telemetry tests: a lockstep daemon on a virtual bus with the telemetry
service, the host side of the bus, and queries from a worker thread."""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import math
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, replace
from typing import Any

import can
import zenoh

from omnid.daemon.composition import RobotSetup
from omnid.daemon.core import Daemon, DaemonSetup
from omnid.daemon.params import BusParams, DaemonParams
from omnid.nodes import FirmwareParams
from omnid.physics import RobotParams
from omnid.profiles.dbc import DbcDrive
from omnid.protocol import CommandAll, Mode, Sync, load_default_protocol
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.scenario import Scenario
from omnid.telemetry.service import TelemetryService
from omnid.telemetry.session import SessionSpec

_ids = itertools.count()
#: feedback period of the test daemon: one Sync advances 10 controller ticks (10 ms)
SYNC_PERIOD_S = 0.01


def wait_for(predicate: Callable[[], Any], timeout_s: float = 5.0) -> Any:
    """Poll ``predicate`` until it returns something truthy; fail after the timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    raise AssertionError("condition not met in time")


@dataclass
class Harness:
    """A running daemon (lockstep, virtual bus) plus the host side of the bus."""

    daemon: Daemon
    service: TelemetryService | None
    host: can.BusABC
    proto: Any
    counter: int = 0

    def send(self, frame: Any) -> None:
        raw = self.proto.encode(frame)
        self.host.send(
            can.Message(arbitration_id=raw.can_id, data=raw.data, is_extended_id=raw.is_extended)
        )

    def command(self, motor_radps: tuple[float, float, float]) -> None:
        """One CommandAll frame: speed mode, set speeds at the motor shafts."""
        rpm = tuple(w * 60.0 / (2 * math.pi) for w in motor_radps)
        self.counter = (self.counter + 1) % 256
        self.send(CommandAll(rpm, int(Mode.SPEED), self.counter))  # type: ignore[arg-type]

    async def syncs(self, count: int) -> None:
        """Send ``count`` Sync frames and wait until the daemon has handled them."""
        target = self.daemon.counters.get("syncs") + count
        for _ in range(count):
            self.send(Sync(None))
        await until(lambda: self.daemon.counters.get("syncs") >= target)

    async def drive(self, motor_radps: tuple[float, float, float], syncs: int) -> None:
        """Command and advance, re-commanding often enough to beat the command timeout."""
        for _ in range(syncs // 5):
            self.command(motor_radps)
            await self.syncs(5)


async def until(predicate: Callable[[], Any], timeout_s: float = 5.0) -> None:
    """Await until ``predicate()`` is true (the daemon runs on this same loop)."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("daemon did not get there in time")
        await asyncio.sleep(0.002)


def telemetry_service(
    endpoint: str | None, scenario: Scenario | None = None, **changes: Any
) -> TelemetryService:
    """A telemetry service listening on ``endpoint`` (None: no zenoh at all)."""
    params = replace(TelemetryParams(listen=endpoint or ""), **changes)
    params.validate()
    spec = SessionSpec(listen=(endpoint,)) if endpoint else None
    return TelemetryService(params, spec, RobotParams(), scenario)


@contextlib.asynccontextmanager
async def running(
    service: TelemetryService | None, lockstep: bool = True, robot: RobotParams | None = None
) -> AsyncIterator[Harness]:
    """Run a daemon with ``service`` on a fresh virtual channel until the block ends."""
    channel = f"omnid-telemetry-{next(_ids)}"
    setup = DaemonSetup(
        bus=BusParams(interface="virtual", channel=channel),
        daemon=DaemonParams(lockstep=lockstep),
        robots=(
            RobotSetup(
                None,
                channel,
                robot or RobotParams(),
                FirmwareParams(feedback_period_s=SYNC_PERIOD_S),
                DbcDrive(load_default_protocol()),
            ),
        ),
        services=[service] if service else [],
    )
    daemon = Daemon(setup)
    stop = asyncio.Event()
    host = can.Bus(interface="virtual", channel=channel)
    task = asyncio.create_task(daemon.run(stop))
    try:
        await until(lambda: daemon.slots[0].bank.booted or task.done())
        if task.done():
            task.result()
        yield Harness(daemon, service, host, setup.robots[0].drive.frame_decoder())
    finally:
        stop.set()
        await asyncio.wait_for(task, 5.0)
        host.shutdown()


async def ask(
    session: zenoh.Session, selector: str, payload: Any = None, timeout_s: float = 3.0
) -> list[tuple[str, Any, bool]]:
    """Query from a worker thread (the daemon answers on this loop): (key, value, ok) list."""
    from omnid.telemetry.client import decode_value

    def run() -> list[tuple[str, Any, bool]]:
        kwargs: dict[str, Any] = {"timeout": timeout_s}
        if payload is not None:
            kwargs["payload"] = json.dumps(payload).encode()
        out = []
        for reply in session.get(selector, **kwargs):
            if reply.ok is not None:
                out.append((str(reply.ok.key_expr), decode_value(reply.ok), True))
            else:
                out.append((selector, decode_value(reply.err), False))
        return out

    return await asyncio.to_thread(run)


def _alive(client: zenoh.Session, robot: str) -> bool:
    replies = client.liveliness().get(f"omnid/{robot}/alive", timeout=1)
    return any(r.ok is not None for r in replies)


async def wait_alive(client: zenoh.Session, robot: str = "robot1") -> None:
    """Wait until the daemon's liveliness token is visible: the client is connected."""
    await asyncio.to_thread(wait_for, lambda: _alive(client, robot))
