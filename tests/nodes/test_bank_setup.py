"""Building the bank and the view: refused configurations name the key."""

from __future__ import annotations

import math

import pytest

from omnid.nodes import DriveView, FirmwareParams, NodeBank
from omnid.physics import RobotParams, Robots
from omnid.protocol import CanFrame, load_default_protocol
from omnid.schema import ParameterError


def test_view_index_must_be_in_the_batch() -> None:
    robots = Robots([RobotParams()] * 2)
    assert DriveView(robots, 1).index == 1
    with pytest.raises(IndexError, match="robot index 2 outside the batch of 2"):
        DriveView(robots, 2)


def test_feedback_faster_than_the_controller_is_refused() -> None:
    params = RobotParams()
    view = DriveView(Robots(params), 0)
    with pytest.raises(ParameterError) as err:
        NodeBank(
            load_default_protocol(),
            view,
            FirmwareParams(feedback_period_s=0.0005),
            params.controller,
        )
    assert err.value.key == "controller.feedback_period_s"


def test_view_of_robot_1_drives_only_robot_1() -> None:
    params = RobotParams()
    robots = Robots([params] * 3)
    bank = NodeBank(
        load_default_protocol(), DriveView(robots, 1), FirmwareParams(), params.controller
    )
    bank.boot(0.0)
    bank.handle(CanFrame(0x201, bytes.fromhex("10 27 00 00 01 00 00 00")), 0.0)
    assert robots.mode.tolist() == [[0, 0, 0], [1, 0, 0], [0, 0, 0]]
    assert robots.target_motor_radps[1, 0] == pytest.approx(1000 * 2 * math.pi / 60)
    assert robots.target_motor_radps[0, 0] == 0.0 and robots.target_motor_radps[2, 0] == 0.0
