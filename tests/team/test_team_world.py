"""A team on one field: robots push each other through the bus, the ball scores over zenoh."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from omnid.cli import main
from omnid.daemon.core import Daemon
from omnid.daemon.runner import setup_from_config
from omnid.daemon.service import provider_service
from omnid.physics import RobotParams, body_to_motor_radps
from omnid.physics.world import WorldError
from omnid.protocol import Command, Feedback
from omnid.protocol.frames import KickerStatus
from omnid.telemetry.provider import TelemetryProvider
from omnid.telemetry.session import SessionSpec, open_session
from tests.team.team_harness import TeamRun, protocol, team_config
from tests.team.test_team_telemetry import _alive, _args, _get

FIELD = ['field.preset="msl"', "ball.start_x_m=4.0"]


def _pair(tmp_path: Path, ch_a: str, ch_b: str) -> str:
    return (
        f'[team.robots.a]\nchannel = "{ch_a}"\nrobot.start_x_m = -0.7\n'
        f'[team.robots.b]\nchannel = "{ch_b}"\nrobot.start_x_m = 0.0\n'
    )


def test_robot_a_driven_over_its_bus_into_robot_b_pushes_b_and_turns_b_s_wheels(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    config = team_config(tmp_path, _pair(tmp_path, ch_a, ch_b), FIELD)
    rpm = body_to_motor_radps(RobotParams(), 1.5, 0.0, 0.0) * 60.0 / (2 * math.pi)
    proto = protocol()
    with TeamRun(config) as run:
        seen: list[object] = []
        run.call(lambda: run.daemon.events.subscribe(seen.append))  # type: ignore[union-attr]
        for k in range(60):  # 1.2 s: a drives 0.2 m to b, then pushes it
            frames = [proto.encode(Command(n, float(rpm[n - 1]), 1, k % 16)) for n in (1, 2, 3)]
            run.step(ch_a, 20, {ch_a: frames})
        a, b = run.truth(0), run.truth(1)
        feedback_b = [proto.decode(_frame(m)) for m in run.received(ch_b)]
        events: list = run.call(lambda: list(seen))  # type: ignore[type-arg]
    speeds = [f.actual_speed_rpm for f in feedback_b if isinstance(f, Feedback)]
    assert b["x_m"] > 0.1, b  # b was pushed along +x
    gap = math.hypot(b["x_m"] - a["x_m"], b["y_m"] - a["y_m"]) - 0.5
    assert gap > -0.003  # a never entered b (footprints of 0.25 m)
    assert max(abs(s) for s in speeds) > 100.0  # b's free wheels roll: its feedback shows it
    contacts = [e for e in events if e.kind == "contact"]
    assert contacts and (contacts[0].detail["a"], contacts[0].detail["b"]) == ("a", "b")


def _frame(message: object) -> object:
    from omnid.protocol import CanFrame

    m: object = message
    return CanFrame(m.arbitration_id, bytes(m.data), m.is_extended_id)  # type: ignore[attr-defined]


def test_a_ball_rolled_into_the_goal_over_zenoh_is_one_goal_event_and_the_world_key_shows_it(
    tmp_path: Path, new_channel: Callable[[], str], endpoint: str
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    config = team_config(tmp_path, _pair(tmp_path, ch_a, ch_b), FIELD)
    service = provider_service(TelemetryProvider(), _args(endpoint), config)
    with TeamRun(config, [service]) as run, open_session(SessionSpec(connect=(endpoint,))) as c:
        deadline = time.monotonic() + 10
        while _alive(c) != {"omnid/a/alive", "omnid/b/alive"} and time.monotonic() < deadline:
            time.sleep(0.05)
        published: list[object] = []
        sub = c.declare_subscriber("omnid/a/world", lambda sample: published.append(sample))
        before = _get(c, "omnid/a/world")["omnid/a/world"]
        rolled = _get(c, "omnid/b/control/ball", {"x_m": 9.0, "y_m": 0.3, "vx_mps": 4.0})
        refused = _get(c, "omnid/a/control/ball", {"x_m": 0.0, "y_m": 0.0})
        run.step(ch_a, 1000)
        after = _get(c, "omnid/a/world")["omnid/a/world"]
        events_a = _get(c, "omnid/a/events")["omnid/a/events"]
        time.sleep(0.2)
        sub.undeclare()
    assert len(published) >= 50  # the world record, at the state rate (100 Hz of 1 s simulated)
    assert before["ball"]["x_m"] == 4.0 and set(before["robots"]) == {"a", "b"}
    assert before["robots"]["b"]["x_m"] == 0.0
    assert rolled["omnid/b/control/ball"]["ok"] is True
    assert "overlaps b" in refused["error omnid/a/control/ball"]["error"]
    goals = [e for e in events_a if e["kind"] == "goal"]
    assert len(goals) == 1 and goals[0]["value"] == 1.0 and goals[0]["source"] == "world"
    assert after["ball"]["x_m"] > 11.0 and after["ball"]["in_goal"] == 1.0


def test_robots_placed_overlapping_on_a_field_are_a_configuration_error(
    tmp_path: Path, new_channel: Callable[[], str], capsys: pytest.CaptureFixture[str]
) -> None:
    ch = new_channel()
    toml = (
        f'[team.robots.a]\nchannel = "{ch}"\n'
        f'[team.robots.b]\nchannel = "{ch}"\nprotocol.id_offset = 16\n'
    )
    config = team_config(tmp_path, toml, FIELD)
    with pytest.raises(WorldError, match="a at \\(0, 0\\) m overlaps b"):
        Daemon(setup_from_config(config))
    path = tmp_path / "team.toml"
    code = main(["run", "--config", str(path), "--set", 'bus.interface="virtual"', *_sets(FIELD)])
    assert code == 2
    assert "overlaps b" in capsys.readouterr().err


def _sets(values: list[str]) -> list[str]:
    out: list[str] = []
    for v in values:
        out += ["--set", v]
    return out


def test_a_kick_command_on_robot_a_s_bus_sends_the_ball_into_the_goal(
    tmp_path: Path, new_channel: Callable[[], str], endpoint: str
) -> None:
    from tests.nodes.test_kicker_board import kick_frame

    ch_a, ch_b = new_channel(), new_channel()
    toml = (
        f'[team.robots.a]\nchannel = "{ch_a}"\nrobot.start_x_m = 8.0\n'
        f'[team.robots.b]\nchannel = "{ch_b}"\nrobot.start_x_m = 0.0\n'
    )
    config = team_config(tmp_path, toml, ['field.preset="msl"', "ball.start_x_m=8.362"])
    service = provider_service(TelemetryProvider(), _args(endpoint), config)
    from omnid.protocol import CanFrame as Raw
    from omnid.protocol.files import load_kicker_protocol
    from omnid.protocol.roles import ProtocolParams

    kproto = load_kicker_protocol(ProtocolParams())
    with TeamRun(config, [service]) as run, open_session(SessionSpec(connect=(endpoint,))) as c:
        deadline = time.monotonic() + 10
        while _alive(c) != {"omnid/a/alive", "omnid/b/alive"} and time.monotonic() < deadline:
            time.sleep(0.05)
        for k in range(15):  # 1.5 s of charging, the host's charge command every 0.1 s
            run.step(ch_a, 100, {ch_a: [Raw(0x300, kick_frame(0.0, 0, k))]})
        before = [kproto.decode(_frame(m)) for m in run.received(ch_a)]
        run.step(ch_a, 1, {ch_a: [Raw(0x300, kick_frame(10.0, 1, 15))]})
        for k in range(16, 24):
            run.step(ch_a, 100, {ch_a: [Raw(0x300, kick_frame(0.0, 0, k))]})
        after = [kproto.decode(_frame(m)) for m in run.received(ch_a)]
        world = _get(c, "omnid/a/world")["omnid/a/world"]
        events_a = _get(c, "omnid/a/events")["omnid/a/events"]
    status_before = [s for s in before if isinstance(s, KickerStatus)][-1]
    status_after = [s for s in after if isinstance(s, KickerStatus)][-1]
    assert status_before.ball_detected == 1 and status_before.ready == 1
    assert status_before.voltage_v > 250.0
    assert status_after.kick_count == 1 and status_after.ball_detected == 0
    kinds = [e["kind"] for e in events_a if e.get("source") in ("world", "node")]
    assert "kick" in kinds and kinds.count("goal") == 1
    assert world["ball"]["in_goal"] == 1.0


def test_a_scenario_places_the_ball_and_rolls_it_at_its_time(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    config = team_config(tmp_path, _pair(tmp_path, ch_a, ch_b), FIELD)
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(
        "[[event]]\nt_s = 0.05\ncontrol = 'ball'\nx_m = 5.0\ny_m = 1.0\nvx_mps = 2.0\n",
        encoding="utf-8",
    )
    service = provider_service(TelemetryProvider(), _args(None, scenario), config)
    with TeamRun(config, [service]) as run:
        run.step(ch_a, 40)
        early = run.call(lambda: run.daemon.world.ball())  # type: ignore[union-attr]
        run.step(ch_a, 60)
        late = run.call(lambda: run.daemon.world.ball())  # type: ignore[union-attr]
    assert early["x_m"] == 4.0  # not yet
    assert 5.0 < late["x_m"] < 5.0 + 2.0 * 0.05 + 1e-9  # rolled since t = 0.05 s, slowing
    assert late["y_m"] == 1.0
