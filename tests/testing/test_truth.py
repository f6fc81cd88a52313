"""GroundTruth: the state record as typed objects, with the record's own field names."""

from __future__ import annotations

import dataclasses

import pytest

from omnid.telemetry.state_record import POSE_FIELDS, TWIST_FIELDS, WHEEL_FLOAT_FIELDS, to_record
from omnid.testing.truth import GroundTruth, Pose, Twist, WheelTruth


def test_field_names_are_the_record_layout() -> None:
    assert tuple(f.name for f in dataclasses.fields(Pose)) == POSE_FIELDS
    assert tuple(f.name for f in dataclasses.fields(Twist)) == TWIST_FIELDS
    names = tuple(f.name for f in dataclasses.fields(WheelTruth))
    assert names == (*WHEEL_FLOAT_FIELDS, "encoder_count", "state", "errors")


def _record() -> dict:
    from omnid.telemetry.state_record import StateSnapshot, WheelSnapshot

    wheels = tuple(
        WheelSnapshot(tuple(float(10 * w + i) for i in range(8)), 100 + w, "enabled", 1 << w)
        for w in range(3)
    )
    return to_record(StateSnapshot(2.5, (1.0, -2.0, 0.5, 0.3, 0.4, -0.1), wheels))


def test_from_record_reads_every_field() -> None:
    truth = GroundTruth.from_record(_record())
    assert truth.t_s == 2.5
    assert truth.pose == Pose(1.0, -2.0, 0.5)
    assert truth.twist.speed_mps == pytest.approx(0.5)
    assert truth.wheels[2].normal_force_n == 22.0 and truth.wheels[2].encoder_count == 102
    assert truth.wheels[1].flags == ["command_timeout"]
    assert truth.pose.distance_to_m(4.0, 2.0) == pytest.approx(5.0)
    assert GroundTruth.from_record(truth.as_dict()) == truth
    assert "t=2.500 s" in truth.summary() and "w3: enabled errors=0x04" in truth.summary()


def test_a_record_without_three_wheels_is_refused() -> None:
    record = _record()
    record["wheels"] = record["wheels"][:2]
    with pytest.raises(ValueError, match="3 wheels"):
        GroundTruth.from_record(record)
