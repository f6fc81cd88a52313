"""The firmware state machine, flags, deadlines and the int32 encoder register."""

from __future__ import annotations

import itertools
import math

import pytest

from omnid.nodes import (
    LATCHED_FLAGS,
    TRANSITIONS,
    ErrorFlag,
    FirmwareParams,
    NodeEvent,
    NodeState,
    next_state,
    wrap_int32,
)
from omnid.nodes.dbc.node import Deadline
from omnid.registry import SECTIONS
from omnid.schema import ParameterError

S, E = NodeState, NodeEvent


def test_state_values_are_the_wire_values() -> None:
    assert [(s.name, int(s)) for s in NodeState] == [
        ("BOOT", 0),
        ("DISABLED", 1),
        ("ENABLED", 2),
        ("FAULT", 3),
    ]


def test_error_flag_bits() -> None:
    assert ErrorFlag.CURRENT_LIMIT == 0x01
    assert ErrorFlag.COMMAND_TIMEOUT == 0x02
    assert ErrorFlag.VOLTAGE_SATURATED == 0x04
    assert ErrorFlag.BAD_FRAME == 0x08
    assert ErrorFlag.OVERTEMPERATURE == 0x10
    assert ErrorFlag.ENCODER_FAULT == 0x20
    assert ErrorFlag.COUNTER_GAP == 0x40
    assert LATCHED_FLAGS == 0x48


@pytest.mark.parametrize(
    ("state", "event", "after"),
    [
        (S.BOOT, E.BOOTED, S.DISABLED),
        (S.DISABLED, E.ENABLE, S.ENABLED),
        (S.ENABLED, E.DISABLE, S.DISABLED),
        (S.ENABLED, E.TIMEOUT, S.DISABLED),
        (S.ENABLED, E.FAULT, S.FAULT),
        (S.DISABLED, E.FAULT, S.FAULT),
        (S.FAULT, E.CLEAR, S.DISABLED),
        # no entry: the state stays
        (S.FAULT, E.ENABLE, S.FAULT),
        (S.FAULT, E.TIMEOUT, S.FAULT),
        (S.FAULT, E.DISABLE, S.FAULT),
        (S.BOOT, E.ENABLE, S.BOOT),
        (S.DISABLED, E.TIMEOUT, S.DISABLED),
        (S.DISABLED, E.CLEAR, S.DISABLED),
        (S.ENABLED, E.BOOTED, S.ENABLED),
    ],
)
def test_transitions(state: NodeState, event: NodeEvent, after: NodeState) -> None:
    assert next_state(state, event) is after


def test_fault_is_left_only_by_clear_and_nothing_returns_to_boot() -> None:
    for state, event in itertools.product(NodeState, NodeEvent):
        after = next_state(state, event)
        assert after is not S.BOOT or state is S.BOOT
        if state is S.FAULT and after is not S.FAULT:
            assert event is E.CLEAR
        if after is S.ENABLED and state is not S.ENABLED:
            assert (state, event) == (S.DISABLED, E.ENABLE)
    assert set(TRANSITIONS.values()) <= set(NodeState)


@pytest.mark.parametrize(
    ("raw", "wrapped"),
    [
        (0, 0),
        (2_147_483_647, 2_147_483_647),
        (2_147_483_648, -2_147_483_648),
        (-2_147_483_649, 2_147_483_647),
        (4_294_967_296 + 5, 5),
        (-1, -1),
    ],
)
def test_wrap_int32(raw: int, wrapped: int) -> None:
    assert wrap_int32(raw) == wrapped


def test_deadline_fixed_schedule_no_drift_no_burst() -> None:
    d = Deadline(0.001, 0.0)
    ticks = [k * 0.0005 for k in range(1, 11)]  # 0.5 ms ticks: due every other tick
    assert [d.due(t) for t in ticks] == [False, True] * 5
    d = Deadline(0.01, 0.0)
    assert [d.due(k * 0.001) for k in range(1, 31)].count(True) == 3
    d = Deadline(0.001, 0.0)
    assert d.due(0.0057)  # five deadlines missed: one frame, then back on the grid
    assert math.isclose(d.next_s, 0.006)
    assert not d.due(0.0059)
    assert d.due(0.006)


def test_firmware_params_defaults_and_registration() -> None:
    p = FirmwareParams()
    assert (p.command_timeout_s, p.feedback_period_s, p.status_period_s, p.heartbeat_period_s) == (
        0.1,
        0.001,
        0.01,
        0.1,
    )
    p.validate()
    assert ("controller", FirmwareParams) in SECTIONS


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("command_timeout_s", 0.0),
        ("command_timeout_s", math.nan),
        ("feedback_period_s", -1.0),
        ("status_period_s", math.inf),
        ("heartbeat_period_s", 0.0),
        ("max_target_motor_radps", -5.0),
    ],
)
def test_firmware_params_validation_names_the_key(field: str, value: float) -> None:
    with pytest.raises(ParameterError) as err:
        FirmwareParams(**{field: value}).validate()
    assert err.value.key == f"controller.{field}"
