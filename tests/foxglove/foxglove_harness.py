"""A lockstep daemon on a fresh virtual channel with the Foxglove bridge on a free port, the
host side of the bus, and the ground truth recorded at every advance of time."""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import math
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field, replace
from typing import Any

import can

from omnid.daemon.busio import BusSpec
from omnid.daemon.composition import RobotSetup, WorldSetup
from omnid.daemon.core import Daemon, DaemonSetup
from omnid.daemon.params import BusParams, DaemonParams
from omnid.daemon.service import Service, ServiceContext
from omnid.foxglove.bridge import BridgeRobot, FoxgloveService
from omnid.foxglove.params import FoxgloveParams
from omnid.nodes import FirmwareParams
from omnid.physics import RobotParams, body_to_motor_radps
from omnid.profiles.dbc import DbcDrive
from omnid.protocol import CommandAll, Mode, Sync, load_default_protocol

_ids = itertools.count()
#: one Sync advances 10 controller ticks (10 ms)
SYNC_PERIOD_S = 0.01


@dataclass
class TruthService:
    """Records the true state after every advance of time: t_s -> values."""

    name: str = "truth"
    truth: dict[float, dict[str, Any]] = field(default_factory=dict)
    _ctx: ServiceContext | None = None

    async def start(self, ctx: ServiceContext) -> None:
        self._ctx = ctx

    def after_tick(self, t_s: float) -> None:
        assert self._ctx is not None
        r = self._ctx.robots
        self.truth[round(t_s, 9)] = {
            "x_m": float(r.x_m[0]),
            "y_m": float(r.y_m[0]),
            "heading_rad": float(r.heading_rad[0]),
            "vx_mps": float(r.vx_mps[0]),
            "slip_mps": r.slip_mps[0].tolist(),
            "force_n": r.force_n[0].tolist(),
            "current_a": r.current_a[0].tolist(),
        }

    async def close(self) -> None:
        pass

    def at(self, log_time_ns: int) -> dict[str, Any]:
        return self.truth[round(log_time_ns / 1e9, 9)]


@dataclass
class Harness:
    daemon: Daemon
    bridge: FoxgloveService
    truth: TruthService
    host: can.BusABC
    channel: str = ""
    counter: int = 0
    sent_rpm: list[tuple[float, ...]] = field(default_factory=list)

    def command_body(self, vx_mps: float, vy_mps: float, omega_radps: float) -> None:
        """One CommandAll frame asking for this body velocity (speed mode)."""
        motor = body_to_motor_radps(RobotParams(), vx_mps, vy_mps, omega_radps)
        rpm = tuple(round(w * 60.0 / (2 * math.pi)) for w in motor)
        self.sent_rpm.append(rpm)
        self.counter = (self.counter + 1) % 256
        self._send(CommandAll(rpm, int(Mode.SPEED), self.counter))  # type: ignore[arg-type]

    def _send(self, frame: Any) -> None:
        raw = load_default_protocol().encode(frame)
        self.host.send(
            can.Message(arbitration_id=raw.can_id, data=raw.data, is_extended_id=raw.is_extended)
        )

    async def drive(self, vx_mps: float, syncs: int) -> None:
        """Command and advance ``syncs`` feedback periods, re-commanding every 5."""
        for k in range(syncs):
            if k % 5 == 0:
                self.command_body(vx_mps, 0.0, 0.0)
            target = self.daemon.counters.get("syncs") + 1
            self._send(Sync(None))
            await until(lambda t=target: self.daemon.counters.get("syncs") >= t)


async def until(predicate: Callable[[], Any], timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("not reached in time")
        await asyncio.sleep(0.002)


@contextlib.asynccontextmanager
async def running(
    extra: list[Service] | None = None, world: WorldSetup | None = None, **changes: Any
) -> AsyncIterator[Harness]:
    """A lockstep daemon with the bridge (``FoxgloveParams`` changes) on a free port, and the
    ``extra`` services (e.g. zenoh telemetry); on ``world``'s field when given."""
    channel = f"omnid-foxglove-{next(_ids)}"
    params = replace(FoxgloveParams(listen="127.0.0.1:0", can_frames=True), **changes)
    params.validate()
    spec, protocol = BusSpec("virtual", channel), load_default_protocol()
    bridge = FoxgloveService(params, [BridgeRobot("robot1", RobotParams(), 0, spec, protocol)])
    truth = TruthService()
    services: list[Service] = [truth, bridge, *(extra or [])]
    setup = DaemonSetup(
        bus=BusParams(interface="virtual", channel=channel),
        daemon=DaemonParams(lockstep=True),
        robots=(
            RobotSetup(
                None,
                channel,
                RobotParams(),
                FirmwareParams(feedback_period_s=SYNC_PERIOD_S),
                DbcDrive(protocol),
            ),
        ),
        services=services,
        world=world,
    )
    daemon = Daemon(setup)
    stop = asyncio.Event()
    host = can.Bus(interface="virtual", channel=channel)
    task = asyncio.create_task(daemon.run(stop))
    try:
        await until(lambda: daemon.slots[0].bank.booted or task.done())
        if task.done():
            task.result()
        yield Harness(daemon, bridge, truth, host, channel)
    finally:
        stop.set()
        try:
            await asyncio.wait_for(task, 5.0)
        finally:
            host.shutdown()
