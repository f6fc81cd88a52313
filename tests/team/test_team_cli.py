"""``omnid run --robot NAME=CHANNEL[@ID_OFFSET]``: the command line of a team."""

from __future__ import annotations

from pathlib import Path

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


def test_team_config_check_validates_each_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good.toml"
    good.write_text('[team.robots.a]\nchannel = "v0"\n[team.robots.b]\nchannel = "v1"\n')
    assert main(["config", "check", "--preset", "none", str(good)]) == 0
    assert "ok (0 keys set, a team of 2 robots)" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text("[team.robots.a]\nrobot.mas_kg = 3.0\n")
    assert main(["config", "check", "--preset", "none", str(bad)]) == 2
    assert "team.robots.a: unknown key robot.mas_kg" in capsys.readouterr().err
