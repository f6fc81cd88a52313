"""Control request checks and scenario files: clear errors, sorted timelines, due events."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid.physics import FrictionParams
from omnid.telemetry.requests import ControlError, FaultRequest, parse_request
from omnid.telemetry.scenario import ScenarioCursor, ScenarioError, load_scenario, parse_scenario


def test_pose_request_defaults_and_values() -> None:
    req = parse_request("pose", {"x_m": 1, "heading_rad": 0.5})
    assert req.describe() == {"control": "pose", "x_m": 1, "y_m": 0.0, "heading_rad": 0.5}


@pytest.mark.parametrize(
    ("name", "payload", "message"),
    [
        ("teleport", {}, "unknown control 'teleport'"),
        ("pose", {"z_m": 1.0}, "unknown key 'z_m'; allowed: x_m, y_m, heading_rad"),
        ("pose", {"x_m": "far"}, "control.pose.x_m = 'far': a finite number"),
        ("load", {"extra_mass_kg": -1.0}, "control.load.extra_mass_kg = -1.0"),
        ("fault", {"kind": "gremlins"}, "control.fault.kind = 'gremlins': one of"),
        ("fault", {"kind": "open_circuit", "wheel": 4}, "control.fault.wheel = 4"),
        ("fault", {"kind": "frame_drop"}, "frame_drop needs a rate"),
        ("fault", {"kind": "frame_drop", "rate": 1.5}, "control.fault.rate = 1.5"),
        ("fault", {"kind": "frame_delay", "wheel": 1, "delay_s": 0.1}, "concerns the CAN bus"),
        ("friction", {"grip": 2.0}, "friction: unknown key 'grip'; allowed: model, mu_max"),
        ("friction", {}, "at least one friction field"),
        ("friction", {"mu_max": -0.1}, "friction.mu_max = -0.1"),
        ("friction", {"model": "ice"}, "friction.model = 'ice': one of 'linear'"),
    ],
)
def test_bad_requests_are_refused_with_the_key(name: str, payload: dict, message: str) -> None:
    with pytest.raises(ControlError) as err:
        parse_request(name, payload, FrictionParams)
    assert message in str(err.value)


def test_fault_request() -> None:
    req = parse_request("fault", {"kind": "encoder_noise", "wheel": 2, "noise_counts": 5})
    assert isinstance(req.spec, FaultRequest)
    assert req.describe() == {
        "control": "fault",
        "kind": "encoder_noise",
        "wheel": 2,
        "active": True,
        "noise_counts": 5,
    }


SCENARIO = """
name = "carpet"
[[event]]
t_s = 2.0
control = "fault"
kind = "encoder_stuck"
wheel = 3

[[event]]
t_s = 0.5
control = "friction"
mu_max = 0.4

[[event]]
t_s = 2.0
control = "pose"
"""


def test_scenario_is_sorted_and_due_once() -> None:
    scenario = parse_scenario(SCENARIO, "s.toml", FrictionParams)
    assert scenario.name == "carpet"
    assert [(e.t_s, e.request.name, e.number) for e in scenario.events] == [
        (0.5, "friction", 2),
        (2.0, "fault", 1),
        (2.0, "pose", 3),
    ]
    cursor = ScenarioCursor(scenario)
    assert cursor.due(0.499) == []
    assert [e.number for e in cursor.due(0.5)] == [2]
    assert cursor.due(0.6) == []
    assert [e.number for e in cursor.due(1.9999999999)] == [1, 3]  # float accumulation
    assert cursor.remaining == 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[[event]\n", "s.toml: invalid TOML"),
        ("speed = 1\n", "s.toml: unknown top-level key 'speed'"),
        ("[[event]]\ncontrol = 'pose'\n", "s.toml: event 1: t_s = None"),
        ("[[event]]\nt_s = -1\ncontrol = 'pose'\n", "event 1: t_s = -1"),
        ("[[event]]\nt_s = 1\n", "event 1 (t_s = 1): control = None"),
        (
            "[[event]]\nt_s = 1\ncontrol='pose'\n[[event]]\nt_s = 3\ncontrol='fault'\nkind='x'\n",
            "s.toml: event 2 (t_s = 3): control.fault.kind = 'x'",
        ),
    ],
)
def test_scenario_errors_name_file_event_and_key(text: str, message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text, "s.toml", FrictionParams)
    assert message in str(err.value)


def test_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.toml")
