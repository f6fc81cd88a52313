"""The daemon's two lines of text: the start line (bus, nodes, protocol, rates) and the status
line (sd_notify STATUS= and the debug log), built from the slots and counter snapshots."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omnid.daemon.robot_slot import RobotSlot


def start_line(
    slots: Sequence[RobotSlot], buses: Sequence[str], named: bool, rate_hz: float, mode: str
) -> str:
    """``omnid run: bus virtual:vcan0, nodes 1,2,3, protocol omnid.dbc, ...``; ``buses`` is
    each slot's bus description, ``mode`` the clock (lockstep or realtime)."""
    if named:
        robots = "; ".join(
            f"{s.name} on {bus}: {s.drive.nodes_text()}, {s.setup.drive.description}"
            for s, bus in zip(slots, buses, strict=True)
        )
        return (
            f"omnid run: team of {len(slots)} robot(s): {robots}; controller {rate_hz:g} Hz, {mode}"
        )
    return f"omnid run: bus {buses[0]}, {slots[0].drive.start_text(rate_hz)}, {mode}"


def status_line(last: dict[str, float], now: dict[str, float], dt_s: float, bus_up: bool) -> str:
    """``t 12.0 s, tick 1000/s, rx 10/s, tx 3300/s, jitter p99 40 us, ...`` from two snapshots
    ``dt_s`` apart.

    >>> now = {"sim_time_s": 2.0, "ticks": 2000, "rx_frames": 20, "tx_frames": 6600}
    >>> status_line({}, now, 2.0, True)
    't 2.0 s, tick 1000/s, rx 10/s, tx 3300/s, jitter p99 0 us, overruns 0, drops 0, bus up'
    """

    def rate(key: str) -> float:
        return (now.get(key, 0) - last.get(key, 0)) / dt_s

    drops = sum(v for k, v in now.items() if "dropped" in k) + now.get("rx_overflow", 0)
    return (
        f"t {now['sim_time_s']:.1f} s, tick {rate('ticks'):.0f}/s, "
        f"rx {rate('rx_frames'):.0f}/s, "
        f"tx {rate('tx_frames'):.0f}/s, jitter p99 {now.get('jitter_p99_us', 0):.0f} us, "
        f"overruns {now.get('overruns', 0):g}, drops {drops:g}, "
        f"bus {'up' if bus_up else 'down'}"
    )
