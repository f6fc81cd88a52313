"""The daemon's two lines of text: the start line (bus, nodes, protocol, rates) and the status
line (sd_notify STATUS= and the debug log), built from the slots and counter snapshots."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from omnid.daemon.stats import LateSummary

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


def late_line(late: LateSummary, overruns: int, ticks_per_s: float, worse_factor: float) -> str:
    """The overrun summary of one window: the first one with the remedies, later ones with the
    fraction of the last warning they are compared with.

    >>> first = LateSummary(1, 4, 0.0042, 2.0, 0.0004, None, True)
    >>> print(late_line(first, 1, 1000.0, 2.0))  # doctest: +NORMALIZE_WHITESPACE
    control loop behind real time: 1 late wake-up(s), 4 tick(s) missed in the last 2.0 s
    (0.04 % of ticks), worst 4.20 ms late (1 overruns in all). This machine cannot tick 1000
    times per wall second: try --time-scale 0.5 (slow motion), a quieter machine, or --lockstep
    (time advances on Sync frames only). Warned again only when the missed fraction is 2x
    this; the status line shows it as 'missed x.x %'
    >>> later = LateSummary(30, 90, 0.0071, 10.0, 0.009, 0.0004, True)
    >>> print(late_line(later, 31, 1000.0, 2.0))  # doctest: +NORMALIZE_WHITESPACE
    control loop further behind real time: 30 late wake-up(s), 90 tick(s) missed in the last
    10.0 s (0.90 % of ticks, 0.04 % at the last warning), worst 7.10 ms late (31 overruns in
    all); try --time-scale 0.5
    """
    head = (
        f"{late.late_wakeups} late wake-up(s), {late.missed_ticks} tick(s) missed in the last "
        f"{late.window_s:.1f} s ({late.missed_fraction * 100:.2f} % of ticks"
    )
    worst = f"worst {late.worst_late_s * 1e3:.2f} ms late ({overruns} overruns in all)"
    if late.warned_fraction is None:
        return (
            f"control loop behind real time: {head}), {worst}. This machine cannot tick "
            f"{ticks_per_s:g} times per wall second: try --time-scale 0.5 (slow motion), a "
            "quieter machine, or --lockstep (time advances on Sync frames only). Warned again "
            f"only when the missed fraction is {worse_factor:g}x this; the status line shows it "
            "as 'missed x.x %'"
        )
    further = "further " if late.warn else ""
    return (
        f"control loop {further}behind real time: {head}, "
        f"{late.warned_fraction * 100:.2f} % at the last warning), {worst}; try --time-scale 0.5"
    )


def status_line(last: dict[str, float], now: dict[str, float], dt_s: float, bus_up: bool) -> str:
    """``t 12.0 s, tick 1000/s, rx 10/s, tx 3300/s, jitter p99 40 us, ...`` from two snapshots
    ``dt_s`` apart; ``missed`` is the share of the ticks due between them that were missed
    (late wake-ups skip them).

    >>> now = {"sim_time_s": 2.0, "ticks": 1990, "missed_ticks": 10, "overruns": 3}
    >>> print(status_line({}, now, 2.0, True))  # doctest: +NORMALIZE_WHITESPACE
    t 2.0 s, tick 995/s, rx 0/s, tx 0/s, jitter p99 0 us, overruns 3, missed 0.5 %, drops 0,
    bus up
    """

    def delta(key: str) -> float:
        return now.get(key, 0) - last.get(key, 0)

    def rate(key: str) -> float:
        return delta(key) / dt_s

    drops = sum(v for k, v in now.items() if "dropped" in k) + now.get("rx_overflow", 0)
    due = delta("ticks") + delta("missed_ticks")
    missed = delta("missed_ticks") / due * 100 if due > 0 else 0.0
    return (
        f"t {now['sim_time_s']:.1f} s, tick {rate('ticks'):.0f}/s, "
        f"rx {rate('rx_frames'):.0f}/s, "
        f"tx {rate('tx_frames'):.0f}/s, jitter p99 {now.get('jitter_p99_us', 0):.0f} us, "
        f"overruns {now.get('overruns', 0):g}, missed {missed:.1f} %, drops {drops:g}, "
        f"bus {'up' if bus_up else 'down'}"
    )
