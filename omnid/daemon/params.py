"""The ``bus`` and ``daemon`` config sections: which python-can bus, and how the daemon runs."""

from __future__ import annotations

import re
from dataclasses import dataclass

from omnid.schema import ParameterError, check_fields, param

_SPLIT = re.compile(r"[\s,]+")


def parse_bus_value(text: str) -> object:
    """A ``--bus-arg`` value as python-can wants it: bool, None, int (also 0x..), float or str."""
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("none", "null"):
        return None
    for conv in (lambda s: int(s, 0), float):
        try:
            return conv(text.strip())
        except ValueError:
            pass
    return text


def parse_bus_args(items: list[str] | tuple[str, ...], key: str = "bus.args") -> dict[str, object]:
    """``["bitrate=500000", "fd=true"]`` -> ``{"bitrate": 500000, "fd": True}``.

    Raises :class:`ParameterError` naming ``key`` for an item without ``=`` or with an empty name.
    """
    out: dict[str, object] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not name.strip().isidentifier():
            raise ParameterError(key, item, "key=value with a Python identifier as key")
        out[name.strip()] = parse_bus_value(value)
    return out


@dataclass(frozen=True)
class BusParams:
    """The python-can bus the daemon attaches to."""

    interface: str = param(
        "socketcan", unit="-", doc="python-can interface: socketcan, virtual, udp_multicast, ..."
    )
    channel: str = param("vcan0", unit="-", doc="python-can channel, e.g. vcan0")
    args: str = param(
        "",
        unit="-",
        doc="extra python-can bus arguments, key=value items separated by spaces or commas",
    )

    @property
    def kwargs(self) -> dict[str, object]:
        """The extra bus arguments, values parsed (``bitrate=500000`` -> int)."""
        return parse_bus_args([s for s in _SPLIT.split(self.args) if s])

    def validate(self) -> None:
        """Check field types and that ``args`` parses."""
        check_fields(self, "bus")
        if not self.interface.strip():
            raise ParameterError("bus.interface", self.interface, "a python-can interface name")
        _ = self.kwargs


@dataclass(frozen=True)
class DaemonParams:
    """Clock mode, queue bounds, retry and re-attach policy of ``omnid run``."""

    time_scale: float = param(
        1.0,
        unit="-",
        gt=0.0,
        le=100.0,
        doc="simulated seconds per wall-clock second (0.1 = slow motion for loaded CI)",
    )
    lockstep: bool = param(
        False, unit="-", doc="advance time only on received Sync frames, one feedback period each"
    )
    rx_queue_frames: int = param(
        4096,
        unit="frames",
        ge=16,
        le=1_000_000,
        doc="bound of the receive buffer; frames beyond it are dropped and counted",
    )
    fast_path: bool = param(
        True,
        unit="-",
        doc="on a virtual bus, put sent frames on the channel's queues directly (python-can's "
        "send copies each frame per receiver with deepcopy); false: python-can's send",
    )
    rx_batch_frames: int = param(
        256, unit="frames", ge=1, le=100_000, doc="frames handled per loop wake-up at most"
    )
    tx_queue_frames: int = param(
        1024,
        unit="frames",
        ge=16,
        le=1_000_000,
        doc="bound of the transmit backlog while sends are retried; overflow is dropped",
    )
    tx_retries: int = param(
        8,
        unit="-",
        ge=0,
        le=1000,
        doc="retries of a frame on ENOBUFS / transmit buffer full before it is dropped",
    )
    tx_backoff_initial_s: float = param(
        1e-4, unit="s", gt=0.0, le=1.0, doc="first retry delay; doubles per retry"
    )
    tx_backoff_max_s: float = param(0.005, unit="s", gt=0.0, le=10.0, doc="largest retry delay")
    reattach_initial_s: float = param(
        0.1, unit="s", gt=0.0, le=60.0, doc="first re-attach attempt after the bus went away"
    )
    reattach_max_s: float = param(
        2.0, unit="s", gt=0.0, le=600.0, doc="largest delay between re-attach attempts"
    )
    max_catchup_ticks: int = param(
        5,
        unit="ticks",
        ge=0,
        le=1000,
        doc="after an overrun, physics ticks run at once to keep up; beyond, time slips",
    )
    status_interval_s: float = param(
        1.0, unit="s", gt=0.0, le=3600.0, doc="period of sd_notify STATUS lines and debug stats"
    )
    overrun_log_interval_s: float = param(
        10.0, unit="s", gt=0.0, le=3600.0, doc="at most one overrun summary per this interval"
    )
    jitter_window: int = param(
        4096,
        unit="samples",
        ge=16,
        le=1_000_000,
        doc="recent feedback periods kept for the jitter percentiles",
    )
    shutdown_timeout_s: float = param(
        0.8, unit="s", gt=0.0, le=60.0, doc="bound of the graceful teardown"
    )
    precise_timer: bool = param(
        True,
        unit="-",
        doc="use a select() event loop with microsecond timeouts and 1 us timer slack",
    )
    rt_priority: int = param(
        0,
        unit="-",
        ge=0,
        le=99,
        doc="SCHED_FIFO priority of the control thread (needs CAP_SYS_NICE); 0 = normal",
    )
    fault_seed: int = param(0, unit="-", ge=0, doc="seed of the frame-drop fault injection RNG")

    def validate(self) -> None:
        """Check ranges and that the backoff bounds are ordered."""
        check_fields(self, "daemon")
        if self.tx_backoff_max_s < self.tx_backoff_initial_s:
            raise ParameterError(
                "daemon.tx_backoff_max_s",
                self.tx_backoff_max_s,
                f">= daemon.tx_backoff_initial_s ({self.tx_backoff_initial_s:g})",
            )
        if self.reattach_max_s < self.reattach_initial_s:
            raise ParameterError(
                "daemon.reattach_max_s",
                self.reattach_max_s,
                f">= daemon.reattach_initial_s ({self.reattach_initial_s:g})",
            )
