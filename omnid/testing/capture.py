"""Recording the frames on the bus during a test, decoded with the emulator's protocol.

A :class:`Capture` reads its own bus on the emulator's channel (it sees the emulator's frames,
the software's frames and the lockstep Sync frames) and stamps every frame with simulation
time. In lockstep, while a capture is open, ``advance`` sends one Sync at a time and reads the
capture before and after it: the software's frames get the time they were sent at, a Sync the
time it advanced from, the emulator's frames the time the Sync advanced to. In real time the
stamp comes from the frame's wall timestamp and the time scale. Frames are read when the
capture is asked and around every Sync; nothing runs in the background.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import can

from omnid.protocol import KIND_OF, CanFrame, FrameKind, Protocol, Rejected

if TYPE_CHECKING:
    from omnid.testing.emulator import Emulator

#: what a kind argument may be: a FrameKind or its value ("feedback", "status", ...)
KindLike = FrameKind | str


@dataclass(frozen=True, slots=True)
class CapturedFrame:
    """One frame seen on the bus, at simulation time ``t_s``, and what it decodes to."""

    t_s: float
    frame: CanFrame
    decoded: Any  #: a typed frame (``Feedback``, ``Status``, ...) or ``Rejected``
    kind: FrameKind | None  #: None for frames the protocol does not know (``Rejected``)

    @property
    def node(self) -> int | None:
        """The node the frame is from or for (None for Sync, CommandAll, foreign frames)."""
        node = getattr(self.decoded, "node", None)
        return node if isinstance(node, int) else None

    @property
    def fields(self) -> dict[str, Any]:
        """The decoded signal values by field name (``{"node": 1, "encoder_count": ...}``)."""
        if isinstance(self.decoded, Rejected) or not dataclasses.is_dataclass(self.decoded):
            return {}
        return {f.name: getattr(self.decoded, f.name) for f in dataclasses.fields(self.decoded)}

    def __getattr__(self, name: str) -> Any:
        """A decoded field as an attribute: ``frame.encoder_count``, ``frame.state``."""
        try:
            return getattr(object.__getattribute__(self, "decoded"), name)
        except AttributeError:
            raise AttributeError(f"{self.kind} frame has no field {name!r}") from None


def as_kind(kind: KindLike) -> FrameKind:
    """``"feedback"`` or ``FrameKind.FEEDBACK`` -> ``FrameKind.FEEDBACK``."""
    return kind if isinstance(kind, FrameKind) else FrameKind(kind.lower())


def decode_message(protocol: Protocol, msg: can.Message, t_s: float) -> CapturedFrame:
    """A received python-can message as a :class:`CapturedFrame`."""
    frame = CanFrame(
        msg.arbitration_id,
        bytes(msg.data),
        bool(msg.is_extended_id),
        bool(msg.is_remote_frame),
        bool(msg.is_error_frame),
        bool(msg.is_fd),
    )
    decoded = protocol.decode(frame)
    kind = None if isinstance(decoded, Rejected) else KIND_OF[type(decoded)]
    return CapturedFrame(t_s, frame, decoded, kind)


class Capture:
    """Frames on the bus between ``__enter__`` and ``__exit__`` (also readable inside)."""

    def __init__(self, emulator: Emulator) -> None:
        self._emu = emulator
        self._bus: can.BusABC | None = None
        self._frames: list[CapturedFrame] = []
        self._t0_s = 0.0
        self._wall0_s = 0.0
        self._sync_key: tuple[int, bool] | None = None

    def __enter__(self) -> Capture:
        emu = self._emu
        self._bus = can.Bus(**emu.bus_kwargs)
        self._t0_s = emu.time_s
        sync = emu.sync_frame
        self._sync_key = (sync.can_id, sync.is_extended) if sync is not None else None
        self._wall0_s = time.time()
        emu._captures.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Read what is left and release the bus (idempotent)."""
        if self._bus is None:
            return
        self.drain(settle_s=self._emu.settle_s)
        self._bus.shutdown()
        self._bus = None
        if self in self._emu._captures:
            self._emu._captures.remove(self)

    def drain(
        self, t_s: float | None = None, sync_t_s: float | None = None, settle_s: float = 0.0
    ) -> None:
        """Move the frames waiting on the capture's bus into the record.

        Lockstep: stamp them ``t_s`` (default: the emulator's time now), Syncs ``sync_t_s``.
        With ``settle_s``, read until no frame came for that long (frames still on their
        way, e.g. over TCP).
        """
        bus = self._bus
        if bus is None:
            return
        emu = self._emu
        stamp = emu.time_s if t_s is None else t_s
        sync_stamp = stamp if sync_t_s is None else sync_t_s
        while True:
            msg = bus.recv(timeout=settle_s)
            if msg is None:
                return
            if not emu.lockstep:
                at = self._t0_s + (msg.timestamp - self._wall0_s) * emu.time_scale
            elif (msg.arbitration_id, bool(msg.is_extended_id)) == self._sync_key:
                at = sync_stamp
            else:
                at = stamp
            self._frames.append(decode_message(emu.protocol, msg, round(at, 9)))

    # -- reading ----------------------------------------------------------------------------

    def __iter__(self) -> Iterator[CapturedFrame]:
        return iter(self.frames())

    def __len__(self) -> int:
        return len(self.frames())

    def frames(
        self,
        kind: KindLike | None = None,
        node: int | None = None,
        after_s: float | None = None,
        before_s: float | None = None,
        where: Callable[[CapturedFrame], bool] | None = None,
    ) -> list[CapturedFrame]:
        """The frames seen, oldest first, filtered by kind, node and simulation time
        (``after_s`` inclusive, ``before_s`` exclusive) and an optional predicate."""
        self.drain(settle_s=self._emu.settle_s)
        want = as_kind(kind) if kind is not None else None
        return [
            f
            for f in self._frames
            if (want is None or f.kind is want)
            and (node is None or f.node == node)
            and (after_s is None or f.t_s >= after_s - 1e-9)
            and (before_s is None or f.t_s < before_s - 1e-9)
            and (where is None or where(f))
        ]

    def first(
        self,
        kind: KindLike,
        node: int | None = None,
        after_s: float | None = None,
        where: Callable[[CapturedFrame], bool] | None = None,
    ) -> CapturedFrame:
        """The first matching frame; AssertionError naming what was seen when there is none."""
        found = self.frames(kind, node, after_s, where=where)
        if not found:
            seen = self.frames(kind, node)
            raise AssertionError(
                f"no {as_kind(kind).value} frame"
                + (f" of node {node}" if node is not None else "")
                + (f" at or after t = {after_s:.4f} s" if after_s is not None else "")
                + (" matching the predicate" if where is not None else "")
                + f"; {len(seen)} of that kind/node seen in all"
                + (f", the last at t = {seen[-1].t_s:.4f} s: {seen[-1].decoded}" if seen else "")
            )
        return found[0]

    def count(self, kind: KindLike | None = None, node: int | None = None, **kw: Any) -> int:
        """How many matching frames were seen (same filters as :meth:`frames`)."""
        return len(self.frames(kind, node, **kw))

    def rate_hz(
        self,
        kind: KindLike,
        node: int | None = None,
        after_s: float | None = None,
        before_s: float | None = None,
    ) -> float:
        """Frames per simulated second of a kind/node over [after_s, before_s)."""
        found = self.frames(kind, node, after_s, before_s)
        if len(found) < 2:
            return 0.0
        start = found[0].t_s if after_s is None else after_s
        end = found[-1].t_s if before_s is None else before_s
        span = end - start
        # open interval at the end when before_s is not given: count intervals, not frames
        n = len(found) if before_s is not None and after_s is not None else len(found) - 1
        return n / span if span > 0 else 0.0
