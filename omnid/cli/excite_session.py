"""The bus side of ``omnid excite``: send the designed commands at a steady rate, record every
frame into a ``candump -L`` log with python-can's ``CanutilsLogWriter``, stop the robot.

Realtime (the default): row k of the manoeuvre goes out at ``start + k * period`` (a row more
than one period late is skipped, so the timing stays that of the design; the last row is always
sent); the log holds the bus's receive timestamps and the send times.

Lockstep (``--lockstep``, against ``omnid run --lockstep``): after each row's commands, one Sync
per feedback period of the row, then wait until every node's Feedback of the last Sync arrived.
The log is stamped in simulated time, start + n feedback periods for the frames answering Sync n,
so that it reads like a realtime recording of the emulator.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Iterable

import can
import numpy as np
from numpy.typing import NDArray

from omnid.cli.bus_options import bus_spec
from omnid.cli.options import config_from_args
from omnid.daemon.busio import is_transient, to_message
from omnid.errors import OperationError, UsageError
from omnid.nodes import FirmwareParams
from omnid.offline.excitation import ExcitationLimits, design
from omnid.protocol import (
    Command,
    CommandAll,
    FrameKind,
    Mode,
    Protocol,
    ProtocolParams,
    Sync,
    load_protocol,
)

_SEND_RETRIES = 20  # a full transmit queue: retry every 1 ms this many times
_RX, _TX = 0, 1  # at one instant, the frames received sort before the ones sent in answer


def syncs_per_command(proto: Protocol, period_s: float, feedback_period_s: float) -> int:
    """Syncs per command period in lockstep; :class:`UsageError` when the period is no whole
    multiple of the feedback period or the protocol maps no Sync or Feedback."""
    ratio = period_s / feedback_period_s
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-6:
        raise UsageError(
            f"--lockstep needs --period-s ({period_s:g} s) to be a whole multiple of "
            f"controller.feedback_period_s ({feedback_period_s:g} s)"
        )
    for kind in (FrameKind.SYNC, FrameKind.FEEDBACK):
        if not proto.supports(kind):
            raise UsageError(f"--lockstep needs the protocol to map {kind.value} frames")
    return count


class Exciter:
    """Sends rows of motor set speeds (rpm) on ``bus`` and records the bus into ``writer``."""

    def __init__(
        self,
        bus: can.BusABC,
        writer: can.io.CanutilsLogWriter,
        proto: Protocol,
        channel: str,
        period_s: float,
        lockstep_feedback_period_s: float | None = None,
        lockstep_timeout_s: float = 10.0,
    ) -> None:
        self.bus, self.writer, self.proto, self.channel = bus, writer, proto, channel
        self.period_s = period_s
        self.per_node = proto.supports(FrameKind.COMMAND)
        kind = FrameKind.COMMAND if self.per_node else FrameKind.COMMAND_ALL
        self.counter_modulus = proto.counter_modulus(kind)
        self.counter = 0
        self.frames_logged = 0
        self.commands_sent = 0
        self.rows_skipped = 0
        self.lockstep = lockstep_feedback_period_s is not None
        self.feedback_period_s = lockstep_feedback_period_s or 0.0
        self.lockstep_timeout_s = lockstep_timeout_s
        self.syncs_per_row = 0
        self.syncs_sent = 0
        self.start_wall_s = time.time()
        self._pending: list[tuple[int, int, int, can.Message]] = []
        self._feedback_seen: dict[int, int] = {}
        if self.lockstep:
            self._setup_lockstep()

    def _setup_lockstep(self) -> None:
        self.syncs_per_row = syncs_per_command(self.proto, self.period_s, self.feedback_period_s)
        self._feedback_seen = {self.proto.frame_id(FrameKind.FEEDBACK, n): 0 for n in (1, 2, 3)}
        self._first_feedback = self.proto.frame_id(FrameKind.FEEDBACK, 1)
        self._sync_modulus = self.proto.counter_modulus(FrameKind.SYNC)

    @property
    def simulated_s(self) -> float:
        """Simulated time advanced by the Syncs sent (lockstep), s."""
        return self.syncs_sent * self.feedback_period_s

    def send_rows(self, rows_rpm: NDArray[np.float64]) -> None:
        """Send each row (3 set speeds, rpm) one period after the previous one."""
        if self.lockstep:
            for row in rows_rpm:
                self._lockstep_row(row)
            return
        start = time.monotonic()
        k, last = 0, len(rows_rpm) - 1
        while k <= last:
            self._receive_until(start + k * self.period_s)
            due = min(int((time.monotonic() - start) / self.period_s), last)
            if due > k:  # more than a period late: keep the design's timing
                self.rows_skipped += due - k
                k = due
            self._send_commands(rows_rpm[k], None)
            k += 1
        self._receive_until(start + (last + 1) * self.period_s)

    def finish(self) -> None:
        """Write what is still pending (lockstep) and flush the log."""
        self._flush_pending()
        self.writer.file.flush()

    # -- commands and Syncs ------------------------------------------------------------

    def _commands(self, rpm: Iterable[float]) -> list[can.Message]:
        speeds = [float(x) for x in rpm]
        counter = self.counter if self.counter_modulus else None
        self.counter = (self.counter + 1) % (self.counter_modulus or 256)
        if self.per_node:
            frames = [
                self.proto.encode(Command(n, speeds[n - 1], int(Mode.SPEED), counter))
                for n in (1, 2, 3)
            ]
        else:
            speeds3 = (speeds[0], speeds[1], speeds[2])
            frames = [self.proto.encode(CommandAll(speeds3, int(Mode.SPEED), counter))]
        return [to_message(f) for f in frames]

    def _send_commands(self, rpm: NDArray[np.float64], stamp_index: int | None) -> None:
        for msg in self._commands(rpm):
            self._send(msg, stamp_index)
            self.commands_sent += 1

    def _send(self, msg: can.Message, stamp_index: int | None) -> None:
        for attempt in range(_SEND_RETRIES + 1):
            try:
                self.bus.send(msg)
                break
            except can.CanError as exc:
                if not is_transient(exc) or attempt == _SEND_RETRIES:
                    raise OperationError(f"cannot send on {self.channel}: {exc}") from exc
                time.sleep(0.001)
        msg.channel, msg.is_rx = self.channel, False
        if stamp_index is None:
            msg.timestamp = time.time()
            self._write(msg)
        else:
            self._pending.append((stamp_index, _TX, len(self._pending), msg))

    def _lockstep_row(self, rpm: NDArray[np.float64]) -> None:
        self._send_commands(rpm, self.syncs_sent)
        for _ in range(self.syncs_per_row):
            counter = self.syncs_sent % self._sync_modulus if self._sync_modulus else None
            self._send(to_message(self.proto.encode(Sync(counter))), self.syncs_sent)
            self.syncs_sent += 1
        deadline = time.monotonic() + self.lockstep_timeout_s
        while min(self._feedback_seen.values()) < self.syncs_sent:
            left = deadline - time.monotonic()
            msg = self.bus.recv(max(left, 0.0)) if left > 0 else None
            if msg is None:
                self._flush_pending()
                raise OperationError(
                    f"no Feedback answered Sync {self.syncs_sent} within "
                    f"{self.lockstep_timeout_s:g} s "
                    f"(feedback frames seen per ID: {self._seen_text()}): is `omnid run "
                    f"--lockstep` running on {self.channel}, with the same "
                    "controller.feedback_period_s and protocol?"
                )
            self._received(msg)
        self._flush_pending()

    def _seen_text(self) -> str:
        return ", ".join(f"{i:03X}: {n}" for i, n in self._feedback_seen.items())

    # -- recording ---------------------------------------------------------------------

    def _receive_until(self, deadline_mono_s: float) -> None:
        while (left := deadline_mono_s - time.monotonic()) > 0:
            msg = self.bus.recv(left)
            if msg is not None:
                self._received(msg)

    def _received(self, msg: can.Message) -> None:
        if msg.channel is None:
            msg.channel = self.channel
        if not self.lockstep:
            self._write(msg)
            return
        if msg.arbitration_id in self._feedback_seen and not msg.is_extended_id:
            self._feedback_seen[msg.arbitration_id] += 1
        stamp_index = self._feedback_seen.get(self._first_feedback, 0)
        self._pending.append((stamp_index, _RX, len(self._pending), msg))

    def _flush_pending(self) -> None:
        pending = sorted(self._pending, key=lambda p: p[:3])
        self._pending.clear()  # first: a Ctrl+C while writing cannot write a frame twice
        for index, _, _, msg in pending:
            msg.timestamp = self.start_wall_s + index * self.feedback_period_s
            self._write(msg)

    def _write(self, msg: can.Message) -> None:
        self.writer.on_message_received(msg)
        self.frames_logged += 1


def excite(args: argparse.Namespace, patterns: list[str], axes: list[str]) -> int:
    """``omnid excite`` after the option checks of :mod:`omnid.cli.excite`."""
    config = config_from_args(args)
    protocol_params = config.build(ProtocolParams)
    if protocol_params.profile != "dbc":
        raise UsageError(
            f"protocol.profile={protocol_params.profile!r}: omnid excite sends the dbc "
            "profile's speed commands only"
        )
    proto = load_protocol(protocol_params)
    firmware = config.build(FirmwareParams)
    limits = ExcitationLimits(
        max_motor_rpm=args.max_motor_rpm,
        max_speed_mps=args.max_speed_mps,
        max_yaw_rate_radps=args.max_yaw_rate_radps,
        duration_s=args.duration_s,
        period_s=args.period_s,
        chirp_start_hz=args.chirp_start_hz,
        chirp_end_hz=args.chirp_end_hz,
    )
    firmware_limit_rpm = firmware.max_target_motor_radps * 60.0 / (2.0 * math.pi)
    if args.max_motor_rpm > firmware_limit_rpm:
        raise UsageError(
            f"--max-motor-rpm {args.max_motor_rpm:g} is above what the controllers accept "
            f"(controller.max_target_motor_radps = {firmware_limit_rpm:.0f} rpm)"
        )
    plan = design(config.robot_params(), limits, patterns, axes)
    stop_rows = np.zeros((max(1, math.ceil(args.stop_s / args.period_s - 1e-9)), 3))
    if args.lockstep:
        syncs_per_command(proto, args.period_s, firmware.feedback_period_s)
    spec = bus_spec(args)
    try:
        bus = spec.open()
    except (can.CanError, OSError, ValueError) as exc:
        raise OperationError(f"cannot open {spec.describe()}: {exc}") from exc
    interrupted = False
    with bus, can.io.CanutilsLogWriter(args.log, channel=spec.channel) as writer:
        exciter = Exciter(
            bus,
            writer,
            proto,
            spec.channel,
            args.period_s,
            firmware.feedback_period_s if args.lockstep else None,
            args.lockstep_timeout_s,
        )
        try:
            try:
                exciter.send_rows(plan.motor_rpm)
            except KeyboardInterrupt:
                interrupted = True
            exciter.send_rows(stop_rows)  # zero speed: the robot stops
        finally:
            exciter.finish()
    _summary(exciter, args, plan.duration_s, interrupted)
    if interrupted:
        raise KeyboardInterrupt
    return 0


def _summary(exciter: Exciter, args: argparse.Namespace, planned_s: float, cut: bool) -> None:
    sim = f", {exciter.simulated_s:.2f} s simulated" if exciter.lockstep else ""
    late = f", {exciter.rows_skipped} late rows skipped" if exciter.rows_skipped else ""
    what = "interrupted, robot stopped" if cut else f"{planned_s:.2f} s manoeuvre done"
    print(
        f"omnid excite: {what}: {exciter.commands_sent} commands{sim}{late}; "
        f"{exciter.frames_logged} frames in {args.log}",
        file=sys.stdout,
    )
