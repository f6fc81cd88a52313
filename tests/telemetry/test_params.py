"""The telemetry config section: defaults and validation messages."""

from __future__ import annotations

import dataclasses

import pytest

from omnid.schema import ParameterError
from omnid.telemetry.params import TelemetryParams, split_endpoints


def test_defaults_are_safe() -> None:
    p = TelemetryParams()
    p.validate()
    assert p.robot_name == "robot1"
    assert p.listen == "tcp/127.0.0.1:7448"
    assert p.allow_control is False
    assert p.multicast_scouting is False
    assert p.state_rate_hz == 100.0
    assert p.encoding == "json"


@pytest.mark.parametrize(
    ("field", "value", "key"),
    [
        ("robot_name", "a/b", "telemetry.robot_name"),
        ("robot_name", "", "telemetry.robot_name"),
        ("robot_name", "r*", "telemetry.robot_name"),
        ("state_rate_hz", 0.0, "telemetry.state_rate_hz"),
        ("encoding", "xml", "telemetry.encoding"),
        ("listen", "127.0.0.1:7448", "telemetry.listen"),
        ("queue_length", 0, "telemetry.queue_length"),
    ],
)
def test_bad_values_name_the_key(field: str, value: object, key: str) -> None:
    bad = dataclasses.replace(TelemetryParams(), **{field: value})
    with pytest.raises(ParameterError) as err:
        bad.validate()
    assert err.value.key == key


def test_split_endpoints() -> None:
    assert split_endpoints(" tcp/a:1, tcp/b:2 ,") == ["tcp/a:1", "tcp/b:2"]
    assert split_endpoints("") == []
