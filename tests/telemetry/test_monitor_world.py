"""omnid monitor on a field: the ball's line and its mark in the field drawing."""

from __future__ import annotations

from omnid.telemetry.monitor_text import field_lines, render

WHEEL = {"slip_mps": 0.0, "state": "enabled", "errors": 0}
RECORD = {
    "t_s": 1.0,
    "pose": {"x_m": 0.0, "y_m": 0.0, "heading_rad": 0.0},
    "twist": {"vx_mps": 0.0, "vy_mps": 0.0, "omega_radps": 0.0},
    "wheels": [WHEEL] * 3,
}
BALL = {"x_m": 2.0, "y_m": 0.0, "z_m": 0.11, "vx_mps": 3.0, "vy_mps": 4.0, "in_goal": 0.0}


def test_the_ball_has_its_line_and_its_mark_and_a_goal_is_shown() -> None:
    screen = render("a", RECORD, world={"ball": BALL})
    assert "ball   x    2.000 m   y    0.000 m   z  0.110 m   speed   5.00 m/s" in screen
    assert "IN GOAL" not in screen
    drawing = field_lines(RECORD, [], BALL, width=21, height=5)
    assert drawing[0] == "field  x -0.4 .. 2.4 m  y -0.6 .. 0.6 m"  # spans robot and ball
    assert drawing[4] == "|   →             *   |"  # the robot at x 0 (over the origin), ball at 2
    scored = render("a", RECORD, world={"ball": {**BALL, "in_goal": 1.0}})
    assert "IN GOAL" in scored


def test_without_a_world_the_screen_has_no_ball() -> None:
    assert "ball " not in render("a", RECORD)
    assert "*" not in "".join(field_lines(RECORD, [], None, width=21, height=5))
