"""The Foxglove bridge of ``omnid run --foxglove``, a daemon :class:`~omnid.daemon.service.Service`.

One server for the daemon's robots: each robot (each member of a team) has its own topics, all
in the frame ``field``, so one 3D panel shows the team.

On the loop, ``after_tick`` only decides whether a pose or signal instant is due and, if so,
copies a snapshot into a bounded drop-oldest queue (like the zenoh publisher). A thread turns
snapshots and events into Foxglove messages and logs them; the SDK's server (its own threads)
sends them to the clients. Raw CAN frames come from a second bus on each robot channel, read
by a thread per channel, so the tick path never sees them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import can
import foxglove

from omnid.daemon.busio import BusSpec, from_message
from omnid.daemon.events import DaemonEvent
from omnid.daemon.service import ServiceContext, ServiceStartError
from omnid.foxglove.can_frames import frame_message
from omnid.foxglove.channels import Field, RobotChannels, WorldChannel, robot_shape, world_shape
from omnid.foxglove.params import FoxgloveParams
from omnid.foxglove.signals import Decimator
from omnid.listen_address import is_loopback
from omnid.physics import motor_to_body
from omnid.protocol import Protocol
from omnid.telemetry.events import event_record
from omnid.telemetry.publisher import QueuedPublisher
from omnid.telemetry.state_record import TWIST_FIELDS, take_snapshot, to_record

if TYPE_CHECKING:
    from omnid.nodes.drive_bank import DriveBank
    from omnid.physics import RobotParams

log = logging.getLogger("omnid.foxglove")
_EVENT_QUEUE_LENGTH = 1024
_RECV_TIMEOUT_S = 0.1


@dataclass(frozen=True)
class BridgeRobot:
    """One robot the bridge serves: its name (topics), parameters, batch row, and the bus its
    frames are on (``spec`` None: no frames; ``protocol`` None: frames served raw)."""

    name: str
    params: RobotParams
    index: int = 0
    spec: BusSpec | None = None
    protocol: Protocol | None = None


class _Served:
    """A robot's channels in the bridge's context, with its bank once started."""

    def __init__(self, robot: BridgeRobot, context: foxglove.Context, field: Field) -> None:
        self.robot = robot
        self.channels = RobotChannels(context, robot.name, robot_shape(robot.params), field)
        self.bank: DriveBank | None = None


class _FrameReader:
    """A second bus on one channel and the thread that reads it, for the robots on it."""

    def __init__(self, spec: BusSpec, bus: can.BusABC, robots: list[_Served]) -> None:
        self.spec, self.bus, self.robots = spec, bus, robots
        self.thread: threading.Thread | None = None


class FoxgloveService:
    """Serves the daemon's robots (one, or a team in one scene) to Foxglove clients.

    Every robot has its own topics (``/omnid/<name>/...``) in one server; all poses are in
    the shared frame ``field``, so a 3D panel shows the whole team.
    """

    name = "foxglove"

    def __init__(self, params: FoxgloveParams, robots: Sequence[BridgeRobot]) -> None:
        if not robots:
            raise ValueError("the Foxglove bridge needs at least one robot")
        names = [r.name for r in robots]
        if len(set(names)) != len(names):
            raise ValueError(f"robot names must differ: {names}")
        self.params, self.robots = params, tuple(robots)
        self.context = foxglove.Context()
        field = (params.field_min_m, params.field_max_m)
        self.served = [_Served(r, self.context, field) for r in self.robots]
        self.server: Any = None
        rate_hz = float(robots[0].params.controller.rate_hz)
        self._pose = Decimator(params.pose_rate_hz)
        self._signals = Decimator(min(params.signals_rate_hz, rate_hz))
        self._tick_t_s = 0.0
        self._tick_wall_s = 0.0
        self._period_s = 1.0 / rate_hz
        self._states: QueuedPublisher | None = None
        self._events: QueuedPublisher | None = None
        self._frames: QueuedPublisher | None = None
        self._readers: list[_FrameReader] = []
        self._stopping = threading.Event()
        self._ctx: ServiceContext | None = None
        self._unsubscribe: list[Callable[[], None]] = []
        self.skipped = 0  #: messages not built because no client subscribed
        #: the world scene's channel on a field (None in empty space)
        self.world: WorldChannel | None = None

    @property
    def channels(self) -> RobotChannels:
        """The first robot's channels (the only robot's, without a team)."""
        return self.served[0].channels

    @property
    def port(self) -> int:
        """The bound TCP port, once started."""
        return int(self.server.port)

    async def start(self, ctx: ServiceContext) -> None:
        """Start the server, the bridge threads and (if asked) the CAN readers."""
        self._ctx = ctx
        host, port = self.params.address
        label = ", ".join(r.name for r in self.robots)
        try:
            self.server = foxglove.start_server(
                name=f"omnid {label}", host=host, port=port, context=self.context
            )
        except Exception as exc:  # the SDK raises RuntimeError for a taken port
            raise ServiceStartError(
                f"foxglove: cannot listen on {host}:{port} ({exc})\n  fix: another omnid or "
                "Foxglove bridge may hold the port; give this daemon its own "
                "(--foxglove 127.0.0.1:8766 or foxglove.listen in its config)"
            ) from exc
        self._states = QueuedPublisher(self._send_state, self.params.queue_length, "omnid-fg-state")
        self._events = QueuedPublisher(self._send_event, _EVENT_QUEUE_LENGTH, "omnid-fg-events")
        self._subscribe_events(ctx)
        if ctx.world is not None:
            ball_radius = ctx.world.balls[0].radius_m
            self.world = WorldChannel(self.context, world_shape(ctx.world), ball_radius)
        self._tick_t_s, self._tick_wall_s = float(ctx.robots.t_s), time.time()
        if self.params.can_frames:
            self._open_frame_readers()
        level = logging.INFO if is_loopback(host) else logging.WARNING
        log.log(
            level,
            "foxglove: serving %s on ws://%s:%d (open it in Foxglove: Open connection, "
            "Foxglove WebSocket), no authentication",
            label,
            host,
            self.port,
        )

    def _subscribe_events(self, ctx: ServiceContext) -> None:
        """Each robot's node events to its log; a team's daemon events to every robot's log."""
        for k, served in enumerate(self.served):
            handle = ctx.robot(served.robot.index)
            served.bank = handle.bank
            if handle.events is ctx.events:  # one robot: the daemon's sink has everything
                self._unsubscribe.append(ctx.events.subscribe(self._event_to(k)))
            else:
                self._unsubscribe.append(handle.events.subscribe(self._event_to(k)))
        if any(ctx.robot(s.robot.index).events is not ctx.events for s in self.served):
            self._unsubscribe.append(ctx.events.subscribe(self._daemon_event))

    def _open_frame_readers(self) -> None:
        by_channel: dict[str, tuple[BusSpec, list[_Served]]] = {}
        for served in self.served:
            spec = served.robot.spec
            if spec is not None:
                by_channel.setdefault(spec.describe(), (spec, []))[1].append(served)
        for spec, robots in by_channel.values():
            try:
                bus = spec.open()
            except (can.CanError, OSError, ValueError) as exc:
                log.warning(
                    "foxglove: no CAN frame channel: cannot open %s (%s)", spec.describe(), exc
                )
                continue
            self._readers.append(_FrameReader(spec, bus, robots))
        if not self._readers:
            return
        self._frames = QueuedPublisher(
            self._send_frame, self.params.frame_queue_length, "omnid-fg-frames"
        )
        for reader in self._readers:
            reader.thread = threading.Thread(
                target=self._read_bus, args=(reader,), name="omnid-fg-can", daemon=True
            )
            reader.thread.start()

    # loop -----------------------------------------------------------------------------------
    def after_tick(self, t_s: float) -> None:
        """At the pose or signal rate, queue one snapshot per robot (no encoding, no I/O)."""
        self._tick_t_s = t_s
        self._tick_wall_s = time.time()
        pose, signals = self._pose.due(t_s), self._signals.due(t_s)
        if not (pose or signals) or self._states is None or self._ctx is None:
            return
        robots = self._ctx.robots
        snaps = []
        for served in self.served:
            bank, i = served.bank, served.robot.index
            assert bank is not None
            by_node, flags = bank.states(), bank.errors()
            states = [by_node[n].name.lower() for n in (1, 2, 3)]
            snap = take_snapshot(robots, i, states, [flags[n] for n in (1, 2, 3)])
            snaps.append((snap, robots.target_motor_radps[i].tolist()))
        world = self._ctx.world
        ball = world.ball(0) if pose and world is not None and world.balls[0].present else None
        visions = []
        if pose and world is not None and self._ctx.sensors:
            for served in self.served:
                i = served.robot.index
                frame = self._ctx.sensors[i].latest.get("vision")
                visions.append((served.robot.name, frame, world.footprint_m(i)))
        self._states.offer((pose, signals, snaps, (t_s, ball, visions)))

    def _event_to(self, k: int) -> Callable[[object], None]:
        def offer(event: object) -> None:
            if self._events is not None and self._ctx is not None:
                self._events.offer((k, event_record(event, float(self._ctx.robots.t_s))))

        return offer

    def _daemon_event(self, event: object) -> None:
        if isinstance(event, DaemonEvent):  # node events come through each robot's own sink
            for k in range(len(self.served)):
                self._event_to(k)(event)

    # bridge threads -------------------------------------------------------------------------
    def _send_state(self, item: tuple[bool, bool, list[Any], tuple[float, Any, Any]]) -> None:
        pose, signals, snaps, (t_s, ball, visions) = item
        if pose and self.world is not None and self.world.scene.has_sinks():
            self.world.log(t_s, ball, visions)
        for served, (snap, target) in zip(self.served, snaps, strict=True):
            channels = served.channels
            record = to_record(snap)
            if pose and channels.pose.has_sinks() | channels.scene.has_sinks():
                channels.log_pose(record)
            if signals and channels.signals.has_sinks():
                body = motor_to_body(served.robot.params, target).tolist()
                channels.log_signals(record, dict(zip(TWIST_FIELDS, body, strict=True)))
            elif signals:
                self.skipped += 1

    def _send_event(self, item: tuple[int, dict[str, Any]]) -> None:
        k, record = item
        self.served[k].channels.log_event(record)

    def _send_frame(self, item: tuple[_FrameReader, can.Message, float]) -> None:
        reader, msg, t_s = item
        for served in reader.robots:
            if not served.channels.can.has_sinks():
                self.skipped += 1
                continue
            frame = frame_message(from_message(msg), served.robot.protocol, t_s)
            served.channels.log_frame(frame)

    def _read_bus(self, reader: _FrameReader) -> None:
        """CAN reader thread: every frame with its time on the simulation axis (within a tick)."""
        bus, frames = reader.bus, self._frames
        assert frames is not None
        lockstep = self._ctx is not None and self._ctx.lockstep
        while not self._stopping.is_set():
            try:
                msg = bus.recv(_RECV_TIMEOUT_S)
            except (can.CanError, OSError, ValueError) as exc:
                if self._stopping.is_set():
                    return
                log.warning("foxglove: reading the bus failed (%s); retrying", exc)
                self._stopping.wait(0.5)
                continue
            if msg is None:
                continue
            t_s = self._tick_t_s
            if not lockstep:
                t_s += min(max(msg.timestamp - self._tick_wall_s, 0.0), self._period_s)
            frames.offer((reader, msg, t_s))

    # shutdown -------------------------------------------------------------------------------
    async def close(self) -> None:
        """Stop the readers, drain the bridge threads (bounded), stop the server."""
        for unsubscribe in self._unsubscribe:
            unsubscribe()
        self._unsubscribe = []
        self._stopping.set()
        for reader in self._readers:
            if reader.thread is not None:
                reader.thread.join(1.0)
            reader.bus.shutdown()
        for queue in (self._states, self._events, self._frames):
            if queue is not None:
                queue.close(timeout_s=0.5)
        if self.server is not None:
            self.server.stop()
        for served in self.served:
            served.channels.close()
        if self.world is not None:
            self.world.close()
        log.info(
            "foxglove: counters: %s",
            " ".join(f"{k}={v}" for k, v in self.service_counters().items()),
        )

    def service_counters(self) -> dict[str, int]:
        """Messages logged per channel group (all robots), queue drops, messages skipped."""
        out: dict[str, int] = {}
        for served in self.served:
            for key, value in served.channels.counts.items():
                out[key] = out.get(key, 0) + value
        if self.world is not None:
            out["world"] = self.world.count
        for label, queue in (
            ("state", self._states),
            ("event", self._events),
            ("frame", self._frames),
        ):
            if queue is not None:
                out[f"{label}_dropped"] = queue.dropped
        out["skipped"] = self.skipped
        return out
