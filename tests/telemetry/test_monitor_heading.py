"""``omnid monitor`` shows the heading wrapped to (-180, 180] deg; the record keeps the
integrated ``heading_rad`` it documents (docs/telemetry.md)."""

from __future__ import annotations

import math

import pytest

from omnid.telemetry.monitor_text import render, wrapped_deg


@pytest.mark.parametrize(
    ("deg", "shown"),
    [(2912.1, 32.1), (180.0, 180.0), (-180.0, 180.0), (-190.0, 170.0), (359.0, -1.0), (0.0, 0.0)],
)
def test_wrapped_to_minus_180_exclusive_180_inclusive(deg: float, shown: float) -> None:
    assert wrapped_deg(math.radians(deg)) == pytest.approx(shown, abs=1e-9)


def test_the_monitor_line_of_a_robot_that_turned_eight_times() -> None:
    heading_rad = math.radians(2912.1)  # 50.83 rad, as `omnid query state` gives it
    record = {"t_s": 1.0, "pose": {"x_m": 0.0, "y_m": 0.0, "heading_rad": heading_rad}}
    text = render("r", record)
    assert "heading    32.1 deg" in text, text
    assert "2912.1" not in text
    assert record["pose"]["heading_rad"] == heading_rad  # the record is left as it is
