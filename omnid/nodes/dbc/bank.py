"""The three emulated nodes of one robot behind one ``(frame, time) -> frames`` interface."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from omnid.nodes.bank_base import BankBase
from omnid.nodes.dbc.node import DEFAULT_COUNTER_MODULUS, EPS_S, Node
from omnid.nodes.dbc.state import NodeState
from omnid.nodes.drive_view import WHEELS, DriveView
from omnid.nodes.firmware_params import FirmwareParams
from omnid.protocol.frames import (
    CanFrame,
    Command,
    CommandAll,
    ErrorCode,
    Feedback,
    FrameKind,
    Heartbeat,
    Op,
    Rejected,
    RejectReason,
    Request,
    Response,
    Status,
    Sync,
)
from omnid.schema import ParameterError

if TYPE_CHECKING:
    from omnid.physics.params import ControllerParams
    from omnid.protocol.codec import Protocol

NODE_NUMBERS = tuple(range(1, WHEELS + 1))
#: Frames a node sends.
NodeFrame = Feedback | Status | Heartbeat | Response


class NodeBank(BankBase[Node]):
    """Nodes 1..3 of one robot: route frames in, produce frames out, count bad input.

    ``handle`` and ``on_tick`` never raise on any frame; refused input is counted by reason
    in :attr:`counters` and latches the bad-frame flag of the addressed node.
    """

    def __init__(
        self,
        protocol: Protocol,
        view: DriveView,
        firmware_params: FirmwareParams,
        controller_params: ControllerParams,
        *,
        max_events: int = 1024,
    ) -> None:
        _check_rates(firmware_params, controller_params)
        super().__init__(view, max_events)
        self.protocol = protocol
        self.nodes = {
            n: Node(n, view, firmware_params, controller_params, self._log.emit)
            for n in NODE_NUMBERS
        }
        self._node_list = tuple(self.nodes.values())
        self._supports = {k: bool(protocol.supports(k)) for k in FrameKind}
        # plain bools for the per-tick path (an Enum dict key hashes in Python)
        self._tx_feedback = self._supports[FrameKind.FEEDBACK]
        self._tx_status = self._supports[FrameKind.STATUS]
        self._tx_heartbeat = self._supports[FrameKind.HEARTBEAT]
        self._modulus = {
            kind: protocol.counter_modulus(kind) or DEFAULT_COUNTER_MODULUS
            for kind in (FrameKind.COMMAND, FrameKind.COMMAND_ALL)
        }

    def states(self) -> dict[int, NodeState]:
        """Current state of each node."""
        return {n: node.state for n, node in self.nodes.items()}

    def errors(self) -> dict[int, int]:
        """Current Status ``Errors`` byte of each node."""
        return {n: node.errors() for n, node in self.nodes.items()}

    # output -------------------------------------------------------------------------------
    def _encode(self, frames: Sequence[NodeFrame], out: list[CanFrame], counter: str) -> None:
        if not frames:
            return
        encode = self.protocol.encode
        sent = 0
        for typed in frames:
            try:
                out.append(encode(typed))
                sent += 1
            except ValueError as exc:  # a value the protocol cannot carry: count, never raise
                self._counts["encode_errors"] += 1
                self._log.emit(self.now_s, typed.node, "flag", f"encode: {exc}")
        self._counts[counter] += sent

    def boot(self, t_s: float) -> list[CanFrame]:
        """Boot all nodes: one heartbeat with state BOOT each, then DISABLED."""
        self.now_s = t_s
        out: list[CanFrame] = []
        if self._supports[FrameKind.HEARTBEAT]:
            beats = [Heartbeat(n, int(NodeState.BOOT)) for n in self.nodes]
            self._encode(beats, out, "tx_heartbeat")
        for node in self.nodes.values():
            node.boot(t_s)
        self.booted = True
        return out

    def on_tick(self, t_s: float) -> list[CanFrame]:
        """Supervise (timeouts, faults) and return the periodic frames due at ``t_s``."""
        if not self.booted:
            return []
        self.now_s = t_s
        nodes = self._node_list
        view = self.view
        temps, limit_c = view.temperatures_c(), view.temperature_limit_c()
        for node in nodes:
            happened = node.check(t_s, temps[node.wheel], limit_c)
            if happened is not None:
                self._counts[happened] += 1
        out: list[CanFrame] = []
        t_due = t_s + EPS_S  # a deadline's next_s within this is due (the cheap pre-check)
        if self._tx_feedback:
            due = [n for n in nodes if t_due >= n.feedback_due.next_s and n.feedback_due.due(t_s)]
            if due:
                counts, speeds, currents = view.feedback_rows()
                self._encode(
                    [n.feedback(counts[n.wheel], speeds[n.wheel], currents[n.wheel]) for n in due],
                    out,
                    "tx_feedback",
                )
        if self._tx_status:
            due = [n for n in nodes if t_due >= n.status_due.next_s and n.status_due.due(t_s)]
            if due:
                self._encode([self._status(n) for n in due], out, "tx_status")
        if self._tx_heartbeat:
            due = [n for n in nodes if t_due >= n.heartbeat_due.next_s and n.heartbeat_due.due(t_s)]
            if due:
                self._encode([Heartbeat(n.number, int(n.state)) for n in due], out, "tx_heartbeat")
        return out

    def _status(self, node: Node) -> Status:
        w, view = node.wheel, self.view
        return Status(
            node.number,
            int(node.state),
            node.errors(),
            view.voltage_v(w),
            view.supply_voltage_v(),
            view.temperature_c(w),
            node.last_counter if node.last_counter is not None else 0,
        )

    # input --------------------------------------------------------------------------------
    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        """Process one received frame; returns the frames to send in answer (maybe none)."""
        self._counts["rx"] += 1
        if not self.booted:
            self._counts["rx_before_boot"] += 1
            return []
        self.now_s = t_s
        try:
            decoded = self.protocol.decode(frame)
        except Exception:  # the codec promises not to raise; never let a frame crash us
            self._counts["decode_errors"] += 1
            return []
        if isinstance(decoded, Command):
            self._command(
                decoded.node,
                t_s,
                decoded.target_motor_rpm,
                decoded.mode,
                decoded.counter,
                self._modulus[FrameKind.COMMAND],
            )
        elif isinstance(decoded, CommandAll):
            self._counts["rx_command_all"] += 1
            modulus = self._modulus[FrameKind.COMMAND_ALL]
            for n, rpm in zip(NODE_NUMBERS, decoded.target_motor_rpm, strict=True):
                self._command(
                    n, t_s, rpm, decoded.mode, decoded.counter, modulus, "rx_command_all_node"
                )
        elif isinstance(decoded, Request):
            return self._request(decoded, t_s)
        elif isinstance(decoded, Rejected):
            return self._rejected(decoded, t_s)
        elif isinstance(decoded, Sync):
            self._counts["rx_sync"] += 1
        else:  # a node -> host frame from someone else on the bus
            self._counts["rx_node_to_host"] += 1
        return []

    def _command(
        self,
        n: int,
        t_s: float,
        rpm: float,
        mode: int,
        counter: int | None,
        modulus: int,
        counter_name: str = "rx_command",
    ) -> None:
        node = self.nodes.get(n)
        if node is None:
            self._counts["no_such_node"] += 1
            return
        self._counts[counter_name] += 1
        outcome = node.command(t_s, rpm, mode, counter, modulus)
        if outcome is not None:
            self._counts[outcome] += 1

    def _request(self, req: Request, t_s: float) -> list[CanFrame]:
        node = self.nodes.get(req.node)
        if node is None:
            self._counts["no_such_node"] += 1
            return []
        self._counts["rx_request"] += 1
        op, code, value = node.request(t_s, req.op, req.index, req.value)
        if code != ErrorCode.OK:
            self._counts[f"request_{ErrorCode(code).name.lower()}"] += 1
        return self._response(Response(req.node, op, req.index, code, value))

    def _response(self, response: Response) -> list[CanFrame]:
        out: list[CanFrame] = []
        if self._supports[FrameKind.RESPONSE]:
            self._encode([response], out, "tx_response")
        return out

    def _rejected(self, rej: Rejected, t_s: float) -> list[CanFrame]:
        reason = rej.reason
        if reason is RejectReason.UNKNOWN_ID:
            self._counts["foreign"] += 1
            return []
        if reason is RejectReason.FD_FRAME:
            self._counts["fd_ignored"] += 1
            return []
        self._counts[f"rejected_{reason.value}"] += 1
        if rej.node in self.nodes:
            targets = [self.nodes[rej.node]]
        elif rej.kind is FrameKind.COMMAND_ALL:
            targets = list(self.nodes.values())
        else:
            targets = []
        label = rej.kind.value if rej.kind is not None else "frame"
        for node in targets:
            node.flag_bad(t_s, f"{label}: {reason.value}")
        if rej.kind is FrameKind.REQUEST and targets:
            code = {
                RejectReason.WRONG_DLC: ErrorCode.BAD_LENGTH,
                RejectReason.OUT_OF_RANGE: ErrorCode.OUT_OF_RANGE,
            }.get(reason)
            if code is not None:  # index unknown: the frame did not decode
                self._counts[f"request_{code.name.lower()}"] += 1
                return self._response(Response(targets[0].number, int(Op.ERROR), 0, int(code), 0.0))
        return []


def _check_rates(firmware: FirmwareParams, controller: ControllerParams) -> None:
    """The firmware runs once per controller period: no frame can be faster than that."""
    rate_hz = controller.rate_hz
    if firmware.feedback_period_s * rate_hz < 1.0 - 1e-9:
        raise ParameterError(
            "controller.feedback_period_s",
            firmware.feedback_period_s,
            f">= the controller period 1 / controller.rate_hz = {1 / rate_hz:g} s",
        )
