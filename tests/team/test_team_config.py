"""The [team] section and --robot NAME=CHANNEL[@ID_OFFSET]: shapes and clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid.config import ConfigError
from omnid.config.team import TeamEntry, merge_entries, parse_robot_option, robot_configs
from omnid.daemon.runner import setup_from_config
from tests.team.team_harness import team_config


def test_team_table_gives_robots_in_file_order_with_their_keys(tmp_path: Path) -> None:
    config = team_config(
        tmp_path,
        """
        [team.robots.b]
        channel = "vcan1"
        [team.robots.a]
        channel = "vcan0"
        id_offset = 0x20
        robot.mass_kg = 6.5
        friction.mu_max = 0.3
        """,
    )
    assert [e.name for e in config.team] == ["b", "a"]
    (b_name, b), (a_name, a) = robot_configs(config)
    assert (b_name, a_name) == ("b", "a")
    assert b.value("bus.channel") == "vcan1" and a.value("bus.channel") == "vcan0"
    assert a.value("protocol.id_offset") == 0x20 and b.value("protocol.id_offset") == 0
    assert a.robot_params().robot.mass_kg == 6.5
    assert a.robot_params().friction.mu_max == 0.3
    assert b.robot_params() == config.robot_params()  # the top level, untouched
    assert a.source("robot.mass_kg") == "team.robots.a"


def test_team_robot_option_parses_channel_and_offset() -> None:
    assert parse_robot_option("b=vcan1@0x20") == TeamEntry(
        "b", "vcan1", {"protocol.id_offset": 0x20}, "--robot"
    )
    assert parse_robot_option("a=vcan0") == TeamEntry("a", "vcan0", {}, "--robot")


def test_team_robot_options_lay_over_the_table(tmp_path: Path) -> None:
    config = team_config(tmp_path, '[team.robots.a]\nchannel = "x"\nrobot.mass_kg = 7.0\n')
    team = merge_entries(config.team, [parse_robot_option("a=vcan3@16"), parse_robot_option("c=v")])
    assert [(e.name, e.channel) for e in team] == [("a", "vcan3"), ("c", "v")]
    assert team[0].overrides == {"robot.mass_kg": 7.0, "protocol.id_offset": 16}
    with pytest.raises(ConfigError, match="--robot a: given twice"):
        merge_entries((), [parse_robot_option("a=v0"), parse_robot_option("a=v1")])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("Robot=vcan0", 'robot name "Robot": lower-case letters'),
        ("a/b=vcan0", 'robot name "a/b"'),
        ("a", "expected NAME=CHANNEL"),
        ("a=", "expected NAME=CHANNEL"),
        ("a=vcan0@-1", "an integer >= 0"),
        ("a=vcan0@zz", "an integer >= 0"),
    ],
)
def test_team_bad_robot_options_are_named(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_robot_option(text)


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ('[team.robots."Big A"]\nchannel = "v"', 'robot name "Big A"'),
        ('[team.robots.a]\ncolour = "red"', "team.robots.a: unknown key 'colour'"),
        ("[team]\nsize = 2", "unknown key team.size"),
        ('[team.robots.a]\nbus.channel = "v"', r"team.robots.a.bus: \[bus\] is daemon-wide"),
        ("[team.robots.a]\ntelemetry.robot_name = 'x'", "daemon-wide"),
        ("[team.robots.a]\nrobot.mass_kg = nan", "robot.mass_kg = nan: a finite number"),
        ("[team.robots.a]\nid_offset = 1.5", r"id_offset = 1.5: an integer >= 0"),
        ("[team.robots.a]\nchannel = 3", "channel = 3: a channel name"),
    ],
)
def test_team_bad_tables_are_named(tmp_path: Path, toml: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        team_config(tmp_path, toml)


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("[team.robots.a]\nrobot.mas_kg = 6.0", "team.robots.a: unknown key robot.mas_kg"),
        ("[team.robots.a]\nrobot.mass_kg = -1.0", "team.robots.a: robot.mass_kg = -1"),
        (
            "[team.robots.a]\n[team.robots.b]\ncontroller.rate_hz = 500.0",
            r"team.robots.b: controller.rate_hz = 500.0: equal to robot a's \(1000.0\)",
        ),
    ],
)
def test_team_bad_robot_keys_are_named_when_resolved(
    tmp_path: Path, toml: str, message: str
) -> None:
    config = team_config(tmp_path, toml)
    with pytest.raises(ConfigError, match=message):
        setup_from_config(config)


def test_team_duplicate_robot_in_one_file_is_invalid_toml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="invalid TOML"):
        team_config(tmp_path, "[team.robots.a]\n[team.robots.a]\n")


def test_team_later_file_replaces_a_robots_table(tmp_path: Path) -> None:
    first = tmp_path / "one.toml"
    first.write_text('[team.robots.a]\nchannel = "v0"\n[team.robots.b]\nchannel = "v1"\n')
    second = tmp_path / "two.toml"
    second.write_text('[team.robots.b]\nchannel = "v9"\n')
    from omnid.config import load_config

    config = load_config(preset=None, files=[first, second], env={})
    assert [(e.name, e.channel) for e in config.team] == [("a", "v0"), ("b", "v9")]
