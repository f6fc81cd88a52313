"""The in-process emulator: ``Daemon(setup_from_config(cfg)).run(stop)`` on its own thread.

The daemon gets its own event loop on one thread; the test talks to it only through
``call_soon_threadsafe`` (ground truth, control, counters, events, run on that loop between two
advances of time) and through the bus (Sync frames, the software's frames). Two services are
plugged into the daemon: the telemetry service without a zenoh session (control requests and
the event history, exactly as ``omnid control`` reaches them) and :class:`Probe`, which tells
the test side when simulated time reached a target.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

from omnid.testing.emulator import Emulator
from omnid.testing.options import EmulatorError, EmulatorOptions
from omnid.testing.truth import GroundTruth

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.daemon.composition import RobotSetup
    from omnid.daemon.service import ServiceContext
    from omnid.telemetry.service import TelemetryService
    from omnid.telemetry.team import TeamTelemetry

T = TypeVar("T")

_TIME_TOLERANCE_S = 1e-9


class Probe:
    """A daemon service that wakes the test when simulated time reaches a target."""

    name = "omnid-testing-probe"

    def __init__(self) -> None:
        self.t_s = 0.0
        self.ctx: ServiceContext | None = None
        self.booted: concurrent.futures.Future[None] = concurrent.futures.Future()
        self._lock = threading.Lock()
        self._waiters: list[tuple[float, concurrent.futures.Future[None]]] = []
        self._wake_at = float("inf")
        self._unsubscribe: Callable[[], None] | None = None

    async def start(self, ctx: ServiceContext) -> None:
        """Keep the context; the daemon has booted once it emits ``started``."""
        self.ctx = ctx
        self.t_s = float(ctx.robots.t_s)
        self._unsubscribe = ctx.events.subscribe(self._on_event)

    def _on_event(self, event: object) -> None:
        if getattr(event, "kind", None) == "started" and not self.booted.done():
            self.booted.set_result(None)

    def after_tick(self, t_s: float) -> None:
        """Cheap: one comparison unless a waiter is due."""
        self.t_s = t_s
        if t_s + _TIME_TOLERANCE_S >= self._wake_at:
            self._release(t_s)

    def when(self, target_s: float) -> concurrent.futures.Future[None]:
        """A future done once simulated time reaches ``target_s`` (any thread)."""
        fut: concurrent.futures.Future[None] = concurrent.futures.Future()
        with self._lock:
            if self.t_s + _TIME_TOLERANCE_S >= target_s:
                fut.set_result(None)
                return fut
            self._waiters.append((target_s, fut))
            self._wake_at = min(self._wake_at, target_s)
        return fut

    def _release(self, t_s: float) -> None:
        with self._lock:
            due = [w for w in self._waiters if t_s + _TIME_TOLERANCE_S >= w[0]]
            self._waiters = [w for w in self._waiters if w not in due]
            self._wake_at = min((w[0] for w in self._waiters), default=float("inf"))
        for _, fut in due:
            fut.set_result(None)

    def fail_all(self, exc: BaseException) -> None:
        """The daemon is gone: every waiter gets ``exc``."""
        with self._lock:
            waiters, self._waiters = self._waiters, []
        if not self.booted.done():
            self.booted.set_exception(exc)
        for _, fut in waiters:
            if not fut.done():
                fut.set_exception(exc)

    async def close(self) -> None:
        """Stop listening to events."""
        if self._unsubscribe is not None:
            self._unsubscribe()


class InProcessEmulator(Emulator):
    """The daemon on a thread of the test process (any python-can interface, ``virtual`` too)."""

    def __init__(self, options: EmulatorOptions) -> None:
        options.check()
        config = options.load()
        super().__init__(options, config)
        from omnid.daemon.from_config import robot_setups, setup_from_config

        robots = robot_setups(config)
        self.team, self.telemetry = _telemetry(config, robots)
        self.probe = Probe()
        if self.interface != "virtual":  # kernel or network buses deliver a moment later
            self.settle_s = 0.002
        self.setup = setup_from_config(
            config,
            robots=robots,
            services=[self.team or self.telemetry, self.probe],
            bus_kwargs=dict(options.bus_args),
        )
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._pending: set[concurrent.futures.Future[Any]] = set()
        self._error: BaseException | None = None
        self._counters: dict[str, float] | None = None
        self._thread = threading.Thread(
            target=self._main, name=f"omnid-testing-{self.channel}", daemon=True
        )
        self._thread.start()
        try:
            self.probe.booted.result(options.start_timeout_s)
        except concurrent.futures.TimeoutError:
            self.close()
            raise EmulatorError(
                f"emulator on {self.channel} did not boot within {options.start_timeout_s:g} s"
            ) from None
        except BaseException:
            self.close()
            raise
        self._open_host()

    # -- the daemon's thread ------------------------------------------------------------------

    def _main(self) -> None:
        from omnid.daemon.clock import new_event_loop
        from omnid.daemon.core import Daemon

        loop = new_event_loop(self.setup.daemon.precise_timer)
        try:
            self._stop = asyncio.Event()
            self._loop = loop
            daemon = Daemon(self.setup)
            self._counters = loop.run_until_complete(daemon.run(self._stop))
        except BaseException as exc:
            self._error = exc
        finally:
            self._loop = None
            gone = EmulatorError(f"emulator on {self.channel} stopped: {self._error or 'closed'}")
            self.probe.fail_all(gone)
            for fut in list(self._pending):
                if not fut.done():
                    fut.set_exception(gone)
            loop.run_until_complete(loop.shutdown_asyncgens())
            loop.run_until_complete(loop.shutdown_default_executor())
            loop.close()

    def _call(self, fn: Callable[[], T]) -> T:
        """Run ``fn()`` on the daemon's loop (between two ticks) and return its result."""
        self._check_open()
        fut: concurrent.futures.Future[T] = concurrent.futures.Future()

        def run() -> None:
            if fut.set_running_or_notify_cancel():
                try:
                    fut.set_result(fn())
                except BaseException as exc:
                    fut.set_exception(exc)

        loop = self._loop
        if loop is None:
            raise self._gone()
        self._pending.add(fut)
        try:
            loop.call_soon_threadsafe(run)
        except RuntimeError:
            raise self._gone() from None
        try:
            return fut.result(self.options.wait_timeout_s)
        except concurrent.futures.TimeoutError:
            raise EmulatorError(
                f"emulator on {self.channel} did not answer within "
                f"{self.options.wait_timeout_s:g} s"
            ) from None
        finally:
            self._pending.discard(fut)

    def _gone(self) -> EmulatorError:
        return EmulatorError(f"emulator on {self.channel} is not running: {self._error}")

    # -- Emulator -----------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Simulation time after the latest tick."""
        return self.probe.t_s

    def _wait_time(
        self, target_s: float, timeout_s: float | None = None, strict: bool = True
    ) -> bool:
        wait_s = self.options.wait_timeout_s if timeout_s is None else timeout_s
        try:
            self.probe.when(target_s).result(wait_s)
        except concurrent.futures.TimeoutError:
            if not strict:
                return False
            raise EmulatorError(
                f"emulator on {self.channel} did not reach t = {target_s:.4f} s within "
                f"{wait_s:g} s (at t = {self.time_s:.4f} s; counters {self.counters()})"
            ) from None
        return True

    def _service(self, robot: str | None) -> TelemetryService:
        """The telemetry service of ``robot`` (None: the first robot)."""
        if robot is None or (self.team is None and robot == self.options.robot):
            return self.telemetry
        if self.team is None:
            raise EmulatorError(
                f"robot {robot!r}: this emulator runs one robot, {self.options.robot!r}"
            )
        try:
            return self.team.member(robot)
        except KeyError as exc:
            raise EmulatorError(str(exc.args[0])) from None

    def ground_truth(self, robot: str | None = None) -> GroundTruth:
        """Taken on the daemon's loop, right now (not the latest 100 Hz record)."""
        from omnid.telemetry.state_record import to_record

        service = self._service(robot)

        def take() -> GroundTruth:
            record = to_record(service.snapshot())
            world = service.world_state()
            if world is not None:
                record["ball"] = world["ball"]
            return GroundTruth.from_record(record)

        return self._call(take)

    def sensor(self, kind: str, robot: str | None = None) -> dict[str, Any] | None:
        """The telemetry service's latest frame of ``kind``."""
        if kind not in ("vision", "localization"):
            raise EmulatorError(f"sensor {kind!r}: one of vision, localization")
        service = self._service(robot)
        return self._call(lambda: service.sensor_frame(kind))

    def world(self, robot: str | None = None) -> dict[str, Any]:
        """The world record, taken on the daemon's loop now."""
        service = self._service(robot)
        record = self._call(service.world_state)
        if record is None:
            raise EmulatorError("no world: this emulator runs with field.preset = 'none'")
        return record

    def control(self, name: str, robot: str | None = None, **payload: Any) -> dict[str, Any]:
        """Through the telemetry service's ``control`` (the path of ``omnid control``)."""
        service = self._service(robot)
        return self._call(lambda: service.control(name, payload, source="omnid.testing"))

    def counters(self) -> dict[str, float]:
        """The daemon's counters now (after the emulator closed: the final ones)."""
        if self.closed and self._counters is not None:
            return dict(self._counters)
        probe = self.probe
        assert probe.ctx is not None
        return self._call(probe.ctx.counters)

    def events(self) -> list[dict[str, Any]]:
        """The telemetry service's event history (node, daemon and control events)."""
        if self.closed:
            return self.telemetry.recent_events()
        return self._call(self.telemetry.recent_events)

    def close(self) -> None:
        """Stop the daemon (bounded by its shutdown timeout), then close the buses."""
        if self.closed:
            return
        self.closed = True
        self._drain_captures()
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None:
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                loop.call_soon_threadsafe(stop.set)
        bound_s = 2 * self.setup.daemon.shutdown_timeout_s + 2.0
        self._thread.join(bound_s)
        self._close_buses()
        if self._thread.is_alive():
            raise EmulatorError(f"emulator on {self.channel} did not stop within {bound_s:g} s")
        if self._error is not None:
            raise EmulatorError(f"emulator on {self.channel} failed: {self._error!r}") from (
                self._error
            )


def _telemetry(
    config: Config, robots: tuple[RobotSetup, ...]
) -> tuple[TeamTelemetry | None, TelemetryService]:
    """The telemetry without zenoh: a team's (and its first robot's), or the one robot's."""
    from omnid.telemetry.params import TelemetryParams
    from omnid.telemetry.provider import team_service
    from omnid.telemetry.service import TelemetryService

    params = config.build(TelemetryParams)
    if robots[0].name is not None:
        team = team_service(robots, params, None, None)
        return team, team.members[0]
    return None, TelemetryService(params, None, robots[0].robot)
