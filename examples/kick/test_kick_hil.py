"""HIL tests of the striker against omnid on a field: the program is unchanged, omnid is the
robot, its kicker board, the ball and the goal.

Lockstep: after each 10 ms cycle of the program the emulator advances 10 ms, so every run gives
the same frames and the same goal. The program's vision and localisation are omnid's
(``emu.sensor``), noise and latency included. Run against vcan with
``pytest --omnid-interface socketcan --omnid-channel vcan0``.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from kick import CYCLE_S, Striker

from omnid.testing import Emulator

FIELD = (
    'field.preset="msl"',
    "robot.start_x_m=5.0",
    "robot.start_y_m=-1.5",
    "robot.start_heading_deg=90",
)


def _sense(emu: Emulator) -> dict:
    return {"vision": emu.sensor("vision"), "localization": emu.sensor("localization")}


@pytest.fixture
def striker(omnid_emulator, request) -> Iterator[tuple[Emulator, Striker]]:
    ball = getattr(request, "param", (8.0, 0.5))
    emu = omnid_emulator(
        preset="paper", sets=(*FIELD, f"ball.start_x_m={ball[0]}", f"ball.start_y_m={ball[1]}")
    )
    with emu.open_bus() as bus:
        yield emu, Striker(bus, lambda: _sense(emu))


def play(emu: Emulator, striker: Striker, seconds: float) -> list:
    """The program's cycles for ``seconds``; returns the ball's path (ground truth)."""
    path = []
    for _ in range(round(seconds / CYCLE_S)):
        striker.step()
        emu.advance(CYCLE_S)
        path.append(emu.ground_truth().ball)
    return path


def test_the_striker_gets_behind_the_ball_and_kicks_it_into_the_goal(striker) -> None:
    emu, program = striker
    path = play(emu, program, 8.0)
    events = emu.events()
    goals = [e for e in events if e["kind"] == "goal"]
    kicks = [e for e in events if e["kind"] == "kick" and e.get("source") == "world"]
    assert program.kicked, f"phase {program.phase}; ball {path[-1]}"
    assert len(kicks) == 1 and kicks[0]["value"] > 3.0  # the board fired the ball
    assert [g["value"] for g in goals] == [1.0]
    crossing = next(b for b in path if b.x_m > 11.0)
    assert abs(crossing.y_m) < 1.2  # between the posts
    assert max(b.speed_mps for b in path) == pytest.approx(kicks[0]["value"], rel=0.2)


@pytest.mark.parametrize("striker", [(6.5, 2.5)], indirect=True)
def test_from_a_ball_off_the_axis_the_striker_still_scores(striker) -> None:
    emu, program = striker
    play(emu, program, 10.0)
    assert [e["value"] for e in emu.events() if e["kind"] == "goal"] == [1.0]
