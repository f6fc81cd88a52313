"""The CANopen fault catalogue through control requests and scenario files: checked keys, the
bank's one fault path, the ``active_faults`` record, and a clear refusal on a DBC drive."""

from __future__ import annotations

import pytest

from omnid.daemon.faults import FaultKnobs
from omnid.nodes import DriveView, FirmwareParams, NodeBank
from omnid.nodes.bank_base import CANOPEN_FAULTS as BANK_CANOPEN_FAULTS
from omnid.physics import FrictionParams, RobotParams, Robots
from omnid.protocol import load_default_protocol
from omnid.telemetry.control import ControlTarget
from omnid.telemetry.requests import CANOPEN_FAULTS, ControlError, parse_request
from omnid.telemetry.scenario import parse_scenario
from tests.cia402.cia402_rig import Rig, h

SCENARIO = """
[[event]]
t_s = 0.1
control = "fault"
kind = "sdo_abort"
wheel = 2
abort_code = 0x06060000

[[event]]
t_s = 0.2
control = "fault"
kind = "sdo_abort"
wheel = 2
active = false
"""


def test_one_table_of_kinds() -> None:
    assert set(CANOPEN_FAULTS) == {k.value for k in BANK_CANOPEN_FAULTS}


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        ({"kind": "mute", "abort_code": 1}, "mute takes no abort_code"),
        ({"kind": "sdo_abort", "abort_code": -1}, "control.fault.abort_code = -1"),
        ({"kind": "pdo_length", "length": 9}, "control.fault.length = 9"),
        ({"kind": "emcy", "emcy_code": 0x10000}, "control.fault.emcy_code"),
    ],
)
def test_bad_fault_requests(payload: dict[str, object], message: str) -> None:
    with pytest.raises(ControlError, match=message):
        parse_request("fault", payload)


def test_a_scenario_drives_the_bank_through_control() -> None:
    rig = Rig()
    rig.boot()
    target = ControlTarget(rig.robots, 0, rig.bank, FaultKnobs(), RobotParams())
    scenario = parse_scenario(SCENARIO, "s.toml", FrictionParams)
    inject, clear = (e.request for e in scenario.events)
    change = target.apply(inject)
    assert change["active_faults"] == {"sdo_abort/2": 0x0606_0000}
    assert rig.sdo(2, "40 17 10 00 00 00 00 00") == h("80 17 10 00 00 00 06 06")
    assert target.apply(clear)["active_faults"] == {}
    assert rig.sdo(2, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")
    target.apply(parse_request("fault", {"kind": "restart"}))  # all wheels, one shot
    assert target.active_faults == {}
    assert sorted(i for i, _ in rig.tick()) == [0x701, 0x702, 0x703]


def test_a_canopen_fault_on_a_dbc_drive_is_refused() -> None:
    params = RobotParams()
    robots = Robots(params)
    bank = NodeBank(
        load_default_protocol(), DriveView(robots, 0), FirmwareParams(), params.controller
    )
    target = ControlTarget(robots, 0, bank, FaultKnobs(), params)
    with pytest.raises(ControlError, match="needs the cia402 profile"):
        target.apply(parse_request("fault", {"kind": "mute", "wheel": 1}))
    assert target.active_faults == {}
