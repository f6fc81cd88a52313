"""The identification manoeuvre of ``omnid excite`` (omnid.offline.excitation, pure): every
command within every limit, each wheel and each body direction excited by each pattern, the
first commands as literals, rests at the segment ends."""

from __future__ import annotations

import numpy as np
import pytest

from omnid.cli import excite as excite_cli
from omnid.errors import UsageError
from omnid.offline.excitation import (
    AXES,
    PATTERNS,
    ExcitationLimits,
    Segment,
    design,
)
from omnid.physics import RobotParams, motor_to_body

PARAMS = RobotParams()


def rows_of(period_s: float, seg: Segment) -> slice:
    """The command rows of one segment."""
    return slice(round(seg.start_s / period_s), round(seg.end_s / period_s))


@pytest.mark.parametrize(
    "limits",
    [
        ExcitationLimits(duration_s=18.0),
        ExcitationLimits(max_motor_rpm=300.0, max_speed_mps=2.0, max_yaw_rate_radps=5.0),
        ExcitationLimits(max_motor_rpm=5000.0, max_speed_mps=0.2, max_yaw_rate_radps=3.0),
        ExcitationLimits(max_motor_rpm=5000.0, max_speed_mps=2.0, max_yaw_rate_radps=0.3),
    ],
)
def test_every_command_is_within_every_limit_and_each_axis_reaches_one(
    limits: ExcitationLimits,
) -> None:
    plan = design(PARAMS, limits)
    body = motor_to_body(PARAMS, plan.motor_radps)
    speed = np.hypot(body[:, 0], body[:, 1])
    assert np.abs(plan.motor_rpm).max() <= limits.max_motor_rpm
    assert speed.max() <= limits.max_speed_mps
    assert np.abs(body[:, 2]).max() <= limits.max_yaw_rate_radps
    assert plan.duration_s <= limits.duration_s
    for seg in plan.segments:  # the amplitude is the largest the limits allow: one is reached
        rows = rows_of(plan.period_s, seg)
        reached = (
            np.abs(plan.motor_rpm[rows]).max() / limits.max_motor_rpm,
            speed[rows].max() / limits.max_speed_mps,
            np.abs(body[rows, 2]).max() / limits.max_yaw_rate_radps,
        )
        expected = 1.0 if seg.pattern != "chirp" else 0.98  # a sampled sine nearly peaks
        assert max(reached) == pytest.approx(expected, abs=0.02), (seg, reached)


def test_each_pattern_excites_each_wheel_and_each_body_direction_alone() -> None:
    plan = design(PARAMS, ExcitationLimits(duration_s=36.0))
    assert [(s.pattern, s.axis) for s in plan.segments] == [(p, a) for p in PATTERNS for a in AXES]
    assert [s.end_s - s.start_s for s in plan.segments] == pytest.approx([2.0] * 18)
    body = motor_to_body(PARAMS, plan.motor_radps)
    for seg in plan.segments:
        rows = rows_of(plan.period_s, seg)
        if seg.axis.startswith("wheel"):
            wheel = int(seg.axis[-1]) - 1
            others = [i for i in range(3) if i != wheel]
            assert np.abs(plan.motor_radps[rows, wheel]).max() > 50.0, seg
            assert np.abs(plan.motor_radps[rows][:, others]).max() == 0.0, seg
        else:
            col = {"vx": 0, "vy": 1, "omega": 2}[seg.axis]
            others = [i for i in range(3) if i != col]
            assert np.abs(body[rows, col]).max() > 0.4, seg
            assert np.abs(body[rows][:, others]).max() < 1e-9, seg


def test_the_first_commands_literally() -> None:
    plan = design(PARAMS, ExcitationLimits(duration_s=18.0))
    # wheel 1 alone, held back by the 0.5 m/s body speed limit (2/3 of its rim speed)
    assert plan.motor_rpm[0] == pytest.approx([859.4367, 0.0, 0.0], abs=1e-3)
    assert plan.motor_rpm[30] == pytest.approx([-859.4367, 0.0, 0.0], abs=1e-3)
    assert plan.motor_rpm[60] == pytest.approx([0.0, 0.0, 0.0])
    vx = next(s for s in plan.segments if s.axis == "vx")
    first = round(vx.start_s / plan.period_s)
    assert plan.motor_rpm[first] == pytest.approx([-496.1960, 496.1960, 0.0], abs=1e-3)
    chirp = next(s for s in plan.segments if s.pattern == "chirp")
    first = round(chirp.start_s / plan.period_s)
    assert plan.motor_rpm[first] == pytest.approx([0.0, 0.0, 0.0])  # a sine starts at 0
    # 1 s segments: the 0.8 s sweep from 0.2 Hz holds one whole cycle, so it ends at 2.3 Hz
    phase = 2 * np.pi * (0.2 * 0.01 + (2.3 - 0.2) * 0.01**2 / (2 * 0.8))
    assert plan.motor_rpm[first + 1, 0] == pytest.approx(859.4367 * np.sin(phase), rel=1e-6)


def test_each_segment_ends_at_rest_and_where_it_started() -> None:
    plan = design(PARAMS, ExcitationLimits(duration_s=36.0))
    for seg in plan.segments:
        rows = rows_of(plan.period_s, seg)
        segment = plan.motor_radps[rows]
        assert np.all(segment[-int(0.2 * len(segment)) :] == 0.0), seg  # the closing rest
        if seg.pattern != "chirp":  # equal time forward and back: no net wheel travel
            assert np.abs(segment.sum(axis=0)).max() * plan.period_s < 1e-9, seg
    assert np.all(plan.motor_radps[-1] == 0.0)


def test_bad_limits_and_a_too_short_manoeuvre_are_refused() -> None:
    with pytest.raises(UsageError, match="at least 3.6 s"):
        design(PARAMS, ExcitationLimits(duration_s=3.0))
    with pytest.raises(UsageError, match="max_speed_mps must be a positive number"):
        design(PARAMS, ExcitationLimits(max_speed_mps=0.0))
    with pytest.raises(UsageError, match="chirp must sweep up"):
        design(PARAMS, ExcitationLimits(chirp_start_hz=2.0, chirp_end_hz=1.0))
    with pytest.raises(UsageError, match="known: step, ramp, chirp"):
        design(PARAMS, ExcitationLimits(), patterns=["sine"])
    short = design(PARAMS, ExcitationLimits(duration_s=0.6), patterns=["step"], axes=["vx"])
    assert [s.axis for s in short.segments] == ["vx"] and len(short.motor_radps) == 60


def test_the_command_line_names_the_same_patterns_and_axes() -> None:
    assert (excite_cli.PATTERNS, excite_cli.AXES) == (PATTERNS, AXES)
