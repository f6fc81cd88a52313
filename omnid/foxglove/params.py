"""The ``foxglove`` config section: where the live server listens, rates, the field outline."""

from __future__ import annotations

from dataclasses import dataclass

from omnid.listen_address import parse_host_port
from omnid.schema import ParameterError, check_fields, param

#: Foxglove's usual WebSocket port, used when ``listen`` names only a host
DEFAULT_PORT = 8765
DEFAULT_LISTEN = f"127.0.0.1:{DEFAULT_PORT}"


def parse_foxglove_listen(text: str) -> tuple[str, int]:
    """``"127.0.0.1:8765"``, ``"0.0.0.0"``, ``":0"`` -> (host, port); empty host is loopback.

    >>> parse_foxglove_listen("localhost"), parse_foxglove_listen(":0")
    (('localhost', 8765), ('127.0.0.1', 0))
    """
    return parse_host_port(text.strip() or DEFAULT_LISTEN, "foxglove.listen", DEFAULT_PORT)


@dataclass(frozen=True)
class FoxgloveParams:
    """The Foxglove bridge of ``omnid run`` (off unless ``listen`` is set) and its channels."""

    listen: str = param(
        "",
        unit="-",
        doc="HOST[:PORT] of the Foxglove WebSocket server (port 8765 by default); empty = off; "
        "use a non-loopback address only on a trusted network (no authentication)",
    )
    pose_rate_hz: float = param(
        50.0, unit="Hz", gt=0.0, le=1000.0, doc="pose, transform and scene messages per second"
    )
    signals_rate_hz: float = param(
        100.0,
        unit="Hz",
        gt=0.0,
        le=100_000.0,
        doc="numeric-signal messages per second (decimated from the controller rate, at most it)",
    )
    can_frames: bool = param(
        False,
        unit="-",
        doc="also serve the raw CAN frames (a second bus on the daemon's channel; each frame is "
        "decoded in Python on a thread, which costs the loop some jitter at 3000+ frames/s)",
    )
    queue_length: int = param(
        64, unit="-", ge=1, le=100_000, doc="drop-oldest items between the loop and the bridge"
    )
    frame_queue_length: int = param(
        4096, unit="frames", ge=16, le=1_000_000, doc="drop-oldest CAN frames held for the bridge"
    )
    field_min_m: tuple[float, float] = param(
        (-1.0, -4.0), unit="m", length=2, doc="field outline: lower-left corner (x, y)"
    )
    field_max_m: tuple[float, float] = param(
        (11.0, 4.0), unit="m", length=2, doc="field outline: upper-right corner (x, y)"
    )

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) to bind."""
        return parse_foxglove_listen(self.listen)

    def validate(self) -> None:
        """Field checks; ``listen`` parses; the field outline has a positive area."""
        check_fields(self, "foxglove")
        if self.listen:
            parse_foxglove_listen(self.listen)
        if not all(lo < hi for lo, hi in zip(self.field_min_m, self.field_max_m, strict=True)):
            raise ParameterError(
                "foxglove.field_max_m", self.field_max_m, f"> field_min_m {self.field_min_m}"
            )
