"""The overrun summaries' policy (``LateTicks``, pure, on synthetic times) and their text and
the status line's ``missed`` share (``report``, literal strings)."""

from __future__ import annotations

import pytest

from omnid.daemon.report import late_line, status_line
from omnid.daemon.stats import LateSummary, LateTicks


def window(late: LateTicks, start_s: float, missed_per_s: int, seconds: int) -> LateSummary:
    """``seconds`` of one late wake-up per second missing ``missed_per_s`` ticks each; the
    summary of the window that ends at the last of them."""
    for i in range(1, seconds + 1):
        due = late.add(start_s + i, 0.002, missed_per_s)
    assert due
    return late.take(start_s + seconds)


def test_a_warning_first_then_only_when_the_missed_fraction_doubles() -> None:
    late = LateTicks(10.0, ticks_per_s=1000.0, start_s=0.0)
    assert late.add(0.5, 0.0015, 1)
    first = late.take(0.5)
    # 1 tick in a first window of 0.5 s counts over a whole interval: 1 / 10,000
    assert first.warn and first.warned_fraction is None
    assert first.missed_fraction == pytest.approx(1e-4)
    steady = window(late, 0.5, 10, 10)  # 100 of 10,000 ticks: 1 %, 100x the first
    assert steady.warn and steady.warned_fraction == pytest.approx(1e-4)
    assert steady.missed_fraction == pytest.approx(0.01)
    again = [window(late, 10.5 + 10 * k, 10 + k, 10) for k in range(5)]  # 1 % .. 1.4 %
    assert [s.warn for s in again] == [False] * 5
    assert all(s.warned_fraction == pytest.approx(0.01) for s in again)
    worse = window(late, 60.5, 20, 10)  # 2 %: twice the last warned one
    assert worse.warn and worse.missed_fraction == pytest.approx(0.02)
    assert not window(late, 70.5, 39, 10).warn  # 3.9 %, under twice 2 %
    assert window(late, 80.5, 40, 10).warn  # 4 %
    better = window(late, 90.5, 1, 10)
    assert not better.warn and better.warned_fraction == pytest.approx(0.04)


def test_the_fraction_is_of_the_ticks_due_and_at_most_one() -> None:
    late = LateTicks(1.0, ticks_per_s=500.0, start_s=100.0)
    late.add(100.2, 0.3, 5000)  # a stall longer than the window
    assert late.take(100.2).missed_fraction == 1.0
    late.add(101.5, 0.002, 100)
    assert late.take(102.2).missed_fraction == pytest.approx(100 / (2.0 * 500.0))


def test_the_first_line_names_the_remedies() -> None:
    first = LateSummary(1, 1, 0.0011, 0.5, 1e-4, None, True)
    assert late_line(first, 1, 1000.0, 2.0) == (
        "control loop behind real time: 1 late wake-up(s), 1 tick(s) missed in the last 0.5 s "
        "(0.01 % of ticks), worst 1.10 ms late (1 overruns in all). This machine cannot tick "
        "1000 times per wall second: try --time-scale 0.5 (slow motion), a quieter machine, or "
        "--lockstep (time advances on Sync frames only). Warned again only when the missed "
        "fraction is 2x this; the status line shows it as 'missed x.x %'"
    )


def test_later_lines_compare_with_the_last_warning() -> None:
    worse = LateSummary(12, 250, 0.0125, 10.0, 0.025, 0.01, True)
    assert late_line(worse, 40, 1000.0, 2.0) == (
        "control loop further behind real time: 12 late wake-up(s), 250 tick(s) missed in the "
        "last 10.0 s (2.50 % of ticks, 1.00 % at the last warning), worst 12.50 ms late "
        "(40 overruns in all); try --time-scale 0.5"
    )
    same = LateSummary(11, 120, 0.004, 10.2, 0.012, 0.01, False)
    assert late_line(same, 51, 100.0, 2.0) == (
        "control loop behind real time: 11 late wake-up(s), 120 tick(s) missed in the last "
        "10.2 s (1.20 % of ticks, 1.00 % at the last warning), worst 4.00 ms late "
        "(51 overruns in all); try --time-scale 0.5"
    )


def test_the_status_line_gives_the_share_of_missed_ticks_since_the_last_one() -> None:
    last = {"sim_time_s": 10.0, "ticks": 9000, "missed_ticks": 1000, "overruns": 400}
    now = {
        "sim_time_s": 12.0,
        "ticks": 10940,
        "missed_ticks": 1060,
        "overruns": 430,
        "rx_frames": 40,
        "tx_frames": 6000,
        "jitter_p99_us": 812.0,
    }
    assert status_line(last, now, 2.0, True) == (
        "t 12.0 s, tick 970/s, rx 20/s, tx 3000/s, jitter p99 812 us, overruns 430, "
        "missed 3.0 %, drops 0, bus up"
    )
    assert status_line(now, now, 2.0, False) == (
        "t 12.0 s, tick 0/s, rx 0/s, tx 0/s, jitter p99 812 us, overruns 430, missed 0.0 %, "
        "drops 0, bus down"
    )
