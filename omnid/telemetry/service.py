"""The telemetry :class:`~omnid.daemon.service.Service`: state, events, queries and control.

On the loop, ``after_tick`` applies due scenario events and, at the state rate, copies a
snapshot into a bounded queue; a thread encodes and puts it. zenoh callbacks only hand the
query to the loop (``call_soon_threadsafe``); answers and control changes happen there.
"""

from __future__ import annotations

import json
import logging
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import zenoh

from omnid import __version__
from omnid.daemon.events import DaemonEvent
from omnid.daemon.service import ServiceContext, ServiceStartError
from omnid.schema import ParameterError
from omnid.telemetry.control import ControlTarget
from omnid.telemetry.events import event_record
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.publisher import QueuedPublisher
from omnid.telemetry.requests import ControlError, ControlRequest, parse_request
from omnid.telemetry.scenario import Scenario, ScenarioCursor
from omnid.telemetry.session import SessionSpec, TelemetryConfigError, open_session
from omnid.telemetry.state_record import (
    BINARY_ENCODING,
    JSON_ENCODING,
    StateSnapshot,
    encode_binary,
    encode_json,
    take_snapshot,
)

if TYPE_CHECKING:
    from omnid.nodes.drive_bank import DriveBank
    from omnid.physics import RobotParams
    from omnid.physics.sensors import Sensors

log = logging.getLogger(__name__)

EVENT_QUEUE_LENGTH = 1024
_TIME_TOLERANCE_S = 1e-9


def check_state_rate(params: TelemetryParams, controller_rate_hz: float) -> None:
    """The state rate may not exceed the controller rate (one record per tick at most)."""
    if params.state_rate_hz > controller_rate_hz * (1 + 1e-9):
        raise ParameterError(
            "telemetry.state_rate_hz",
            params.state_rate_hz,
            f"<= controller.rate_hz ({controller_rate_hz:g})",
        )


class TelemetryService:
    """Publishes ground truth of robot ``index`` and serves queries and control requests.

    With ``spec = None`` no zenoh session is opened: only the scenario runs (and events are
    kept in :attr:`events`), so a CI run needs no network at all.
    """

    name = "telemetry"

    def __init__(
        self,
        params: TelemetryParams,
        spec: SessionSpec | None,
        robot_params: RobotParams,
        scenario: Scenario | None = None,
        index: int = 0,
    ) -> None:
        self.params = params
        self.spec = spec
        self.robot_params = robot_params
        self.scenario = scenario
        self.index = index
        self.prefix = f"omnid/{params.robot_name}"
        self.counters: dict[str, int] = dict.fromkeys(
            (
                "queries",
                "control_applied",
                "control_refused",
                "scenario_applied",
                "scenario_failed",
                "events",
            ),
            0,
        )
        self.events: deque[dict[str, Any]] = deque(maxlen=max(params.event_history, 1))
        self.latest: StateSnapshot | None = None
        self._cursor = ScenarioCursor(scenario) if scenario is not None else None
        self._period_s = 1.0 / params.state_rate_hz
        self._next_state_s = 0.0
        self._entities: list[Any] = []
        self._threads: list[QueuedPublisher] = []
        #: the vision stand-in and self-localisation on a field (None without a world)
        self.sensors: Sensors | None = None
        self._sensor_pub: QueuedPublisher | None = None
        self._session: zenoh.Session | None = None
        self._state_pub: QueuedPublisher | None = None
        self._event_pub: QueuedPublisher | None = None
        self._unsubscribe: Callable[[], None] | None = None
        self._ctx: ServiceContext | None = None
        self._bank: DriveBank | None = None
        self.target: ControlTarget | None = None
        #: a team's one session (set by ``TeamTelemetry``); not closed here
        self.shared_session: zenoh.Session | None = None

    # lifecycle ------------------------------------------------------------------------------
    @property
    def ctx(self) -> ServiceContext:
        """The daemon's context; only between :meth:`start` and :meth:`close`."""
        if self._ctx is None:
            raise RuntimeError("telemetry service used before start()")
        return self._ctx

    async def start(self, ctx: ServiceContext) -> None:
        """Open the session; declare publishers, the liveliness token and the queryable."""
        self._ctx = ctx
        check_state_rate(self.params, float(self.robot_params.controller.rate_hz))
        robot = ctx.robot(self.index)
        self._bank = robot.bank
        self.target = ControlTarget(
            ctx.robots, self.index, robot.bank, ctx.faults, self.robot_params, ctx.world
        )
        if self.spec is not None:
            try:
                self._open_zenoh(self.spec)
            except TelemetryConfigError as exc:
                raise ServiceStartError(
                    f"telemetry: {exc}\n  fix: another omnid (or zenoh peer) may hold the "
                    "port; give this daemon its own endpoint (--zenoh-listen tcp/127.0.0.1:7449 or "
                    "telemetry.listen in its config), or run it with --no-telemetry"
                ) from exc
        if robot.events is ctx.events:
            self._unsubscribe = ctx.events.subscribe(self._on_daemon_event)
        else:  # a team: this robot's node events, and the daemon's own from the daemon's sink
            own = robot.events.subscribe(self._on_daemon_event)
            daemon = ctx.events.subscribe(self._on_team_event)
            self._unsubscribe = lambda: (own(), daemon())[0]
        self._next_state_s = float(ctx.robots.t_s)
        if ctx.sensors:
            self.sensors = ctx.sensors[self.index]
        if self.scenario is not None:
            log.info("scenario %s: %d events", self.scenario.name, len(self.scenario.events))

    def _open_zenoh(self, spec: SessionSpec) -> None:
        session = self.shared_session
        if session is None:
            self._session = session = open_session(spec)
        binary = self.binary
        state = session.declare_publisher(
            f"{self.prefix}/state",
            encoding=zenoh.Encoding(BINARY_ENCODING if binary else JSON_ENCODING),
            congestion_control=zenoh.CongestionControl.DROP,
        )
        events = session.declare_publisher(
            f"{self.prefix}/events",
            encoding=zenoh.Encoding("application/json"),
            congestion_control=zenoh.CongestionControl.DROP,
        )
        encode = encode_binary if binary else encode_json
        self._state_pub = QueuedPublisher(
            lambda snap: state.put(encode(snap)), self.params.queue_length, "omnid-zenoh-state"
        )
        self._event_pub = QueuedPublisher(
            lambda rec: events.put(json.dumps(rec).encode()),
            EVENT_QUEUE_LENGTH,
            "omnid-zenoh-events",
        )
        self._threads = [self._state_pub, self._event_pub]
        if self._ctx is not None and self._ctx.world is not None:
            pubs = {
                kind: session.declare_publisher(
                    f"{self.prefix}/{kind}",
                    encoding=zenoh.Encoding("application/json"),
                    congestion_control=zenoh.CongestionControl.DROP,
                )
                for kind in ("vision", "localization", "world")
            }
            self._sensor_pub = QueuedPublisher(
                lambda item: pubs[item[0]].put(json.dumps(item[1]).encode()),
                EVENT_QUEUE_LENGTH,
                "omnid-zenoh-sensors",
            )
            self._threads.append(self._sensor_pub)
            self._entities.extend(pubs.values())
        token = session.liveliness().declare_token(f"{self.prefix}/alive")
        queryable = session.declare_queryable(f"{self.prefix}/**", self._on_query)
        self._entities = [queryable, token, events, state]
        log.info(
            "telemetry: %s/** on %s (control %s)",
            self.prefix,
            ", ".join(spec.listen + spec.connect) or "zenoh config",
            "allowed" if self.params.allow_control else "off",
        )

    async def close(self) -> None:
        """Undeclare, drain the publisher threads (bounded) and close the session."""
        if self._unsubscribe is not None:
            self._unsubscribe()
        for thread in self._threads:  # first: they put through the publishers
            thread.close(timeout_s=0.5)
        for entity in self._entities:
            try:
                entity.undeclare()
            except Exception:  # already gone with the session
                log.debug("undeclare failed", exc_info=True)
        if self._session is not None:
            self._session.close()
            self._session = None

    # hot path -------------------------------------------------------------------------------
    def after_tick(self, t_s: float) -> None:
        """Apply due scenario events; at the state rate queue one snapshot (no I/O here)."""
        if self._cursor is not None and self._cursor.remaining:
            for event in self._cursor.due(t_s):
                self._apply_scenario_event(event.request, event.t_s)
        if self.sensors is not None and self._sensor_pub is not None:
            for item in self.sensors.released:
                self._sensor_pub.offer(item)
        if t_s + _TIME_TOLERANCE_S < self._next_state_s:
            return
        self._next_state_s += self._period_s
        if self._next_state_s <= t_s:  # fell behind (paused loop): do not burst
            self._next_state_s = t_s + self._period_s
        self.latest = snap = self.snapshot()
        if self._state_pub is not None:
            self._state_pub.offer(snap)
        if self._sensor_pub is not None and self._ctx is not None and self._ctx.world is not None:
            world = self._ctx.world
            self._sensor_pub.offer(("world", world.record(world.world_of(self.index))))

    def snapshot(self) -> StateSnapshot:
        """The current state of the robot (physics arrays plus node states and flags)."""
        ctx = self.ctx
        bank = self._bank or ctx.robot(self.index).bank
        by_node, flags = bank.states(), bank.errors()
        states = [by_node[n].name.lower() for n in (1, 2, 3)]
        errors = [flags[n] for n in (1, 2, 3)]
        return take_snapshot(ctx.robots, self.index, states, errors)

    @property
    def binary(self) -> bool:
        """Whether state records use the binary encoding (else JSON)."""
        return self.params.encoding == "binary"

    def current_state(self) -> StateSnapshot:
        """The latest published snapshot, or a fresh one before the first."""
        if self.latest is None:
            self.latest = self.snapshot()
        return self.latest

    # events ---------------------------------------------------------------------------------
    def publish_event(self, record: dict[str, Any]) -> None:
        """Keep ``record`` in the history and publish it on ``omnid/<robot>/events``."""
        self.events.append(record)
        self.counters["events"] += 1
        if self._event_pub is not None:
            self._event_pub.offer(record)

    def _on_daemon_event(self, event: object) -> None:
        self.publish_event(event_record(event, self._sim_time()))

    def _on_team_event(self, event: object) -> None:
        if isinstance(event, DaemonEvent):  # node events arrive through the robot's own sink
            self._on_daemon_event(event)

    def _sim_time(self) -> float:
        return float(self._ctx.robots.t_s) if self._ctx is not None else 0.0

    # control --------------------------------------------------------------------------------
    def _apply(self, request: ControlRequest, source: str, t_s: float | None = None) -> None:
        """Apply a checked request, log it and publish the change as an event."""
        assert self.target is not None
        change = self.target.apply(request)
        now = self._sim_time()
        self.counters["scenario_applied" if source == "scenario" else "control_applied"] += 1
        log.info("%s %s at t = %.6f s: %s", source, request.name, now, change)
        record = {
            "t_s": now,
            "kind": "control",
            "source": source,
            "control": request.name,
            "change": change,
        }
        if t_s is not None:
            record["scheduled_t_s"] = t_s
        self.publish_event(record)

    def _apply_scenario_event(self, request: ControlRequest, t_s: float) -> None:
        try:
            self._apply(request, "scenario", t_s)
        except ControlError as exc:
            self._refused(request.name, "scenario", exc, "scenario_failed")

    def _refused(self, name: str, source: str, exc: Exception, counter: str) -> None:
        self.counters[counter] += 1
        log.warning("%s %s refused: %s", source, name, exc)
        self.publish_event(
            {
                "t_s": self._sim_time(),
                "kind": "control_refused",
                "source": source,
                "control": name,
                "error": str(exc),
            }
        )

    def control(self, name: str, payload: Any, source: str = "zenoh") -> dict[str, Any]:
        """Check and apply one request (loop thread); raises :class:`ControlError` if refused."""
        try:
            if not self.params.allow_control:
                raise ControlError(
                    "control is disabled: start omnid run with --allow-control "
                    "(or telemetry.allow_control = true)"
                )
            request = parse_request(name, payload, type(self.robot_params.friction))
            self._apply(request, source)
        except ControlError as exc:
            self._refused(name, source, exc, "control_refused")
            raise
        return self.events[-1]

    # queries --------------------------------------------------------------------------------
    def _on_query(self, query: zenoh.Query) -> None:
        """zenoh thread: hand the query to the loop; never touch the simulation here."""
        try:
            self.ctx.loop.call_soon_threadsafe(self._answer, query)
        except RuntimeError:  # loop closed: shutting down
            query.reply_err(json.dumps({"error": "omnid is shutting down"}))
            query.drop()

    def _answer(self, query: zenoh.Query) -> None:
        from omnid.telemetry.queries import answer_query

        self.counters["queries"] += 1
        try:
            answer_query(self, query)
        except Exception:
            log.exception("query %s failed", query.key_expr)
            query.reply_err(json.dumps({"error": "internal error, see the daemon log"}))
        finally:
            query.drop()

    def info(self) -> dict[str, Any]:
        """The ``omnid/<robot>/info`` answer."""
        return {
            "robot": self.params.robot_name,
            "version": __version__,
            "t_s": self._sim_time(),
            "state_rate_hz": self.params.state_rate_hz,
            "encoding": self.params.encoding,
            "allow_control": self.params.allow_control,
            "lockstep": self._ctx is not None and self._ctx.lockstep,
            "scenario": None
            if self.scenario is None
            else {
                "name": self.scenario.name,
                "events": len(self.scenario.events),
                "remaining": self._cursor.remaining if self._cursor else 0,
            },
        }

    def sensor_frame(self, kind: str) -> dict[str, Any] | None:
        """The latest published ``vision`` or ``localization`` frame (None before the first,
        or without a world)."""
        return None if self.sensors is None else self.sensors.latest.get(kind)

    def world_state(self) -> dict[str, Any] | None:
        """The ``omnid/<robot>/world`` answer: the ball and every robot's true pose, or None
        without a world."""
        world = self._ctx.world if self._ctx is not None else None
        if world is None:
            return None
        return world.record(world.world_of(self.index))

    def control_state(self) -> dict[str, Any]:
        """What control has changed so far (the ``params`` answer); empty before start."""
        return self.target.state() if self.target is not None else {}

    def recent_events(self) -> list[dict[str, Any]]:
        """The kept event history, oldest first."""
        return list(self.events)

    def all_counters(self) -> dict[str, dict[str, Any]]:
        """The ``counters`` answer: the daemon's and the telemetry's own."""
        return {"daemon": self.ctx.counters(), "telemetry": self.telemetry_counters()}

    def telemetry_counters(self) -> dict[str, int]:
        """Own counters plus the publisher threads' (sent, dropped)."""
        out = dict(self.counters)
        for label, pub in (("state", self._state_pub), ("event", self._event_pub)):
            if pub is not None:
                out[f"{label}_sent"] = pub.sent
                out[f"{label}_dropped"] = pub.dropped
        return out
