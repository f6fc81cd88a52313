"""The Foxglove bridge of ``omnid run --foxglove``, a daemon :class:`~omnid.daemon.service.Service`.

On the loop, ``after_tick`` only decides whether a pose or signal instant is due and, if so,
copies a snapshot into a bounded drop-oldest queue (like the zenoh publisher). A thread turns
snapshots and events into Foxglove messages and logs them; the SDK's server (its own threads)
sends them to the clients. Raw CAN frames come from a second bus on the daemon's channel, read
by another thread, so the tick path never sees them.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING, Any

import can
import foxglove

from omnid.daemon.busio import BusSpec, from_message
from omnid.daemon.service import ServiceContext, ServiceStartError
from omnid.foxglove.can_frames import frame_message
from omnid.foxglove.channels import RobotChannels, robot_shape
from omnid.foxglove.params import FoxgloveParams
from omnid.foxglove.signals import Decimator
from omnid.physics import motor_to_body
from omnid.protocol import Protocol
from omnid.socketcand.params import is_loopback
from omnid.telemetry.events import event_record
from omnid.telemetry.publisher import QueuedPublisher
from omnid.telemetry.record import TWIST_FIELDS, StateSnapshot, take_snapshot, to_record

if TYPE_CHECKING:
    from omnid.physics import RobotParams

log = logging.getLogger("omnid.foxglove")
_EVENT_QUEUE_LENGTH = 1024
_RECV_TIMEOUT_S = 0.1


class FoxgloveService:
    """Serves robot ``index`` of the daemon to Foxglove clients at ``params.listen``.

    ``spec`` is the daemon's bus, opened a second time for the raw frames (None: no frames);
    ``protocol`` decodes them (None: raw frames only).
    """

    name = "foxglove"

    def __init__(
        self,
        params: FoxgloveParams,
        robot: str,
        robot_params: RobotParams,
        spec: BusSpec | None = None,
        protocol: Protocol | None = None,
        index: int = 0,
    ) -> None:
        self.params, self.robot, self.robot_params = params, robot, robot_params
        self.spec, self.protocol, self.index = spec, protocol, index
        self.context = foxglove.Context()
        field = (params.field_min_m, params.field_max_m)
        self.channels = RobotChannels(self.context, robot, robot_shape(robot_params), field)
        self.server: Any = None
        self._pose = Decimator(params.pose_rate_hz)
        self._signals = Decimator(min(params.signals_rate_hz, robot_params.controller.rate_hz))
        self._tick_t_s = 0.0
        self._tick_wall_s = 0.0
        self._period_s = 1.0 / robot_params.controller.rate_hz
        self._states: QueuedPublisher | None = None
        self._events: QueuedPublisher | None = None
        self._frames: QueuedPublisher | None = None
        self._bus: can.BusABC | None = None
        self._reader: threading.Thread | None = None
        self._stopping = threading.Event()
        self._ctx: ServiceContext | None = None
        self._unsubscribe: Any = None
        self.skipped = 0  #: messages not built because no client subscribed

    @property
    def port(self) -> int:
        """The bound TCP port, once started."""
        return int(self.server.port)

    async def start(self, ctx: ServiceContext) -> None:
        """Start the server, the bridge threads and (if asked) the CAN reader."""
        self._ctx = ctx
        host, port = self.params.address
        try:
            self.server = foxglove.start_server(
                name=f"omnid {self.robot}", host=host, port=port, context=self.context
            )
        except Exception as exc:  # the SDK raises RuntimeError for a taken port
            raise ServiceStartError(
                f"foxglove: cannot listen on {host}:{port} ({exc})\n  fix: another omnid or "
                "Foxglove bridge may hold the port; give this daemon its own "
                "(--foxglove 127.0.0.1:8766 or foxglove.listen in its config)"
            ) from exc
        self._states = QueuedPublisher(self._send_state, self.params.queue_length, "omnid-fg-state")
        self._events = QueuedPublisher(self._send_event, _EVENT_QUEUE_LENGTH, "omnid-fg-events")
        self._unsubscribe = ctx.events.subscribe(self._on_event)
        self._tick_t_s, self._tick_wall_s = float(ctx.robots.t_s), time.time()
        if self.params.can_frames and self.spec is not None:
            self._open_frame_reader(self.spec)
        level = logging.INFO if is_loopback(host) else logging.WARNING
        log.log(
            level,
            "foxglove: serving %s on ws://%s:%d (open it in Foxglove: Open connection, "
            "Foxglove WebSocket), no authentication",
            self.robot,
            host,
            self.port,
        )

    def _open_frame_reader(self, spec: BusSpec) -> None:
        try:
            self._bus = spec.open()
        except (can.CanError, OSError, ValueError) as exc:
            log.warning("foxglove: no CAN frame channel: cannot open %s (%s)", spec.describe(), exc)
            return
        self._frames = QueuedPublisher(
            self._send_frame, self.params.frame_queue_length, "omnid-fg-frames"
        )
        self._reader = threading.Thread(target=self._read_bus, name="omnid-fg-can", daemon=True)
        self._reader.start()

    # loop -----------------------------------------------------------------------------------
    def after_tick(self, t_s: float) -> None:
        """At the pose or signal rate, queue one snapshot (no encoding, no I/O here)."""
        self._tick_t_s = t_s
        self._tick_wall_s = time.time()
        pose, signals = self._pose.due(t_s), self._signals.due(t_s)
        if not (pose or signals) or self._states is None or self._ctx is None:
            return
        ctx, i = self._ctx, self.index
        by_node, flags = ctx.bank.states(), ctx.bank.errors()
        states = [by_node[n].name.lower() for n in (1, 2, 3)]
        snap = take_snapshot(ctx.robots, i, states, [flags[n] for n in (1, 2, 3)])
        target = ctx.robots.target_motor_radps[i].tolist()
        self._states.offer((pose, signals, snap, target))

    def _on_event(self, event: object) -> None:
        if self._events is not None and self._ctx is not None:
            self._events.offer(event_record(event, float(self._ctx.robots.t_s)))

    # bridge threads -------------------------------------------------------------------------
    def _send_state(self, item: tuple[bool, bool, StateSnapshot, list[float]]) -> None:
        pose, signals, snap, target = item
        record = to_record(snap)
        if pose and self.channels.pose.has_sinks() | self.channels.scene.has_sinks():
            self.channels.log_pose(record)
        if signals and self.channels.signals.has_sinks():
            body = motor_to_body(self.robot_params, target).tolist()
            self.channels.log_signals(record, dict(zip(TWIST_FIELDS, body, strict=True)))
        elif signals:
            self.skipped += 1

    def _send_event(self, record: dict[str, Any]) -> None:
        self.channels.log_event(record)

    def _send_frame(self, item: tuple[can.Message, float]) -> None:
        if not self.channels.can.has_sinks():
            self.skipped += 1
            return
        msg, t_s = item
        self.channels.log_frame(frame_message(from_message(msg), self.protocol, t_s))

    def _read_bus(self) -> None:
        """CAN reader thread: every frame with its time on the simulation axis (within a tick)."""
        bus, frames = self._bus, self._frames
        assert bus is not None and frames is not None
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
            frames.offer((msg, t_s))

    # shutdown -------------------------------------------------------------------------------
    async def close(self) -> None:
        """Stop the reader, drain the bridge threads (bounded), stop the server."""
        if self._unsubscribe is not None:
            self._unsubscribe()
        self._stopping.set()
        if self._reader is not None:
            self._reader.join(1.0)
        if self._bus is not None:
            self._bus.shutdown()
        for queue in (self._states, self._events, self._frames):
            if queue is not None:
                queue.close(timeout_s=0.5)
        if self.server is not None:
            self.server.stop()
        self.channels.close()
        log.info("foxglove: counters: %s", " ".join(f"{k}={v}" for k, v in self.counters().items()))

    def counters(self) -> dict[str, int]:
        """Messages logged per channel group, queue drops, messages skipped without a client."""
        out = dict(self.channels.counts)
        for label, queue in (
            ("state", self._states),
            ("event", self._events),
            ("frame", self._frames),
        ):
            if queue is not None:
                out[f"{label}_dropped"] = queue.dropped
        out["skipped"] = self.skipped
        return out
