"""``omnid run --robot NAME=CHANNEL[@ID_OFFSET]``: the command line of a team."""

from __future__ import annotations

import pytest

from omnid.cli import main


@pytest.mark.parametrize(
    ("robots", "message"),
    [
        (["a=vcan0", "b=vcan0"], "robot b and robot a on channel vcan0 both use frame ID"),
        (["a=vcan0", "a=vcan1"], "--robot a: given twice"),
        (["A=vcan0"], 'robot name "A"'),
        (["a=vcan0", "solo"], "--robot solo: a team's robots are NAME=CHANNEL"),
    ],
)
def test_team_cli_refuses_a_bad_team_with_exit_2(
    robots: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["run", "--preset", "none", "--no-telemetry", "--interface", "virtual"]
    for robot in robots:
        args += ["--robot", robot]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("omnid run: error: ") and message in err, err
