"""The emulator handle a HIL test holds: time, ground truth, captures, control, counters.

:class:`Emulator` holds what every kind of emulator shares (Sync-driven lockstep time,
``wait_until``, captures, the control requests of ``omnid control``, async variants); the
in-process kind (:mod:`omnid.testing.inprocess`) and the child-process kind
(:mod:`omnid.testing.child`) add how to reach the daemon. Every wait is bounded in wall time.
"""

from __future__ import annotations

import abc
import asyncio
import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import can

from omnid.testing.capture import Capture
from omnid.testing.options import EmulatorError, EmulatorOptions
from omnid.testing.truth import GroundTruth

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.protocol import CanFrame, Protocol

#: Sync frames sent before waiting for the daemon: below its receive buffer (rx_queue_frames)
SYNC_CHUNK = 200
#: with a frame-drop fault: wall time without progress after which lost Syncs are resent
#: (in-process; over TCP 20 times the settle time)
_DROP_STALL_S = 0.02


class Emulator(abc.ABC):
    """One running emulator of the robot's three controllers (see the module doc)."""

    def __init__(self, options: EmulatorOptions, config: Config) -> None:
        from omnid.config.team import robot_configs
        from omnid.nodes import FirmwareParams
        from omnid.profiles import configured_drive
        from omnid.protocol import FrameKind, ProtocolParams, Sync, load_protocol

        self.options = options
        self.interface = options.interface
        self.lockstep = options.lockstep
        self.config = config
        robots = robot_configs(config) if config.team else [(options.robot, config)]
        #: each robot's channel by name (one entry without a team)
        self.channels = {name: str(robot.value("bus.channel")) for name, robot in robots}
        # a team: the emulator's own bus, protocol and Syncs are the first robot's (its offset)
        self.robot, first = robots[0]
        self.channel = str(first.value("bus.channel"))
        self.protocol: Protocol = load_protocol(first.build(ProtocolParams))
        firmware = first.build(FirmwareParams)
        #: simulation time one Sync advances (cia402: the cycle period 0x1006)
        self.feedback_period_s = configured_drive(first).sync_period_s(firmware)
        self.time_scale = float(first.value("daemon.time_scale"))
        self.sync_frame: CanFrame | None = (
            self.protocol.encode(Sync(None)) if self.protocol.supports(FrameKind.SYNC) else None
        )
        self._captures: list[Capture] = []
        #: wall time without a frame after which a bus is taken as read to the end: 0 when
        #: frames are delivered at once (in-process virtual), more over TCP (socketcand)
        self.settle_s = 0.0
        self._frame_drop = False  #: a frame-drop fault is set: Syncs may be lost
        self._buses: list[can.BusABC] = []
        self._host: can.BusABC | None = None
        self._sync_msg: can.Message | None = None
        self.closed = False

    # -- the bus ------------------------------------------------------------------------------

    @property
    def bus_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``can.Bus(**emu.bus_kwargs)``: the bus of the software."""
        return {"interface": self.interface, "channel": self.channel, **self.options.bus_args}

    def open_bus(self) -> can.BusABC:
        """A ``can.Bus`` on the emulator's channel, shut down with the emulator."""
        bus = can.Bus(**self.bus_kwargs)
        self._buses.append(bus)
        return bus

    def _open_host(self) -> None:
        """The emulator's own bus: it sends the lockstep Sync frames."""
        self._host = can.Bus(**self.bus_kwargs)
        if self.sync_frame is not None:
            f = self.sync_frame
            self._sync_msg = can.Message(
                arbitration_id=f.can_id, data=f.data, is_extended_id=f.is_extended
            )

    # -- time ---------------------------------------------------------------------------------

    @property
    @abc.abstractmethod
    def time_s(self) -> float:
        """Simulation time, s (the latest the test side knows)."""

    @abc.abstractmethod
    def _wait_time(
        self, target_s: float, timeout_s: float | None = None, strict: bool = True
    ) -> bool:
        """Return once the daemon's time reached ``target_s`` and its frames are on the bus.

        After ``timeout_s`` (default ``wait_timeout_s``) raise, or return False if not strict.
        """

    def syncs_for(self, seconds: float) -> int:
        """How many Sync frames advance ``seconds``; a fraction of a period is refused."""
        n = round(seconds / self.feedback_period_s)
        if n < 0 or not math.isclose(n * self.feedback_period_s, seconds, abs_tol=1e-9):
            raise ValueError(
                f"advance({seconds!r}): a whole number of feedback periods "
                f"({self.feedback_period_s * 1e3:g} ms) >= 0 in lockstep"
            )
        return n

    def advance(self, seconds: float) -> float:
        """Advance simulated time by ``seconds``; returns the new time.

        Lockstep: sends the Sync frames (one per feedback period) and returns when the frames
        of that time are on the bus. Real time: sleeps ``seconds / time_scale``.
        """
        self._check_open()
        if not self.lockstep:
            time.sleep(max(seconds, 0.0) / self.time_scale)
            self._drain_captures(settle_s=self.settle_s)
            return self.time_s
        n = self.syncs_for(seconds)
        assert self._host is not None and self._sync_msg is not None
        host, sync = self._host, self._sync_msg
        period, settle = self.feedback_period_s, self.settle_s
        # a capture stamps a Sync's frames with the time it advanced to: one Sync at a time
        most = 1 if self._captures else SYNC_CHUNK
        target = self.time_s
        while n > 0:
            chunk = min(n, most)
            before_s = self.time_s
            self._drain_captures(before_s, settle_s=settle)  # the software's, sent now
            for _ in range(chunk):
                host.send(sync)
            n -= chunk
            target += chunk * period
            self._wait_for(target, host, sync)
            while host.recv(timeout=settle) is not None:  # the host bus hears all: empty it
                pass
            self._drain_captures(self.time_s, before_s, settle)
        return self.time_s

    def _wait_for(self, target_s: float, host: can.BusABC, sync: can.Message) -> None:
        """Wait for ``target_s``; with a frame-drop fault, resend the Syncs that were lost
        (time stalled short of the target)."""
        if not self._frame_drop:
            self._wait_time(target_s)
            return
        deadline = time.monotonic() + self.options.wait_timeout_s
        last = self.time_s
        stall_s = max(_DROP_STALL_S, 20 * self.settle_s)
        while not self._wait_time(target_s, stall_s, strict=False):
            now = self.time_s
            if now == last:  # nothing moved: the rest of the Syncs were dropped
                for _ in range(round((target_s - now) / self.feedback_period_s)):
                    host.send(sync)
            last = now
            if time.monotonic() > deadline:
                raise EmulatorError(
                    f"{self.describe()} did not reach t = {target_s:.4f} s (at {now:.4f} s)"
                )

    def wait_until(
        self,
        predicate: Callable[[GroundTruth], object],
        timeout_s: float,
        step_s: float | None = None,
        each_step: Callable[[], object] | None = None,
    ) -> GroundTruth:
        """Advance (lockstep) or poll (real time) until ``predicate(ground_truth)`` holds.

        ``timeout_s`` is simulated time in lockstep, wall time otherwise; ``step_s`` (default:
        one feedback period) is how far time goes between checks, ``each_step`` is called
        before each step (e.g. the software's own control cycle). Returns the ground truth
        that satisfied the predicate; raises AssertionError showing the last one.
        """
        step = step_s if step_s is not None else self.feedback_period_s
        if self.lockstep:
            self.syncs_for(step)
            end = self.time_s + timeout_s
        else:
            end = time.monotonic() + timeout_s
        while True:
            truth = self.ground_truth()
            if predicate(truth):
                return truth
            now = self.time_s if self.lockstep else time.monotonic()
            if now >= end - 1e-9:
                unit = "simulated" if self.lockstep else "wall"
                raise AssertionError(
                    f"wait_until: {_name(predicate)} still false after {timeout_s:g} s "
                    f"({unit}); last ground truth: {truth.summary()}"
                )
            if each_step is not None:
                each_step()
            self.advance(step)

    # -- ground truth, control, counters, events ---------------------------------------------

    @property
    def has_world(self) -> bool:
        """Whether the robots are on a field (``field.preset`` not ``none``)."""
        from omnid.physics.world_params import FieldParams

        known: bool | None = getattr(self, "_has_world", None)
        if known is None:
            known = self._has_world = self.config.build(FieldParams).enabled
        return known

    @abc.abstractmethod
    def world(self, robot: str | None = None) -> dict[str, Any]:
        """The world's true state, as ``omnid query world`` answers it (docs/field.md): the
        ball and every robot's pose; raises :class:`EmulatorError` without a field."""

    @abc.abstractmethod
    def sensor(self, kind: str, robot: str | None = None) -> dict[str, Any] | None:
        """The latest ``vision`` or ``localization`` frame of the robot (docs/field.md), as its
        software reads it from ``omnid/<robot>/<kind>``; None before the first one."""

    def place_ball(
        self,
        x_m: float,
        y_m: float,
        vx_mps: float = 0.0,
        vy_mps: float = 0.0,
        *,
        height_m: float = 0.0,
        vz_mps: float = 0.0,
    ) -> dict[str, Any]:
        """Put the ball at (x, y), rolling (or flying) without spin; a place overlapping a body
        is refused with :class:`~omnid.telemetry.requests.ControlError`."""
        values = {"x_m": x_m, "y_m": y_m, "vx_mps": vx_mps, "vy_mps": vy_mps}
        return self.control("ball", None, **values, height_m=height_m, vz_mps=vz_mps)

    @abc.abstractmethod
    def ground_truth(self, robot: str | None = None) -> GroundTruth:
        """The state record now: pose, twist, per wheel slip, forces, current, state, errors.

        ``robot``: a team's robot by name (None: the first, or the single robot).
        """

    @abc.abstractmethod
    def control(self, name: str, robot: str | None = None, **payload: Any) -> dict[str, Any]:
        """A control request of ``omnid control`` (friction, load, pose, fault) to ``robot``.

        Checked and applied by the same code; returns the change event. A refused request
        raises :class:`omnid.telemetry.requests.ControlError` and changes nothing.
        """

    def friction(self, robot: str | None = None, **changes: Any) -> dict[str, Any]:
        """A change of carpet: any ``friction.*`` key (``mu_max=0.1``), of a team's ``robot``."""
        return self.control("friction", robot, **changes)

    def load(self, robot: str | None = None, **changes: Any) -> dict[str, Any]:
        """``extra_mass_kg=...`` and/or ``normal_forces_n=[n1, n2, n3]``, of ``robot``."""
        return self.control("load", robot, **changes)

    def set_pose(
        self, x_m: float = 0.0, y_m: float = 0.0, heading_rad: float = 0.0, robot: str | None = None
    ) -> Any:
        """Put the robot (a team's ``robot``) at a pose in the field (one frame for a team)."""
        return self.control("pose", robot, x_m=x_m, y_m=y_m, heading_rad=heading_rad)

    def fault(
        self, kind: str, wheel: int | None = None, robot: str | None = None, **params: Any
    ) -> dict[str, Any]:
        """Inject a fault: ``encoder_stuck``, ``encoder_noise`` (``noise_counts``),
        ``open_circuit``, ``controller`` (per wheel 1..3, None = all three; of a team's
        ``robot``), ``frame_drop`` (``rate``), ``frame_delay`` (``delay_s``; both act on the
        daemon's every channel)."""
        payload = {"kind": kind, **params}
        if wheel is not None:
            payload["wheel"] = wheel
        change = self.control("fault", robot, **payload)
        if kind == "frame_drop":
            self._frame_drop = bool(params.get("active", True)) and params.get("rate", 0) > 0
        return change

    def clear_fault(
        self, kind: str, wheel: int | None = None, robot: str | None = None
    ) -> dict[str, Any]:
        """Remove a fault injected with :meth:`fault`."""
        return self.fault(kind, wheel, robot, active=False)

    @abc.abstractmethod
    def counters(self) -> dict[str, float]:
        """The daemon's counters (frames, drops, ``node.*``, ``sim_time_s``...)."""

    @abc.abstractmethod
    def events(self) -> list[dict[str, Any]]:
        """Every event so far as the JSON records of ``omnid/<robot>/events``, oldest first."""

    def capture(self) -> Capture:
        """A context manager recording the frames on the bus (see :class:`Capture`)."""
        self._check_open()
        return Capture(self)

    # -- async variants (the blocking wait runs in a worker thread; the loop keeps running) ---

    async def advance_async(self, seconds: float) -> float:
        """:meth:`advance` for asyncio tests."""
        return await asyncio.to_thread(self.advance, seconds)

    async def ground_truth_async(self, robot: str | None = None) -> GroundTruth:
        """:meth:`ground_truth` for asyncio tests."""
        return await asyncio.to_thread(self.ground_truth, robot)

    async def wait_until_async(
        self,
        predicate: Callable[[GroundTruth], object],
        timeout_s: float,
        step_s: float | None = None,
    ) -> GroundTruth:
        """:meth:`wait_until` for asyncio tests; the loop runs between the steps."""
        step = step_s if step_s is not None else self.feedback_period_s
        end = self.time_s + timeout_s if self.lockstep else time.monotonic() + timeout_s
        while True:
            truth = await self.ground_truth_async()
            if predicate(truth):
                return truth
            now = self.time_s if self.lockstep else time.monotonic()
            if now >= end - 1e-9:
                raise AssertionError(
                    f"wait_until: {_name(predicate)} still false after {timeout_s:g} s; "
                    f"last ground truth: {truth.summary()}"
                )
            await self.advance_async(step)

    async def control_async(self, name: str, **payload: Any) -> dict[str, Any]:
        """:meth:`control` for asyncio tests."""
        return await asyncio.to_thread(lambda: self.control(name, **payload))

    async def fault_async(
        self, kind: str, wheel: int | None = None, robot: str | None = None, **params: Any
    ) -> Any:
        """:meth:`fault` for asyncio tests."""
        return await asyncio.to_thread(lambda: self.fault(kind, wheel, robot, **params))

    async def counters_async(self) -> dict[str, float]:
        """:meth:`counters` for asyncio tests."""
        return await asyncio.to_thread(self.counters)

    async def events_async(self) -> list[dict[str, Any]]:
        """:meth:`events` for asyncio tests."""
        return await asyncio.to_thread(self.events)

    async def close_async(self) -> None:
        """:meth:`close` for asyncio tests."""
        await asyncio.to_thread(self.close)

    # -- teardown -----------------------------------------------------------------------------

    def _drain_captures(
        self, t_s: float | None = None, sync_t_s: float | None = None, settle_s: float = 0.0
    ) -> None:
        for cap in self._captures:
            cap.drain(t_s, sync_t_s, settle_s)

    def _check_open(self) -> None:
        if self.closed:
            raise EmulatorError(f"emulator on {self.channel} is closed")

    def _close_buses(self) -> None:
        for cap in list(self._captures):
            cap.close()
        for bus in self._buses:
            bus.shutdown()
        self._buses.clear()
        if self._host is not None:
            self._host.shutdown()
            self._host = None

    @abc.abstractmethod
    def close(self) -> None:
        """Stop the daemon and release every bus, bounded in time (idempotent)."""

    def __enter__(self) -> Emulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> str:
        """One line: how the emulator runs."""
        kind = "child process" if self.options.process else "in-process"
        mode = "lockstep" if self.lockstep else f"realtime x{self.time_scale:g}"
        return f"omnid emulator ({kind}, {self.interface} {self.channel}, {mode})"


def _name(predicate: Callable[..., object]) -> str:
    return getattr(predicate, "__name__", None) or repr(predicate)
